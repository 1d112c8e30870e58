"""The schemas: every constructor and every settings block, with its parameters' types, units,
defaults and ranges. `check` validates values against these tables; the did-you-mean hints and
the docs read them too. Defaults are in SI units.

The falloffs and the primitives are not written here: their schemas are derived from their
registry entries (`ir.falloffs`, `ir.primitives`), and the parameter types from `ir.spec`."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..ir import formats, limits, presets
from ..ir.falloffs import FALLOFFS
from ..ir.landmarks import LANDMARKS
from ..ir.presets import CAMERA_PRESETS
from ..ir.primitives import PRIMITIVES, Primitive
from ..ir.spec import (
    ANG,
    FRACTION,
    LEN,
    NONNEG_LEN,
    NONNEG_NUM,
    NUM,
    POS_LEN,
    REQUIRED,
    VEC3_LEN,
    BoolT,
    ColourT,
    Enum,
    Int,
    ListT,
    ObjT,
    OneOf,
    Optional,
    Param,
    Q,
    StrT,
    TransformT,
    VecT,
    own_params,
    params_of,
)
from ..ir.units import ANGLE, LENGTH, SCALAR, Dim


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


BSP_NODE = ObjT(("split", "cut"))
LENGTH_MODEL = OneOf((POS_LEN, ObjT(("bsp", "diamond", "map"))))
PAINTED = Optional(ObjT(("map",)))  # a map painted over the scalp, or none
PRIMITIVE_TYPE = ObjT(PRIMITIVES)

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


def _registered(cls: Any, base: type | None = None) -> Schema:
    """The schema of a registry entry: its own parameters, then its family's common ones."""
    params = own_params(cls, base) + params_of(base) if base else params_of(cls)
    return Schema(cls.kind, params, cls.summary, positional=cls.positional, rules=cls.rules)


SCHEMAS: dict[str, Schema] = {
    s.kind: s
    for s in [
        # ---------------------------------------------------------- head
        Schema(
            "builtin",
            (
                _p("transform", TransformT(), None),
                _p("fit", BoolT(), True, "the groom follows the transform"),
            ),
            "the head mesh hairc builds itself",
        ),
        Schema(
            "mesh",
            (
                _p("path", StrT()),
                _p("scale", POS_LEN, 1.0, "the length of one file unit, e.g. 1cm"),
                _p("transform", TransformT(), None),
                _p("fit", BoolT(), True, "fit the built-in head onto it by the landmarks"),
                _p("landmarks", Optional(ObjT(("landmarks",))), None, "landmarks(NAME: point)"),
            ),
            "a head mesh file: OBJ, glTF or GLB",
            positional=1,
        ),
        Schema(
            "landmarks",
            tuple(
                _p(name, Optional(VEC3_LEN), None, what) for name, (_, _, what) in LANDMARKS.items()
            ),
            "a mesh head's landmarks where measuring them would miss (metres, world frame)",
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
                _p("normal", VecT(3, NUM, unit="the plane normal")),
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
                _p("normal", VecT(3, NUM, unit="the plane normal")),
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
                _p("format", Enum(("auto", *formats.STRAND_FORMATS)), "auto"),
            ),
            "original sweeps imported from a strand file (§3.4)",
            positional=1,
        ),
        # ---------------------------------------------------------- curliness (§4)
        Schema(
            "wave",
            tuple(_p(n, Q(d), 0.0) for n, d in WAVE_PARAMS.items()),
            "Eq. (4)/(5) parameters for one axis",
        ),
        Schema(
            "map",
            (
                _p("path", StrT()),
                _p("low", OneOf((NUM, LEN)), 0.0, "what black (0) reads as"),
                _p("high", OneOf((NUM, LEN)), 1.0, "what white (1) reads as"),
                _p("channel", Int(0, 3), 0, "the image channel read (0: red or grey)"),
            ),
            "a map painted over the flattened scalp (`hairc viz scalpmap` draws a template)",
            positional=1,
        ),
        Schema(
            "offset",
            (
                _p("x", ObjT(("wave",)), "wave"),
                _p("y", ObjT(("wave",)), "wave"),
                _p("noise", ListT(ObjT(("scale",)), 0, limits.MAX_NOISE_SCALES), ()),
                _p("amount", PAINTED, None, "map(...): multiplies each strand's curl"),
                _p("locks", Optional(ObjT(("locks",))), None, "locks(...): a phase per lock"),
            ),
            "the offset function (§4.1) and its multi-scale noise (§4.3)",
        ),
        Schema(
            "locks",
            (
                _p("count", Int(1, limits.MAX_LOCKS), None, "how many locks"),
                _p(
                    "phase",
                    Q(ANGLE, lo=0.0, hi=math.pi),
                    math.pi,
                    "each lock's waves shift by a phase drawn in [-phase, phase]",
                ),
            ),
            "the roots split into locks (the nearest of `count` centres over the scalp map), "
            "each lock's waves shifted by its own phase: no bands of highlight across locks",
        ),
        Schema(
            "scale",
            (
                _p("grid", VecT(2, Int(1, limits.MAX_GRID))),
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
                _p("grid", VecT(2, Int(1, limits.MAX_GRID)), None),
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
                _p("up", VecT(3, NUM, unit="up"), (0.0, 1.0, 0.0)),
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
                _p("direction", VecT(3, NUM, unit="the light direction")),
                _p("colour", ColourT(), (1.0, 1.0, 1.0)),
                _p("intensity", Q(SCALAR, lo=0.0), 1.0),
            ),
            "a directional light; `direction` points towards the light",
        ),
        Schema(
            "melanin",
            (
                _p("eumelanin", NONNEG_NUM, 0.0, "brown-black: 0.3 blonde, 1.3 brown, 8 black"),
                _p("pheomelanin", NONNEG_NUM, 0.0, "red-yellow: reddens the hair"),
            ),
            "hair pigment concentrations, typically 0..8 (Chiang et al. 2016)",
            positional=2,
        ),
    ]
}

# the registries' entries: falloffs (§3.1) and primitives (§3.3)
SCHEMAS.update({cls.kind: _registered(cls) for cls in FALLOFFS})
SCHEMAS.update({cls.kind: _registered(cls, Primitive) for cls in PRIMITIVES})

# ---------------------------------------------------------------- settings blocks
REGION = Schema(
    "region",
    (
        _p(
            "contour",
            Optional(ListT(VecT(2, (ANG, Q(ANGLE, lo=0.0, hi=math.pi))), 3, 256)),
            None,
            "(azimuth, polar) points of the flattened scalp map, joined in order and closed; "
            "none: the whole map (with a mask)",
        ),
        _p("mask", PAINTED, None, "map(...): only where the painted map is over 0.5"),
        _p(
            "share",
            Optional(FRACTION),
            None,
            "its fraction of `hairs`; none: by area, of what is left",
        ),
        _p("length", Optional(LENGTH_MODEL), None, "overrides the style's length here"),
        _p(
            "sampling",
            Enum(("uniform", "poisson")),
            "uniform",
            "roots uniform by area, or spaced as blue noise",
        ),
    ),
    "a scalp region: a contour of (azimuth, polar) points in the flattened scalp map",
)

COLLISION = Schema(
    "collision",
    (
        _p("enabled", BoolT(), True, "push strands out of the scalp and face (§3.2)"),
        _p(
            "resolution",
            Int(limits.MIN_DEPTH_MAP_RESOLUTION, limits.MAX_DEPTH_MAP_RESOLUTION),
            256,
            "depth map cells along the polar angle (twice that in azimuth)",
        ),
        _p("margin", NONNEG_LEN, 0.5e-3, "how far above the surface a pushed vertex stays"),
    ),
    "scalp and face collision through a spherical depth map (§3.2)",
)

RENDER = Schema(
    "render",
    (
        _p(
            "size",
            VecT(2, Int(1, limits.MAX_IMAGE_SIZE, "image size limit")),
            (1024, 1024),
            "(width, height) in pixels",
        ),
        _p(
            "supersample",
            Int(1, limits.MAX_SUPERSAMPLE),
            3,
            "samples per pixel side, filtered down (§5)",
        ),
        _p(
            "camera",
            OneOf((Enum(CAMERA_PRESETS), ObjT(("camera",)))),
            "three_quarter",
            "a preset or camera(eye:, target:, up:, fov:)",
        ),
        _p(
            "lights",
            ListT(ObjT(("light",)), 0, limits.MAX_LIGHTS),
            None,
            "light(direction:, colour:, intensity:) list; none: key, fill and rim lights",
        ),
        _p("ambient", Q(SCALAR, lo=0.0, hi=1.0), 0.25, "light from everywhere"),
        _p(
            "background",
            OneOf((ColourT(), Enum(("transparent",)))),
            (0.94, 0.94, 0.94),
            "a colour, or transparent",
        ),
        _p(
            "hair_colour",
            OneOf((ColourT(), ObjT(("melanin",)))),
            presets.HAIR_COLOUR,
            "the hair's base colour, or its pigments: melanin(eumelanin:, pheomelanin:)",
        ),
        _p(
            "hair_colour_variation",
            FRACTION,
            0.12,
            "per-strand relative jitter of brightness and tone",
        ),
        _p("root_width", POS_LEN, presets.ROOT_WIDTH, "a strand's width at the root"),
        _p("tip_width", POS_LEN, presets.TIP_WIDTH, "its width at the tip (linear taper)"),
        _p("specular", Q(SCALAR, lo=0.0), 0.35, "Kajiya-Kay highlight strength"),
        _p("shininess", Q(SCALAR, lo=1.0, hi=1000.0), 40.0, "Kajiya-Kay highlight exponent"),
        _p("head_colour", ColourT(), presets.HEAD_COLOUR, "the skin"),
        _p("scalp_colour", Optional(ColourT()), None, "default: between hair and head colour"),
        _p("shadows", BoolT(), True, "deep opacity shadow maps (§5)"),
        _p(
            "shadow_resolution",
            Int(limits.MIN_SHADOW_RESOLUTION, limits.MAX_SHADOW_RESOLUTION),
            1024,
            "shadow map texels per side, at most: never finer than the picture's larger side",
        ),
        _p(
            "coverage_hairs",
            Int(0, limits.MAX_HAIRS),
            presets.COVERAGE_HAIRS,
            "draw fewer hairs as densely as this many (widths x coverage_hairs / hairs); 0: "
            "the strands' own widths",
        ),
        _p(
            "tinted_specular",
            Q(SCALAR, lo=0.0),
            0.3,
            "the second highlight: shifted towards the tips and hair-coloured (Marschner's TRT)",
        ),
        _p(
            "tinted_shift",
            Q(ANGLE, lo=0.0, hi=math.pi / 4),
            math.radians(8.0),
            "how far the second highlight sits from the first, towards the tips",
        ),
    ),
    "render settings (§5)",
)

MAX_REPEAT = 10_000  # the language's own budget: iterations of one `repeat`

STYLE = Schema(
    "style",
    (
        _p("seed", Int(0, 2**63 - 1), 1, "drives every random draw; same seed, same bytes"),
        _p("hairs", Int(1, limits.MAX_HAIRS, "hair limit"), 20_000, "strands to grow"),
        _p(
            "head",
            ObjT(("builtin", "mesh")),
            "builtin",
            'builtin, or mesh("head.obj", scale: 1cm, transform: ...)',
        ),
        _p(
            "step",
            OneOf((POS_LEN, ObjT(("adaptive",)))),
            1e-3,
            "a tracing step length, or adaptive(tolerance:, min:, max:) (§3.2)",
        ),
        _p("max_steps", Int(1, limits.MAX_STEPS, "step limit"), 4000, "steps per strand, at most"),
        _p(
            "integrator",
            Enum(("euler", "midpoint")),
            "euler",
            "euler (the paper's), or midpoint: tight curls keep their radius, at twice the cost",
        ),
        _p("length", LENGTH_MODEL, 0.2, "a length, bsp(...), diamond(...) (§2) or map(...)"),
        _p("density", PAINTED, None, "map(...): roots spread as the painted map reads"),
        _p("pliability", FRACTION, 1.0, "1 follows the field, 0 the original sweep (§3.4)"),
        _p(
            "sweep",
            ObjT(("straight", "curves")),
            "straight",
            'straight, or curves("file", scale:, flip:, match:) (§3.4)',
        ),
        _p("collision", "record", None, "the block below (§3.2)"),
        _p(
            "curl",
            ObjT(("offset", "none")),
            "none",
            "none, uniplanar/helix/dished(magnitude:, period:, phase:, noise:) "
            "or offset(x:, y:, noise:) (§4)",
        ),
        _p(
            "cluster",
            ObjT(("cluster", "none")),
            "none",
            "none, or cluster(strength: 30%) / cluster(distance: 2mm) (§4.4)",
        ),
        _p("render", "record", None, "the block below (§5)"),
        _p(
            "regions", "regions", None, "`region NAME { ... }` blocks (§2); none: one default scalp"
        ),
        _p("fields", "fields", None, "`field NAME = PRIMITIVE(...)` declarations (§3.3)"),
    ),
    "a hairstyle",
)

BLOCKS = {"collision": COLLISION, "render": RENDER}
