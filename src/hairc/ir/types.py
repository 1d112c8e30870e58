"""The typed IR: what the compiler hands the runtime, and all the runtime reads.

Rules of the IR (every lowering obeys them, every runtime stage may rely on them, `from_json`
checks them):
- Frozen dataclasses only; tuples, never lists; no lark objects, no AST nodes.
- SI units everywhere: lengths in metres, angles in radians, fractions in 0..1,
  colours as sRGB-encoded triples in 0..1 (as written by the user, #rrggbb / 255).
- Every default is explicit: a field the user did not write holds the default value; an
  optional stage (`curl`, `cluster`) is None when it is off.
- Every random draw of the script (uniform(), normal()) is already drawn.
- Rigid transforms are 4x4 row-major matrices (local -> world) as 16-tuples.
- Names are resolved: a primitive's domain lists region names that exist in the style.
- Paths are absolute and normalised (the script's folder joined with what the script wrote);
  `source` is "stdlib:NAME" or the script's absolute path.
- A member of a union (a head, a length model, a step, a sweep, a falloff, a primitive) says
  which it is by its `kind`: a class constant, written beside its fields in the JSON.
`Annotated[..., spec type]` fields carry the range `from_json` enforces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, ClassVar

from . import limits
from .base import IDENTITY, Colour, Mat4, Vec3
from .formats import STRAND_FORMATS
from .landmarks import LANDMARKS
from .primitives import Primitive
from .spec import FRACTION, Enum, Int, Q
from .units import ANGLE, SCALAR
from .version import IR_VERSION

__all__ = ["IDENTITY", "Colour", "Mat4", "Vec3"]  # extended below


# ---------------------------------------------------------------- head (§1.1 input)
@dataclass(frozen=True)
class BuiltinHead:
    """The head mesh that hairc builds itself (runtime/head.py). With `fit`, the groom follows
    the head's transform (a style is written for the untransformed head)."""

    kind: ClassVar[str] = "builtin"
    transform: Mat4 = IDENTITY
    fit: bool = True


@dataclass(frozen=True)
class Landmark:
    """A landmark's point on a mesh head, given in the script (metres, world frame)."""

    name: Annotated[str, Enum(tuple(LANDMARKS))]
    point: Vec3


@dataclass(frozen=True)
class MeshHead:
    """A user mesh: OBJ, glTF or GLB (`formats.MESH_FORMATS`). `scale` is metres per file unit
    (1cm -> 0.01). With `fit`, the runtime fits the reference (built-in) head onto this one by
    their landmarks (`ir.landmarks`; those in `landmarks` as given, the others measured) and
    grows the style there, so a style written for the built-in head follows this one."""

    kind: ClassVar[str] = "mesh"
    path: str  # absolute
    scale: float = 1.0
    transform: Mat4 = IDENTITY
    fit: bool = True
    landmarks: tuple[Landmark, ...] = ()


Head = BuiltinHead | MeshHead


# ---------------------------------------------------------------- shearing (§2)
@dataclass(frozen=True)
class Plane:
    """Points x with dot(normal, x) == offset; `normal` is unit length."""

    normal: Vec3
    offset: float


@dataclass(frozen=True)
class FixedLength:
    """Every strand of the region has the same length."""

    kind: ClassVar[str] = "fixed"
    length: float


@dataclass(frozen=True)
class BspCut:
    """A BSP leaf: strands rooted here are cut to `plane` (§2: the length of the shortest path
    outside the scalp sphere from the root to the plane). A root on the far side of the plane
    from the sphere centre is already past it: length 0, no hair."""

    kind: ClassVar[str] = "cut"
    plane: Plane


@dataclass(frozen=True)
class BspSplit:
    """An inner BSP node: roots with dot(n, x) >= offset go to `above`, others to `below`."""

    kind: ClassVar[str] = "split"
    plane: Plane
    above: BspNode
    below: BspNode


BspNode = BspSplit | BspCut


@dataclass(frozen=True)
class BspLength:
    kind: ClassVar[str] = "bsp"
    root: BspNode


@dataclass(frozen=True)
class DiamondLength:
    """§2 six-point diamond: lengths at the intersections of the head with the axes of the
    canonical frame at the scalp centroid. top=+Y, bottom=-Y, front=+Z, back=-Z,
    left=+X (the character's left), right=-X. Lengths <= 0 mean no hair there."""

    kind: ClassVar[str] = "diamond"
    top: float
    bottom: float
    front: float
    back: float
    left: float
    right: float


MAP_RIM_DEGREES = 135.0  # a painted map's rim: the polar angle at the edge of its disc


@dataclass(frozen=True)
class ScalarMap:
    """A map painted over the flattened scalp (§2), such as `hairc viz scalpmap` draws a
    template for: a square image whose inscribed disc is the polar map, the crown at its
    centre, the front at the top, the character's left on the left, polar MAP_RIM_DEGREES at
    the rim. Channel `channel` of a pixel, v in 0..1 (integer files scaled to 0..1, float
    files as stored), reads as low + v (high - low), bilinearly at each root's map place."""

    path: str  # absolute
    low: float = 0.0
    high: float = 1.0
    channel: Annotated[int, Int(0, 3)] = 0


@dataclass(frozen=True)
class MapLength:
    """Lengths painted over the scalp: each strand as long as its map reads at its root."""

    kind: ClassVar[str] = "map"
    map: ScalarMap


LengthModel = FixedLength | BspLength | DiamondLength | MapLength


# ---------------------------------------------------------------- scalp regions (§2)
@dataclass(frozen=True)
class ContourPoint:
    """A point of the flattened scalp map in polar coordinates about the top of the scalp:
    `azimuth` = atan2(x, z) of the direction from the scalp centroid (0 = front, +pi/2 = the
    character's left), `polar` = angle from +Y (0 = the top of the scalp)."""

    azimuth: float
    polar: Annotated[float, Q(ANGLE, lo=0.0, hi=3.141592653589793)]


@dataclass(frozen=True)
class Region:
    """A scalp region (§2): the closed contour through `contour`, linearly interpolated in
    (azimuth, polar) between consecutive points, the azimuth step taken the short way round;
    `share` is its fraction of the style's hairs (None: by visible area, of what the regions
    with explicit shares leave); `length` None means the style's length."""

    name: str
    contour: tuple[ContourPoint, ...]
    share: Annotated[float, FRACTION] | None
    length: LengthModel | None
    sampling: Annotated[str, Enum(("uniform", "poisson"))] = "uniform"
    mask: ScalarMap | None = None  # painted: only where it reads over 0.5, inside the contour


# ---------------------------------------------------------------- tracing (§3.2), pliability (§3.4)
@dataclass(frozen=True)
class FixedStep:
    kind: ClassVar[str] = "fixed"
    size: Annotated[float, Q(SCALAR, lo=0.0, lo_open=True)]


@dataclass(frozen=True)
class AdaptiveStep:
    """Curvature-adaptive: the step shrinks so the direction turns at most `tolerance`
    radians per step, between `min_size` and `max_size`."""

    kind: ClassVar[str] = "adaptive"
    tolerance: Annotated[float, Q(SCALAR, lo=0.0, lo_open=True)]
    min_size: Annotated[float, Q(SCALAR, lo=0.0, lo_open=True)]
    max_size: Annotated[float, Q(SCALAR, lo=0.0, lo_open=True)]


Step = FixedStep | AdaptiveStep


@dataclass(frozen=True)
class StraightSweep:
    """The default original sweep: a straight line along the root's surface normal."""

    kind: ClassVar[str] = "straight"


@dataclass(frozen=True)
class CurveSweep:
    """Original sweeps imported from a strand file (cyHair .hair, USC .data, TressFX .tfx) or
    from the curves of a glTF (LINES), USD (BasisCurves) or OBJ (`l` records) file."""

    kind: ClassVar[str] = "curves"
    path: str  # absolute
    format: Annotated[str, Enum(STRAND_FORMATS)]
    scale: float  # metres per file unit
    flip: tuple[Annotated[str, Enum(("x", "y", "z"))], ...]  # axes to negate
    transform: Mat4
    match: Annotated[str, Enum(("nearest", "index"))]


Sweep = StraightSweep | CurveSweep


@dataclass(frozen=True)
class Collision:
    enabled: bool = True
    # depth map cells along the polar angle; twice that in azimuth
    resolution: Annotated[
        int, Int(limits.MIN_DEPTH_MAP_RESOLUTION, limits.MAX_DEPTH_MAP_RESOLUTION)
    ] = 256
    margin: float = 0.0005  # metres a pushed-out vertex stays above the surface


# ---------------------------------------------------------------- curliness (§4)
OFFSET_PARAMS = ("A", "B", "C", "D", "alpha", "beta", "gamma", "t0", "R", "P0", "phi0", "bias")


@dataclass(frozen=True)
class Wave:
    """Eq. (4), (5): Wave(t) = Mag(t) sin(2 pi (R t + P0) t + phi0) + bias,
    Mag(t) = A + B t exp(-alpha t) + C (1 - exp(-beta t)) + D exp(gamma (t - t0)).
    SI: A B C D bias t0 in m; alpha beta gamma P0 in 1/m; R in 1/m^2; phi0 in rad."""

    A: float = 0.0
    B: float = 0.0
    C: float = 0.0
    D: float = 0.0
    alpha: float = 0.0
    beta: float = 0.0
    gamma: float = 0.0
    t0: float = 0.0
    R: float = 0.0
    P0: float = 0.0
    phi0: float = 0.0
    bias: float = 0.0


@dataclass(frozen=True)
class Variation:
    """At one noise scale, one offset parameter: `axis` "x" or "y", `param` one of
    OFFSET_PARAMS; the parameter gains mean + std * noise, noise a smooth Perlin field of
    unit spread over this scale's polar grid."""

    axis: Annotated[str, Enum(("x", "y"))]
    param: Annotated[str, Enum(OFFSET_PARAMS)]
    mean: float
    std: Annotated[float, Q(SCALAR, lo=0.0)]


@dataclass(frozen=True)
class NoiseScale:
    """One scale of the multi-scale grid over the scalp (§4.3), in polar coordinates of the
    flattened scalp map: `rings` cells along the polar angle, `sectors` around the top."""

    rings: Annotated[int, Int(1, limits.MAX_GRID)]
    sectors: Annotated[int, Int(1, limits.MAX_GRID)]
    variations: tuple[Variation, ...]


@dataclass(frozen=True)
class Locks:
    """The roots split into `count` locks, each the roots nearest one of `count` centres drawn
    uniformly over the flattened scalp map out to LOCK_REACH from the crown (the same centres
    at any hair count); each lock's waves (x and y alike) shift by one phase drawn uniformly
    in [-phase, phase], so the crests of neighbouring locks do not line up into bands of
    highlight while a lock's strands keep theirs together."""

    count: Annotated[int, Int(1, limits.MAX_LOCKS)]
    phase: Annotated[float, Q(ANGLE, lo=0.0, hi=math.pi)]


LOCK_REACH = 2.0 * math.pi / 3.0  # polar angle (rad) of the flattened map the locks cover

CURL_PRESETS = ("uniplanar", "helix", "dished")


@dataclass(frozen=True)
class Curl:
    """The offset function (§4.1) for x and y, and its random variation (§4.3). `preset` names
    the preset the script used ("custom" for `offset(...)`); it is provenance, not a switch."""

    x: Wave
    y: Wave
    noise: tuple[NoiseScale, ...]
    preset: Annotated[str, Enum((*CURL_PRESETS, "custom"))] = "custom"
    amount: ScalarMap | None = None  # painted: multiplies each strand's curl magnitudes
    locks: Locks | None = None  # a phase per lock (`curl.locks = locks(count: N)`)


@dataclass(frozen=True)
class Cluster:
    """§4.4: in each cell of the polar grid (rings x sectors), the other strands' vertices move
    towards the representative's: by `amount` metres ("distance") or by the fraction `amount`
    of the gap ("fraction"); with `grow`, the pull rises linearly from 0 at the root to full at
    the tip. amount == 0 moves nothing."""

    mode: Annotated[str, Enum(("fraction", "distance"))]
    amount: Annotated[float, Q(SCALAR, lo=0.0)]
    rings: Annotated[int, Int(1, limits.MAX_GRID)]
    sectors: Annotated[int, Int(1, limits.MAX_GRID)]
    grow: bool


# ---------------------------------------------------------------- rendering (§5)
CAMERA_PRESETS = ("front", "back", "left", "right", "three_quarter")


@dataclass(frozen=True)
class Camera:
    eye: Vec3
    target: Vec3
    up: Vec3
    fov: Annotated[float, Q(ANGLE, lo=0.0, hi=3.141592653589793, lo_open=True, hi_open=True)]
    preset: Annotated[str, Enum((*CAMERA_PRESETS, "custom"))]


@dataclass(frozen=True)
class Light:
    """A directional light; `direction` points from the scene towards the light."""

    direction: Vec3
    colour: Colour
    intensity: Annotated[float, Q(SCALAR, lo=0.0)]


@dataclass(frozen=True)
class Melanin:
    """Hair pigment concentrations (Chiang et al. 2016, §4.2; `ir.melanin` maps them to an
    absorption and a colour): eumelanin (brown-black; 0.3 blonde, 1.3 brown, 8 black) and
    pheomelanin (red-yellow), each >= 0, typically 0..8."""

    eumelanin: Annotated[float, Q(SCALAR, lo=0.0)]
    pheomelanin: Annotated[float, Q(SCALAR, lo=0.0)]


@dataclass(frozen=True)
class Render:
    width: Annotated[int, Int(1, limits.MAX_IMAGE_SIZE)]
    height: Annotated[int, Int(1, limits.MAX_IMAGE_SIZE)]
    supersample: Annotated[int, Int(1, limits.MAX_SUPERSAMPLE)]
    camera: Camera
    lights: tuple[Light, ...]
    ambient: Annotated[float, FRACTION]
    background: Colour
    transparent: bool
    hair_colour: Colour
    hair_colour_variation: Annotated[float, FRACTION]  # per-strand relative jitter of the colour
    root_width: Annotated[float, Q(SCALAR, lo=0.0, lo_open=True)]  # metres
    tip_width: Annotated[float, Q(SCALAR, lo=0.0, lo_open=True)]  # metres
    specular: Annotated[float, Q(SCALAR, lo=0.0)]
    shininess: Annotated[float, Q(SCALAR, lo=1.0, hi=1000.0)]
    head_colour: Colour
    scalp_colour: Colour  # the skin under the scalp regions, darkened by the roots' hair
    shadows: bool
    shadow_resolution: Annotated[
        int, Int(limits.MIN_SHADOW_RESOLUTION, limits.MAX_SHADOW_RESOLUTION)
    ]
    # widths are scaled by coverage_hairs / hairs when the groom has fewer (0: never)
    coverage_hairs: Annotated[int, Int(0, limits.MAX_HAIRS)]
    tinted_specular: Annotated[float, Q(SCALAR, lo=0.0)]  # the hair-coloured second lobe
    tinted_shift: Annotated[float, Q(ANGLE, lo=0.0, hi=0.7853981633974483)]  # radians, towards tips
    # the pigments the hair colour was given by (None: by #rrggbb); `hair_colour` then holds
    # their colour (`ir.melanin.melanin_colour`), so a reader that knows no melanin is right
    hair_melanin: Melanin | None = None


# ---------------------------------------------------------------- the style
@dataclass(frozen=True)
class Style:
    name: str
    source: str  # "stdlib:NAME" or the script's absolute path
    seed: Annotated[int, Int(0, 2**63 - 1)]
    hairs: Annotated[int, Int(1, limits.MAX_HAIRS)]
    head: Head
    regions: tuple[Region, ...]
    length: LengthModel
    step: Step
    max_steps: Annotated[int, Int(1, limits.MAX_STEPS)]  # per strand, checked before tracing
    primitives: tuple[Primitive, ...]
    pliability: Annotated[float, FRACTION]
    sweep: Sweep
    collision: Collision
    curl: Curl | None  # None: no offsets (§4.1-4.3)
    cluster: Cluster | None  # None: no clustering (§4.4)
    render: Render
    # "euler" (the paper's steps) or "midpoint" (second order: tight curls keep their radius,
    # at two field evaluations a step)
    integrator: Annotated[str, Enum(("euler", "midpoint"))] = "euler"
    # painted root density: roots are spread in proportion to what the map reads (0 there: none)
    density: ScalarMap | None = None
    version: int = IR_VERSION


__all__ += [
    "MAP_RIM_DEGREES",
    "MapLength",
    "ScalarMap",
    "CAMERA_PRESETS",
    "CURL_PRESETS",
    "OFFSET_PARAMS",
    "AdaptiveStep",
    "BspCut",
    "BspLength",
    "BspNode",
    "BspSplit",
    "BuiltinHead",
    "Camera",
    "Cluster",
    "Collision",
    "ContourPoint",
    "Curl",
    "CurveSweep",
    "DiamondLength",
    "FixedLength",
    "FixedStep",
    "Head",
    "LengthModel",
    "Light",
    "LOCK_REACH",
    "Locks",
    "Melanin",
    "MeshHead",
    "NoiseScale",
    "Plane",
    "Region",
    "Render",
    "Step",
    "StraightSweep",
    "Style",
    "Sweep",
    "Variation",
    "Wave",
]
