"""The schemas: every constructor and every settings block, with its parameters' types, units,
defaults and ranges. `check` validates values against these tables; `fmt`, the docs and the
did-you-mean hints read them too. Defaults are in SI units."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from .values import ANGLE, LENGTH, SCALAR, Dim

REQUIRED = object()


# ---------------------------------------------------------------- types
@dataclass(frozen=True)
class Q:
    """A number of dimension `dim`, optionally bounded."""

    dim: Dim
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False


@dataclass(frozen=True)
class Int:
    lo: int | None = None
    hi: int | None = None
    limit: str = ""  # names the budget when `hi` is one (E0506 instead of E0503)


@dataclass(frozen=True)
class BoolT:
    pass


@dataclass(frozen=True)
class StrT:
    pass


@dataclass(frozen=True)
class ColourT:
    pass


@dataclass(frozen=True)
class Enum:
    choices: tuple[str, ...]


@dataclass(frozen=True)
class VecT:
    n: int
    elem: object  # one type for every component, or a tuple of n types


@dataclass(frozen=True)
class ListT:
    elem: object
    min_len: int = 0
    max_len: int = 100_000


@dataclass(frozen=True)
class ObjT:
    """A constructor value of one of `kinds`; a bare name of a kind with no required
    parameters (e.g. `builtin`, `none`) means that constructor with its defaults."""

    kinds: tuple[str, ...]


@dataclass(frozen=True)
class OneOf:
    options: tuple[object, ...]


@dataclass(frozen=True)
class TransformT:
    pass


@dataclass(frozen=True)
class RegionRefs:
    """A list of region names (a primitive's domain)."""


@dataclass(frozen=True)
class Optional:
    inner: object  # None (JSON null) is allowed and is the default


@dataclass(frozen=True)
class Param:
    name: str
    type: object
    default: object = REQUIRED
    doc: str = ""


@dataclass(frozen=True)
class Schema:
    kind: str
    params: tuple[Param, ...]
    doc: str = ""
    positional: int = 0  # how many leading params may be given positionally
    exclusive: tuple[tuple[str, ...], ...] = ()  # at most one of each group
    one_required: tuple[tuple[str, ...], ...] = ()  # exactly one of each group
    # cross-parameter rules: (predicate on the checked values, parameter to blame, message)
    rules: tuple[tuple[Callable[[dict], bool], str, str], ...] = ()
    by_name: dict[str, Param] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        self.by_name.update({p.name: p for p in self.params})


def _p(name: str, type_: object, default: object = REQUIRED, doc: str = "") -> Param:
    return Param(name, type_, default, doc)


LEN = Q(LENGTH)
POS_LEN = Q(LENGTH, lo=0.0, lo_open=True)
NONNEG_LEN = Q(LENGTH, lo=0.0)
ANG = Q(ANGLE)
NUM = Q(SCALAR)
FRACTION = Q(SCALAR, lo=0.0, hi=1.0)
INV_LEN = Q(Dim(-1, 0))
INV_AREA = Q(Dim(-2, 0))
VEC3 = VecT(3, NUM)
VEC3_LEN = VecT(3, LEN)
COLOUR_OR_NAME = ColourT()

FALLOFFS = ("constant", "inverse_power", "smooth", "exponential", "product")
PRIMITIVES = (
    "uniform_field",
    "point_charge",
    "line_charge",
    "ellipsoid_charge",
    "linear_current",
    "arc_current",
    "comb",
    "volume_wave",
)
FALLOFF = ObjT(FALLOFFS)
BSP_NODE = ObjT(("split", "cut"))
LENGTH_MODEL = OneOf((POS_LEN, ObjT(("bsp", "diamond"))))

# Offset-function parameters (§4.1, Eq. 4 and 5) and their dimensions.
WAVE_PARAMS: dict[str, Dim] = {
    "A": LENGTH,
    "B": SCALAR,  # B t has the dimension of a length
    "C": LENGTH,
    "D": LENGTH,
    "alpha": Dim(-1, 0),
    "beta": Dim(-1, 0),
    "gamma": Dim(-1, 0),
    "t0": LENGTH,
    "R": Dim(-2, 0),
    "P0": Dim(-1, 0),
    "phi0": ANGLE,
    "bias": LENGTH,
}

_COMMON_PRIMITIVE = (
    _p("strength", NUM, 1.0, "the inherent field strength"),
    _p("falloff", FALLOFF, "constant", "the spatial term (§3.1)"),
    _p("transform", TransformT(), None, "local -> world rigid transform"),
    _p("domain", RegionRefs(), None, "the regions whose strands feel it (default: all)"),
)


def _prim(kind: str, doc: str, *params: Param) -> Schema:
    return Schema(kind, tuple(params) + _COMMON_PRIMITIVE, doc)


SCHEMAS: dict[str, Schema] = {
    s.kind: s
    for s in [
        # ---------------------------------------------------------- head
        Schema(
            "builtin",
            (_p("transform", TransformT(), None),),
            "the head mesh hairc builds itself",
        ),
        Schema(
            "mesh",
            (
                _p("path", StrT()),
                _p("scale", POS_LEN, 1.0, "the length of one file unit, e.g. 1cm"),
                _p("transform", TransformT(), None),
            ),
            "a head mesh file: OBJ, glTF or GLB",
            positional=1,
        ),
        # ---------------------------------------------------------- shearing (§2)
        Schema(
            "bsp",
            (_p("root", BSP_NODE),),
            "a BSP tree of splitting planes with a cut plane at each leaf (§2)",
            positional=1,
        ),
        Schema(
            "split",
            (
                _p("normal", VEC3),
                _p("point", VEC3_LEN, None),
                _p("offset", LEN, None),
                _p("above", BSP_NODE),
                _p("below", BSP_NODE),
            ),
            "roots on the normal's side of the plane go to `above`, the others to `below`",
            exclusive=(("point", "offset"),),
        ),
        Schema(
            "cut",
            (
                _p("normal", VEC3),
                _p("point", VEC3_LEN, None),
                _p("offset", LEN, None),
            ),
            "a cut plane: strands are cut where their shortest path over the head meets it",
            exclusive=(("point", "offset"),),
        ),
        Schema(
            "diamond",
            tuple(_p(n, LEN) for n in ("top", "bottom", "front", "back", "left", "right")),
            "lengths at six points, interpolated over the octahedron (§2); <= 0: no hair",
            rules=(
                (
                    lambda v: max(v.values()) > 0,
                    "top",
                    "every diamond length is <= 0, so no hair would grow",
                ),
            ),
        ),
        # ---------------------------------------------------------- tracing
        Schema(
            "adaptive",
            (
                _p("tolerance", Q(ANGLE, lo=0.0, hi=math.pi / 2, lo_open=True)),
                _p("min", POS_LEN, 0.25e-3),
                _p("max", POS_LEN, 4e-3),
            ),
            "curvature-adaptive steps: turn at most `tolerance` per step",
            rules=((lambda v: v["min"] <= v["max"], "min", "min must not exceed max"),),
        ),
        Schema("straight", (), "the default sweep: straight along the root normal"),
        Schema(
            "curves",
            (
                _p("path", StrT()),
                _p("scale", POS_LEN, 1.0),
                _p("flip", ListT(Enum(("x", "y", "z")), 0, 3), ()),
                _p("transform", TransformT(), None),
                _p("match", Enum(("nearest", "index")), "nearest"),
                _p("format", Enum(("auto", "cyhair", "usc", "tfx", "gltf", "usd", "obj")), "auto"),
            ),
            "original sweeps imported from a strand file (§3.4)",
            positional=1,
        ),
        # ---------------------------------------------------------- falloffs (§3.1)
        Schema("constant", (_p("value", NUM, 1.0),), "uniform spatial term", positional=1),
        Schema(
            "inverse_power",
            (_p("s0", NUM, 1.0), _p("r0", NONNEG_LEN, 0.0), _p("e", Q(SCALAR, lo=0.0), 2.0)),
            "Eq. (1): s0 / (r - r0)^e",
        ),
        Schema(
            "smooth",
            (
                _p("s0", NUM, 1.0),
                _p("s1", NUM, 0.0),
                _p("r0", NONNEG_LEN),
                _p("r1", POS_LEN),
            ),
            "Eq. (2): s0 inside r0, a cosine to s1 at r1",
            rules=((lambda v: v["r0"] < v["r1"], "r0", "r0 must be less than r1"),),
        ),
        Schema(
            "exponential",
            (_p("s0", NUM, 1.0), _p("scale", POS_LEN)),
            "s0 * exp(-r / scale)",
        ),
        Schema("product", (_p("factors", ListT(FALLOFF, 2)),), "the product of falloffs"),
        # ---------------------------------------------------------- primitives (§3.3)
        _prim("uniform_field", "a uniform flow", _p("direction", VEC3)),
        _prim("point_charge", "the field of a point charge: away from it for strength > 0"),
        _prim("line_charge", "the field of a charged segment", _p("length", POS_LEN)),
        _prim(
            "ellipsoid_charge",
            "normals of the ellipsoids x^2/a^2 + y^2/b^2 + z^2/c^2 = r^2 (Eq. 3)",
            _p("a", Q(SCALAR, lo=0.0, lo_open=True), 1.0),
            _p("b", Q(SCALAR, lo=0.0, lo_open=True), 1.0),
            _p("c", Q(SCALAR, lo=0.0, lo_open=True), 1.0),
        ),
        _prim(
            "linear_current",
            "circles about a segment (a perming roller); twist tilts them into spirals",
            _p("length", POS_LEN),
            _p("twist", Q(ANGLE, lo=-math.pi / 2, hi=math.pi / 2), 0.0),
        ),
        _prim(
            "arc_current",
            "circles about an arc of a circle",
            _p("radius", POS_LEN),
            _p("sweep", Q(ANGLE, lo=0.0, hi=2 * math.pi, lo_open=True), math.pi),
            _p("twist", Q(ANGLE, lo=-math.pi / 2, hi=math.pi / 2), 0.0),
        ),
        _prim("comb", "parallel to a short segment", _p("length", POS_LEN)),
        _prim(
            "volume_wave",
            "volumetric waves in a pyramid from the scalp centroid",
            _p("width_x", Q(ANGLE, lo=0.0, hi=math.pi / 2, lo_open=True, hi_open=True)),
            _p("width_y", Q(ANGLE, lo=0.0, hi=math.pi / 2, lo_open=True, hi_open=True)),
            _p("period", Q(ANGLE, lo=0.0, lo_open=True)),
            _p("phase", ANG, 0.0),
        ),
        # ---------------------------------------------------------- curliness (§4)
        Schema(
            "wave",
            tuple(_p(n, Q(d), 0.0) for n, d in WAVE_PARAMS.items()),
            "Eq. (4)/(5) parameters for one axis",
        ),
        Schema(
            "offset",
            (
                _p("x", ObjT(("wave",)), "wave"),
                _p("y", ObjT(("wave",)), "wave"),
                _p("noise", ListT(ObjT(("scale",)), 0, 8), ()),
            ),
            "the offset function (§4.1) and its multi-scale noise (§4.3)",
        ),
        Schema(
            "scale",
            (
                _p("grid", VecT(2, Int(1, 4096))),
                _p("x", ObjT(("vary",)), None),
                _p("y", ObjT(("vary",)), None),
            ),
            "one scale of the polar grid over the scalp: (rings, sectors)",
        ),
        Schema(
            "vary",
            tuple(_p(n, VecT(2, Q(d)), None) for n, d in WAVE_PARAMS.items()),
            "per parameter (mean, std) of its noise at this scale",
        ),
        Schema("none", (), "no curliness / no clustering"),
        Schema(
            "cluster",
            (
                _p("strength", FRACTION, None, "pull this fraction of the way"),
                _p("distance", NONNEG_LEN, None, "pull by this distance"),
                _p("grid", VecT(2, Int(1, 4096)), None),
                _p("scale", Int(1, 8), None, "use this noise scale's grid (1 = first)"),
                _p("grow", BoolT(), False, "pull from 0 at the root to full at the tip"),
            ),
            "clustering around a representative hair per cell (§4.4)",
            exclusive=(("grid", "scale"),),
            one_required=(("strength", "distance"),),
        ),
        # ---------------------------------------------------------- rendering (§5)
        Schema(
            "camera",
            (
                _p("eye", VEC3_LEN),
                _p("target", VEC3_LEN, (0.0, 0.0, 0.0)),
                _p("up", VEC3, (0.0, 1.0, 0.0)),
                _p(
                    "fov",
                    Q(ANGLE, lo=0.0, hi=math.pi, lo_open=True, hi_open=True),
                    math.radians(30),
                ),
            ),
            "an explicit camera",
        ),
        Schema(
            "light",
            (
                _p("direction", VEC3),
                _p("colour", ColourT(), (1.0, 1.0, 1.0)),
                _p("intensity", Q(SCALAR, lo=0.0), 1.0),
            ),
            "a directional light; `direction` points towards the light",
        ),
    ]
}

CAMERA_PRESETS = ("front", "back", "left", "right", "three_quarter")

# ---------------------------------------------------------------- settings blocks
REGION = Schema(
    "region",
    (
        _p("contour", ListT(VecT(2, (ANG, Q(ANGLE, lo=0.0, hi=math.pi))), 3, 256)),
        _p("share", Optional(FRACTION), None),
        _p("length", Optional(LENGTH_MODEL), None),
        _p("sampling", Enum(("uniform", "poisson")), "uniform"),
    ),
    "a scalp region: a contour of (azimuth, polar) points in the flattened scalp map",
)

COLLISION = Schema(
    "collision",
    (
        _p("enabled", BoolT(), True),
        _p("resolution", Int(16, 2048), 256),
        _p("margin", NONNEG_LEN, 0.5e-3),
    ),
    "scalp and face collision through a spherical depth map (§3.2)",
)

RENDER = Schema(
    "render",
    (
        _p("size", VecT(2, Int(1, 8192, "image size limit")), (1024, 1024)),
        _p("supersample", Int(1, 4), 3),
        _p("camera", OneOf((Enum(CAMERA_PRESETS), ObjT(("camera",)))), "three_quarter"),
        _p("lights", ListT(ObjT(("light",)), 0, 8), None),
        _p("ambient", Q(SCALAR, lo=0.0, hi=1.0), 0.25),
        _p("background", OneOf((ColourT(), Enum(("transparent",)))), (0.94, 0.94, 0.94)),
        _p("hair_colour", ColourT(), (0.23, 0.14, 0.08)),
        _p("hair_colour_variation", FRACTION, 0.08),
        _p("root_width", POS_LEN, 80e-6),
        _p("tip_width", POS_LEN, 30e-6),
        _p("specular", Q(SCALAR, lo=0.0), 0.35),
        _p("shininess", Q(SCALAR, lo=1.0, hi=1000.0), 40.0),
        _p("head_colour", ColourT(), (0.85, 0.66, 0.55)),
        _p("scalp_colour", Optional(ColourT()), None, "default: between hair and head colour"),
        _p("shadows", BoolT(), True),
        _p("shadow_resolution", Int(64, 4096), 1024),
    ),
    "render settings (§5)",
)

MAX_HAIRS = 200_000
MAX_STEPS = 20_000
MAX_PRIMITIVES = 10_000
MAX_REPEAT = 10_000

STYLE = Schema(
    "style",
    (
        _p("seed", Int(0, 2**63 - 1), 1),
        _p("hairs", Int(1, MAX_HAIRS, "hair limit"), 20_000),
        _p("head", ObjT(("builtin", "mesh")), "builtin"),
        _p("step", OneOf((POS_LEN, ObjT(("adaptive",)))), 1e-3),
        _p("max_steps", Int(1, MAX_STEPS, "step limit"), 4000),
        _p("integrator", Enum(("euler", "midpoint")), "euler"),
        _p("length", LENGTH_MODEL, 0.2),
        _p("pliability", FRACTION, 1.0),
        _p("sweep", ObjT(("straight", "curves")), "straight"),
        _p("collision", "record", None),
        _p("curl", ObjT(("offset", "none")), "none"),
        _p("cluster", ObjT(("cluster", "none")), "none"),
        _p("render", "record", None),
        _p("regions", "regions", None),
        _p("fields", "fields", None),
    ),
    "a hairstyle",
)

BLOCKS = {"collision": COLLISION, "render": RENDER}
