"""Vector-field primitives (§3.1, §3.3), one registry entry each.

A primitive instance is orientation(p) x strength x falloff(r), evaluated in its local frame
(`transform` maps local to world) and rotated back to world; the field a strand rooted in region
k feels is the sum over the primitives whose `domain` holds k (§3.1). The primitives of one
name that are `exclusive` are mutually exclusive (§6, the 273 currents of Fig. 6(d)): a strand
feels only the one whose local origin is nearest its root, so each strand meets one of them
however many there are, and the trace stays O(N).

An entry is one class: its IR type (a frozen dataclass whose fields beyond the common ones are
its parameters, declared with `spec.param`: the checker's schema, lowering, `from_json` and the
docs read them), `packed()` (the six numbers its branch of the tracer's numba kernel
`trace._local_vector` reads, selected by `code`), `support(radius)` (how far from the local
origin it can be non-zero, given its falloff's support radius) and `local_field` (its numpy
form: the reference the kernel is tested against and the field figures use).

Local conventions (segments lie on the local z axis, centred on the origin):
- uniform_field:    orientation = `direction`; r = |p|.
- point_charge:     orientation = p / |p| (away from the charge for strength > 0); r = |p|.
- line_charge:      orientation = (p - q) / |p - q|, q the segment's nearest point; r = |p - q|.
- ellipsoid_charge: orientation = the normal (x/a^2, y/b^2, z/c^2) of the Eq. (3) ellipsoid
                    through p; r = sqrt(x^2/a^2 + y^2/b^2 + z^2/c^2) (Eq. 3).
- linear_current:   circles about the local z axis (right-handed about +z for strength > 0),
                    tilted by `twist` towards the axis: cos(twist) e_phi + sin(twist) e_z, which
                    winds spirals along the roller; r = distance to the segment.
- arc_current:      the same about an arc of `radius` in the local xy plane from +x through
                    `sweep` radians: t x (p - q) normalised, t the arc's tangent at its nearest
                    point q, tilted by `twist` towards t; r = |p - q|.
- comb:             orientation = local +z; r = distance to the segment.
- volume_wave:      a pyramid of infinite height with its apex at the scalp centroid (the
                    transform's translation is not used, §3.3), its axis the transform's local
                    +z, half-angles width_x (in the local xz plane) and width_y (in the local yz
                    plane). Orientation = the unit vector from the centroid; strength gains
                    sin(2 pi theta_y / period + phase), theta_y = atan2(y, z) the angle across
                    the pyramid, so the spatial period shrinks towards the centroid; 0 outside;
                    r = |p|.
- gather:           hair drawn into a tube of `radius` about the local z axis and along +z: the
                    orientation is (-(rho - radius) e_rho, reach) normalised outside the tube
                    (rho its distance from the axis) and +z inside, so a field line approaches
                    the tube as rho - radius = (rho0 - radius) exp(-dz / reach), never stops and
                    never turns back (a ponytail's tie, where an attracting charge would trap
                    the hair); r = |p|.
- plait:            one strand of a three-strand plait along local +z: the strand's centre
                    is c(z) = a(z) (sin t, sin(2 t) / 2), t = 2 pi z / period + 2 pi strand / 3,
                    its amplitude a(z) ramping from 0 at z <= 0 to `amplitude` at z = period / 2;
                    the orientation is (-(d - width) e_d + reach c'(z), reach) normalised, d the
                    distance from c(z) in the local xy plane (inside `width`: the strand's own
                    tangent), so hair closes on its strand as on a gather's tube and then
                    follows it. Before the plait (z < 0) hair heads for the point `reach` past
                    its origin, (-x, -y, reach - z) normalised: it comes to the tie along the
                    head instead of rising to the axis's line behind it. The three strands
                    (0, 1, 2) never meet and cross over and under each other in turn: a
                    plait, each strand fed by the regions in its domain; r = |p|.
Zero-length orientations (a point charge at its own centre, a point on a current's axis) give a
zero vector.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from .base import Mat4, Registry, Vec3
from .falloffs import FALLOFF_TYPE, Falloff
from .spec import ANG, NUM, POS_LEN, TWIST, BoolT, Int, Q, RegionRefs, TransformT, VecT, param
from .units import ANGLE, SCALAR

N_PACKED = 6  # numbers per primitive in the tracer's packed parameter rows
_TWO_PI = 2.0 * math.pi

PRIMITIVES: Registry[type[Primitive]] = Registry("primitive")


@dataclass(frozen=True, kw_only=True)
class Primitive:
    """What every primitive has: a name, a strength, a falloff, a local -> world rigid transform,
    the regions whose strands feel it (all regions when the user gave none: listed) and
    whether it is exclusive among the primitives of its name."""

    kind: ClassVar[str] = ""
    code: ClassVar[int] = -1  # the tracer kernel's branch
    summary: ClassVar[str] = ""
    apex_at_centroid: ClassVar[bool] = False  # its local origin is the scalp centroid
    positional: ClassVar[int] = 0  # leading parameters a call may give without names
    rules: ClassVar[tuple[tuple[Callable[[dict], bool], str, str], ...]] = ()  # as in falloffs

    name: str
    strength: float = param(NUM, 1.0, "the inherent field strength")
    falloff: Falloff = param(FALLOFF_TYPE, "constant", "the spatial term (§3.1)")
    transform: Mat4 = param(TransformT(), None, "local -> world rigid transform")
    domain: tuple[str, ...] = param(
        RegionRefs(), None, "the regions whose strands feel it (default: all)"
    )
    exclusive: bool = param(
        BoolT(), False, "a strand feels only the nearest exclusive primitive of this name"
    )

    def packed(self) -> tuple[float, ...]:
        """At most N_PACKED numbers for the kernel branch `code`."""
        return ()

    def support(self, radius: float) -> float:
        """The local radius about the origin outside which the primitive is 0, given that its
        falloff is 0 from `radius` on (radius is finite)."""
        return radius

    def local_field(self, pl: Any) -> tuple[Any, Any]:
        """numpy: (orientation times any angular gain (N, 3), r (N,)) at local points (N, 3)."""
        raise TypeError(f"{type(self).__name__} is no registered primitive kind")

    def packed_row(self) -> Any:
        """float64 (N_PACKED,): `packed()` padded with zeros."""
        import numpy as np

        row = np.zeros(N_PACKED, dtype=np.float64)
        values = self.packed()
        row[: len(values)] = values
        return row


# ---------------------------------------------------------------- numpy helpers
def _unit(v: Any) -> tuple[Any, Any]:
    import numpy as np

    n = np.linalg.norm(v, axis=1)
    safe = np.where(n > 0.0, n, 1.0)
    return np.where((n > 0.0)[:, None], v / safe[:, None], 0.0), n


def _segment_offset(pl: Any, half: float) -> Any:
    import numpy as np

    q = np.zeros_like(pl)
    q[:, 2] = np.clip(pl[:, 2], -half, half)
    return pl - q


# ---------------------------------------------------------------- the kinds
@PRIMITIVES.register
@dataclass(frozen=True, kw_only=True)
class UniformField(Primitive):
    kind = "uniform_field"
    code = 0
    summary = "a uniform flow"
    direction: Vec3 = param(VecT(3, NUM, unit="the direction"), doc="the flow (normalised)")

    def packed(self) -> tuple[float, ...]:
        import numpy as np

        d = np.asarray(self.direction, dtype=np.float64)
        n = float(np.linalg.norm(d))
        return tuple(d / n) if n > 0.0 else (0.0, 0.0, 0.0)

    def local_field(self, pl: Any) -> tuple[Any, Any]:
        import numpy as np

        par = self.packed_row()
        return np.broadcast_to(par[:3], pl.shape).copy(), np.linalg.norm(pl, axis=1)


@PRIMITIVES.register
@dataclass(frozen=True, kw_only=True)
class PointCharge(Primitive):
    kind = "point_charge"
    code = 1
    summary = "the field of a point charge: away from it for strength > 0"

    def local_field(self, pl: Any) -> tuple[Any, Any]:
        return _unit(pl)


@dataclass(frozen=True, kw_only=True)
class _Segment(Primitive):
    """What the kinds about a segment on the local z axis share (not a kind itself): its
    length, the half length first in their packed numbers, and their support reaching half
    the segment further."""

    length: float = param(POS_LEN, doc="the segment, centred on the local z axis")

    def packed(self) -> tuple[float, ...]:
        return (0.5 * float(self.length),)

    def support(self, radius: float) -> float:
        return radius + 0.5 * float(self.length)


@PRIMITIVES.register
@dataclass(frozen=True, kw_only=True)
class LineCharge(_Segment):
    kind = "line_charge"
    code = 2
    summary = "the field of a charged segment"

    def local_field(self, pl: Any) -> tuple[Any, Any]:
        return _unit(_segment_offset(pl, self.packed_row()[0]))


@PRIMITIVES.register
@dataclass(frozen=True, kw_only=True)
class EllipsoidCharge(Primitive):
    kind = "ellipsoid_charge"
    code = 3
    summary = "normals of the ellipsoids x^2/a^2 + y^2/b^2 + z^2/c^2 = r^2 (Eq. 3)"
    a: float = param(Q(SCALAR, lo=0.0, lo_open=True), 1.0, "the semi-axis ratio along x")
    b: float = param(Q(SCALAR, lo=0.0, lo_open=True), 1.0, "the semi-axis ratio along y")
    c: float = param(Q(SCALAR, lo=0.0, lo_open=True), 1.0, "the semi-axis ratio along z")

    def packed(self) -> tuple[float, ...]:
        return (1.0 / float(self.a) ** 2, 1.0 / float(self.b) ** 2, 1.0 / float(self.c) ** 2)

    def support(self, radius: float) -> float:
        return radius * max(float(self.a), float(self.b), float(self.c))

    def local_field(self, pl: Any) -> tuple[Any, Any]:
        import numpy as np

        g = pl * self.packed_row()[:3]
        r = np.sqrt(np.maximum(np.sum(pl * g, axis=1), 0.0))
        return _unit(g)[0], r


@PRIMITIVES.register
@dataclass(frozen=True, kw_only=True)
class LinearCurrent(_Segment):
    kind = "linear_current"
    code = 4
    summary = "circles about a segment (a perming roller); twist tilts them into spirals"
    twist: float = param(TWIST, 0.0, "tilts the circles towards +z into spirals")

    def packed(self) -> tuple[float, ...]:
        twist = float(self.twist)
        return (*super().packed(), math.cos(twist), math.sin(twist))

    def local_field(self, pl: Any) -> tuple[Any, Any]:
        import numpy as np

        par = self.packed_row()
        d = _segment_offset(pl, par[0])
        circ, rho = _unit(np.stack([-pl[:, 1], pl[:, 0], np.zeros(len(pl))], axis=1))
        o = par[1] * circ
        o[:, 2] += par[2]
        o[rho == 0.0] = 0.0
        return o, np.linalg.norm(d, axis=1)


@PRIMITIVES.register
@dataclass(frozen=True, kw_only=True)
class ArcCurrent(Primitive):
    kind = "arc_current"
    code = 5
    summary = "circles about an arc of a circle"
    radius: float = param(POS_LEN, doc="the arc's radius, in the local xy plane")
    sweep: float = param(
        Q(ANGLE, lo=0.0, hi=_TWO_PI, lo_open=True), math.pi, "the arc from +x, counter-clockwise"
    )
    twist: float = param(TWIST, 0.0, "tilts the circles towards the arc's tangent")

    def packed(self) -> tuple[float, ...]:
        twist = float(self.twist)
        sweep = float(self.sweep)
        return (
            float(self.radius),
            sweep,
            math.cos(twist),
            math.sin(twist),
            math.cos(sweep),
            math.sin(sweep),
        )

    def support(self, radius: float) -> float:
        return radius + float(self.radius)

    def local_field(self, pl: Any) -> tuple[Any, Any]:
        import numpy as np

        radius, sweep, cos_twist, sin_twist = self.packed_row()[:4]
        phi = np.mod(np.arctan2(pl[:, 1], pl[:, 0]), _TWO_PI)
        on_arc = phi <= sweep
        e0 = np.array([radius, 0.0, 0.0])
        e1 = radius * np.array([math.cos(sweep), math.sin(sweep), 0.0])
        d0 = np.sum((pl - e0) ** 2, axis=1)
        d1 = np.sum((pl - e1) ** 2, axis=1)
        phi_q = np.where(on_arc, phi, np.where(d1 < d0, sweep, 0.0))
        q = radius * np.stack([np.cos(phi_q), np.sin(phi_q), np.zeros(len(pl))], axis=1)
        tangent = np.stack([-np.sin(phi_q), np.cos(phi_q), np.zeros(len(pl))], axis=1)
        d = pl - q
        circ, n = _unit(np.cross(tangent, d))
        o = cos_twist * circ + sin_twist * tangent
        o[n == 0.0] = 0.0
        return o, np.linalg.norm(d, axis=1)


@PRIMITIVES.register
@dataclass(frozen=True, kw_only=True)
class Comb(_Segment):
    kind = "comb"
    code = 6
    summary = "parallel to a short segment"

    def local_field(self, pl: Any) -> tuple[Any, Any]:
        import numpy as np

        d = _segment_offset(pl, self.packed_row()[0])
        o = np.zeros_like(pl)
        o[:, 2] = 1.0
        return o, np.linalg.norm(d, axis=1)


_HALF_ANGLE = Q(ANGLE, lo=0.0, hi=math.pi / 2, lo_open=True, hi_open=True)


@PRIMITIVES.register
@dataclass(frozen=True, kw_only=True)
class VolumeWave(Primitive):
    kind = "volume_wave"
    code = 7
    summary = "volumetric waves in a pyramid from the scalp centroid"
    apex_at_centroid = True
    width_x: float = param(_HALF_ANGLE, doc="the pyramid's half-angle in the local xz plane")
    width_y: float = param(_HALF_ANGLE, doc="the pyramid's half-angle in the local yz plane")
    period: float = param(Q(ANGLE, lo=0.0, lo_open=True), doc="the waves' angular period")
    phase: float = param(ANG, 0.0, "the waves' phase")

    def packed(self) -> tuple[float, ...]:
        return (float(self.width_x), float(self.width_y), float(self.period), float(self.phase))

    def local_field(self, pl: Any) -> tuple[Any, Any]:
        import numpy as np

        wx, wy, period, phase = self.packed_row()[:4]
        x, y, z = pl[:, 0], pl[:, 1], pl[:, 2]
        theta_y = np.arctan2(y, z)
        inside = (z > 0.0) & (np.abs(np.arctan2(x, z)) <= wx) & (np.abs(theta_y) <= wy)
        o, r = _unit(pl)
        gain = np.where(inside, np.sin(_TWO_PI * theta_y / period + phase), 0.0)
        return o * gain[:, None], r


@PRIMITIVES.register
@dataclass(frozen=True, kw_only=True)
class Gather(Primitive):
    kind = "gather"
    code = 8
    summary = "hair drawn into a tube about local z and on along +z (a ponytail's tie)"
    radius: float = param(POS_LEN, 0.01, "the tube's radius: the tied hair's thickness")
    reach: float = param(POS_LEN, 0.03, "the distance over which hair closes on the tube")

    def packed(self) -> tuple[float, ...]:
        return (float(self.radius), float(self.reach))

    def local_field(self, pl: Any) -> tuple[Any, Any]:
        import numpy as np

        radius, reach = self.packed_row()[:2]
        rho = np.hypot(pl[:, 0], pl[:, 1])
        pull = np.maximum(rho - radius, 0.0) / np.where(rho > 0.0, rho, 1.0)
        o = np.stack([-pl[:, 0] * pull, -pl[:, 1] * pull, np.full(len(pl), reach)], axis=1)
        return _unit(o)[0], np.linalg.norm(pl, axis=1)


@PRIMITIVES.register
@dataclass(frozen=True, kw_only=True)
class Plait(Primitive):
    kind = "plait"
    code = 9
    summary = "one strand of a three-strand plait along local +z (a braid: three of them)"
    strand: int = param(Int(0, 2), 0, "which of the plait's three strands: 0, 1 or 2")
    amplitude: float = param(POS_LEN, 0.012, "how far the strands swing from the plait's axis")
    period: float = param(POS_LEN, 0.05, "the length along the plait of one full turn")
    width: float = param(POS_LEN, 0.004, "the strand's radius: its hair's thickness")
    reach: float = param(POS_LEN, 0.02, "the distance over which hair closes on its strand")

    def packed(self) -> tuple[float, ...]:
        omega = _TWO_PI / float(self.period)
        return (float(self.width), float(self.reach), float(self.amplitude), omega,
                _TWO_PI * int(self.strand) / 3.0)  # fmt: skip

    def local_field(self, pl: Any) -> tuple[Any, Any]:
        import numpy as np

        width, reach, amplitude, omega, phase = self.packed_row()[:5]
        z = pl[:, 2]
        before = z < 0.0  # on the way to the tie: towards the point `reach` past it
        ramp = np.pi / omega  # half a period
        s = np.clip(z / ramp, 0.0, 1.0)
        ds = np.where((z > 0.0) & (z < ramp), 1.0 / ramp, 0.0)
        t = omega * z + phase
        cx, cy = amplitude * s * np.sin(t), 0.5 * amplitude * s * np.sin(2.0 * t)
        tx = amplitude * (ds * np.sin(t) + s * omega * np.cos(t))
        ty = 0.5 * amplitude * (ds * np.sin(2.0 * t) + 2.0 * s * omega * np.cos(2.0 * t))
        dx, dy = pl[:, 0] - cx, pl[:, 1] - cy
        d = np.hypot(dx, dy)
        pull = np.maximum(d - width, 0.0) / np.where(d > 0.0, d, 1.0)
        o = np.stack([-dx * pull + reach * tx, -dy * pull + reach * ty, np.full(len(pl), reach)],
                     axis=1)  # fmt: skip
        towards = np.stack([-pl[:, 0], -pl[:, 1], reach - z], axis=1)
        o = np.where(before[:, None], towards, o)
        return _unit(o)[0], np.linalg.norm(pl, axis=1)
