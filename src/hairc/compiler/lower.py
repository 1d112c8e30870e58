"""Stage 5, lower: the checked settings tree -> the IR (`ir.Style`).

Rules:
- Every default becomes explicit: no region declared means the default `scalp` region; no
  domain means every region; no lights means the default key, fill and rim lights;
  `curl = none` and `cluster = none` are stages that are off (None).
- Falloffs and primitives become their registry types (`ir.FALLOFFS`, `ir.PRIMITIVES`), their
  parameters copied by name from the checked values.
- Cross references are checked: domain names (E0504), the cluster's noise scale, shares.
- Budgets that the script alone decides are checked here (E0506): primitives, and the steps a
  strand of the longest fixed or diamond length needs at the smallest step.
- File paths (meshes, sweeps) are resolved against the folder of the script that names them and
  stored absolute and normalised (E0510 when the file does not exist); their formats come from
  `ir.formats` (E0511 when hairc does not read it for that use).
- A hair colour given as `melanin(...)` is held twice: the pigments (`Render.hair_melanin`)
  and their sRGB colour (`Render.hair_colour`, `ir.melanin`), so every reader has a colour.
- The style's `source` is "stdlib:NAME" or the script's absolute path, so the same script
  reached by any path compiles to the same IR."""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path
from typing import Any

from .. import codes, ir
from ..codes import Code
from ..diagnostics import Diagnostics, Span, did_you_mean
from ..files import MAX_INPUT_BYTES, input_problem
from ..ir import formats, limits
from ..ir.melanin import melanin_colour
from ..ir.presets import preset_camera
from ..ir.spec import own_params
from ..ir.units import LENGTH, SCALAR, Dim, describe_dim
from .check import Checked

# the images a painted map may be (OpenImageIO reads them all)
PAINTED_MAP_EXTENSIONS = (".png", ".exr", ".tif", ".tiff", ".jpg", ".jpeg", ".hdr")

DEFAULT_SCALP = (
    # (azimuth, polar) in degrees: a hairline above the forehead, over the ears, to the nape
    (0.0, 48.0),
    (40.0, 55.0),
    (75.0, 72.0),
    (105.0, 92.0),
    (140.0, 108.0),
    (180.0, 112.0),
    (220.0, 108.0),
    (255.0, 92.0),
    (285.0, 72.0),
    (320.0, 55.0),
)

# The three-point light set: a warm key above and to the character's left in front, a cool
# fill low on the right, and a rim light from behind and above that outlines the hair.
DEFAULT_LIGHTS = (
    ir.Light(direction=(0.45, 0.65, 0.62), colour=(1.0, 0.97, 0.92), intensity=1.0),
    ir.Light(direction=(-0.6, 0.2, 0.3), colour=(0.85, 0.9, 1.0), intensity=0.3),
    ir.Light(direction=(-0.25, 0.55, -0.8), colour=(1.0, 0.98, 0.95), intensity=0.7),
)

_FAILED = object()  # a part of the style whose diagnostics are reported


def canonical_source(target: str) -> str:
    """What the IR's `source` holds for a script reached as `target`."""
    return target if target.startswith("stdlib:") else str(Path(target).resolve())


class _Fail(Exception):
    pass


def _non_finite(node: Any, path: str = "") -> str | None:
    """The path of the first NaN or infinity in an IR value, or None. Tuples and dataclasses
    are walked into; a finite float, a string, an integer and None are passed over where they
    stand (most of the IR: no call, no path made for them)."""
    if isinstance(node, float):
        return None if math.isfinite(node) else path or "a value"
    if isinstance(node, tuple):
        for i, item in enumerate(node):
            if isinstance(item, _LEAVES) or (isinstance(item, float) and math.isfinite(item)):
                continue
            found = _non_finite(item, f"{path}.{i}")
            if found is not None:
                return found
        return None
    if dataclasses.is_dataclass(node):
        for name in _field_names(type(node)):
            item = getattr(node, name)
            if isinstance(item, _LEAVES) or (isinstance(item, float) and math.isfinite(item)):
                continue
            found = _non_finite(item, f"{path}.{name}" if path else name)
            if found is not None:
                return found
    return None


_LEAVES = (str, int, type(None))  # values that hold no float (bool is an int)


@functools.cache
def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


def _length_text(x: float) -> str:
    return f"{x * 100:g}cm" if x < 1e6 else f"{x:.3g}m"


def _same_named(cls: type, c: Checked) -> dict[str, Any]:
    """The checked settings that an IR type holds as they are: those whose name is one of its
    fields and whose value is a plain one (a number, a flag, a choice, a colour); the others
    (blocks, constructors) are lowered by their own methods."""
    names = {f.name for f in dataclasses.fields(cls)}
    plain = (bool, int, float, str, tuple)
    return {
        key: value
        for key, value in c.values.items()
        if key in names and isinstance(value, plain) and not _holds_checked(value)
    }


def _holds_checked(value: Any) -> bool:
    return isinstance(value, tuple) and any(isinstance(v, Checked) for v in value)


class Lowerer:
    def __init__(self, diags: Diagnostics, folders: dict[str, Path | None], source: str):
        self.diags = diags
        self.folders = folders
        self.source = canonical_source(source)
        self.files: list[tuple[str, str, Span]] = []  # (role, absolute path, span) named

    def fail(self, code: Code, message: str, span: Span, hint: str | None = None):
        self.diags.error(code, message, span, hint)
        raise _Fail(message)

    # ------------------------------------------------------------ the style
    def style(self, name: str, c: Checked, seed: int) -> ir.Style | None:
        parts: dict[str, Any] = {}
        steps = [
            ("regions", lambda: self.regions(c["regions"], c.span)),
            ("head", lambda: self.head(c["head"])),
            ("length", lambda: self.length(c["length"])),
            ("step", lambda: self.step(c["step"])),
            ("sweep", lambda: self.sweep(c["sweep"])),
            ("collision", lambda: self.collision(c["collision"])),
            ("curl", lambda: self.curl(c["curl"])),
            ("density", lambda: self.optional_map(c["density"], "density")),
            ("render", lambda: self.render(c["render"])),
        ]
        for key, fn in steps:
            try:
                parts[key] = fn()
            except _Fail:
                parts[key] = _FAILED
        regions = parts["regions"] if parts["regions"] is not _FAILED else ()
        try:
            parts["primitives"] = self.primitives(c["fields"], [r.name for r in regions], c.span)
        except _Fail:
            parts["primitives"] = _FAILED
        try:
            curl = parts["curl"] if parts["curl"] is not _FAILED else None
            parts["cluster"] = self.cluster(c["cluster"], curl)
        except _Fail:
            parts["cluster"] = _FAILED
        if any(v is _FAILED for v in parts.values()):
            return None
        try:
            self.step_budget(parts, c["max_steps"], c.spans.get("max_steps", c.span))
        except _Fail:
            return None
        own = {"name": name, "source": self.source, "seed": seed}
        style = ir.Style(**{**_same_named(ir.Style, c), **parts, **own})
        where = _non_finite(style)
        if where is not None:  # an overflow no earlier check caught: the IR holds none
            self.diags.error(
                codes.OUT_OF_RANGE_RESULT,
                f"'{where}' of this style is too large to represent",
                c.span,
                "keep lengths and strengths within reason (metres, not light years)",
            )
            return None
        return style

    # ------------------------------------------------------------ pieces
    def path(self, text: str, span: Span, what: str, role: str) -> str:
        folder = self.folders.get(span.file)
        p = Path(text)
        if not p.is_absolute() and folder is not None:
            p = folder / p
        problem = input_problem(p, limit=2**62)
        if problem is not None:
            self.fail(
                codes.FILE_NOT_FOUND,
                f"{what} '{text}' {problem}",
                span,
                "paths are relative to the script that names them",
            )
        size = p.stat().st_size
        if size > MAX_INPUT_BYTES:
            self.fail(
                codes.BUDGET_EXCEEDED,
                f"{what} '{text}' is {size} bytes, over the input limit of {MAX_INPUT_BYTES}",
                span,
                "hairc reads mesh and strand files of up to 2 GiB",
            )
        resolved = str(p.resolve())
        self.files.append((role, resolved, span))
        return resolved

    def head(self, c: Checked) -> ir.Head:
        transform = c["transform"] or ir.IDENTITY
        if c.kind == "builtin":
            return ir.BuiltinHead(transform=transform, fit=c["fit"])
        pspan = c.spans.get("path", c.span)
        path = self.path(c["path"], pspan, "the head mesh", "mesh")
        if formats.by_extension(path, "mesh") is None:
            names = ", ".join(formats.extensions("mesh"))
            self.fail(
                codes.UNSUPPORTED_FORMAT,
                f"'{c['path']}' is not a mesh hairc reads ({names})",
                pspan,
                "convert it to .obj or .glb",
            )
        given = c["landmarks"]
        marks = tuple(
            ir.Landmark(name, tuple(given[name]))
            for name in ir.LANDMARKS
            if given is not None and given[name] is not None
        )
        return ir.MeshHead(
            path=path, scale=c["scale"], transform=transform, fit=c["fit"], landmarks=marks
        )

    def regions(self, regions: dict[str, Checked] | None, span: Span) -> tuple[ir.Region, ...]:
        if not regions:
            contour = tuple(
                ir.ContourPoint(math.radians(a), math.radians(p)) for a, p in DEFAULT_SCALP
            )
            return (ir.Region("scalp", contour, None, None, "uniform"),)
        out = []
        explicit = 0.0
        all_explicit = True
        failed = False
        for name, r in regions.items():
            mask = None
            try:
                mask = self.optional_map(r["mask"], "mask")
            except _Fail:
                failed = True
            if r["contour"] is not None:
                points = [ir.ContourPoint(azimuth, polar) for azimuth, polar in r["contour"]]
            elif r["mask"] is not None:  # the whole map: the mask alone shapes the region
                rim = math.radians(ir.MAP_RIM_DEGREES)
                points = [ir.ContourPoint(math.radians(a), rim) for a in range(0, 360, 15)]
            else:
                self.diags.error(
                    codes.MISSING_ARGUMENT,
                    f"region '{name}' needs a contour, or a mask",
                    r.spans.get("__name__", r.span),
                    'contour = [(azimuth, polar), ...], or mask = map("mask.png")',
                )
                failed = True
                continue
            length = None
            if r["length"] is not None:
                try:
                    length = self.length(r["length"])
                except _Fail:
                    failed = True
            share = r["share"]
            if share is None:
                all_explicit = False
            else:
                explicit += share
            out.append(ir.Region(name, tuple(points), share, length, r["sampling"], mask))
        if failed:
            raise _Fail("regions")
        if explicit > 1.0 + 1e-9 or (all_explicit and abs(explicit - 1.0) > 1e-6):
            first = next(iter(regions.values()))
            self.fail(
                codes.VALUE_OUT_OF_RANGE,
                f"the regions' shares add up to {explicit * 100:g}%"
                + (", not 100%" if all_explicit else ", over 100%"),
                first.spans.get("share", first.span),
                "shares are fractions of `hairs`; leave one out to give it the rest",
            )
        return tuple(out)

    def plane(self, c: Checked) -> ir.Plane:
        normal = c["normal"]  # a unit vector (check normalises directions)
        if c["point"] is not None:
            offset = sum(n * p for n, p in zip(normal, c["point"], strict=True))
        else:
            offset = c["offset"] or 0.0
        return ir.Plane(normal, offset)

    def bsp_node(self, c: Checked) -> ir.BspNode:
        if c.kind == "cut":
            return ir.BspCut(self.plane(c))
        return ir.BspSplit(self.plane(c), self.bsp_node(c["above"]), self.bsp_node(c["below"]))

    def length(self, c: Any) -> ir.LengthModel:
        if isinstance(c, float):
            return ir.FixedLength(c)
        if c.kind == "bsp":
            return ir.BspLength(self.bsp_node(c["root"]))
        if c.kind == "map":
            return ir.MapLength(self.painted(c, LENGTH, "length"))
        values = {k: c[k] for k in ("top", "bottom", "front", "back", "left", "right")}
        return ir.DiamondLength(**values)

    def painted(self, c: Checked, dim: Dim, what: str) -> ir.ScalarMap:
        """A `map(...)`: its image (relative to the script, one OpenImageIO reads), and `low`
        and `high` of `dim` (a length for a length map; plain numbers otherwise)."""
        pspan = c.spans.get("path", c.span)
        path = self.path(c["path"], pspan, "the painted map", "map")
        if Path(path).suffix.lower() not in PAINTED_MAP_EXTENSIONS:
            self.fail(
                codes.UNSUPPORTED_FORMAT,
                f"'{c['path']}' is not an image hairc reads as a map "
                f"({' '.join(PAINTED_MAP_EXTENSIONS)})",
                pspan,
                "paint the map as a PNG, TIFF or OpenEXR image",
            )
        for key in ("low", "high"):
            given = c.dims.get(key)
            if given is None and key == "high" and dim != SCALAR:
                self.fail(
                    codes.MISSING_ARGUMENT,
                    f"a {what} map needs 'high': what white reads as",
                    c.span,
                    'e.g. map("lengths.png", low: 5cm, high: 40cm)',
                )
            if given is not None and given != dim and c[key] != 0:
                self.fail(
                    codes.WRONG_UNIT,
                    f"a {what} map's '{key}' must be {describe_dim(dim)}, found "
                    f"{describe_dim(given)}",
                    c.spans.get(key, c.span),
                    'e.g. map("lengths.png", low: 5cm, high: 40cm)'
                    if dim == LENGTH
                    else 'plain numbers: map("density.png", low: 0, high: 1)',
                )
        return ir.ScalarMap(path=path, low=c["low"], high=c["high"], channel=c["channel"])

    def step(self, c: Any) -> ir.Step:
        if isinstance(c, float):
            return ir.FixedStep(c)
        return ir.AdaptiveStep(c["tolerance"], c["min"], c["max"])

    def step_budget(self, parts: dict[str, Any], max_steps: int, span: Span) -> None:
        lengths = [parts["length"]] + [r.length for r in parts["regions"] if r.length]
        longest = 0.0
        for model in lengths:
            if isinstance(model, ir.FixedLength):
                longest = max(longest, model.length)
            elif isinstance(model, ir.DiamondLength):
                longest = max(longest, model.top, model.back, model.left, model.right,
                              model.front, model.bottom)  # fmt: skip
            elif isinstance(model, ir.MapLength):
                longest = max(longest, model.map.low, model.map.high)
        step = parts["step"]
        smallest = step.size if isinstance(step, ir.FixedStep) else step.min_size
        ratio = longest / smallest if longest > 0 else 0.0  # inf for a huge length: no ceil
        if ratio - 1e-9 > max_steps:
            needed = (
                f"{math.ceil(ratio - 1e-9)}"
                if ratio < 1e15
                else (f"about {ratio:.3g}" if math.isfinite(ratio) else "countless")
            )
            self.fail(
                codes.BUDGET_EXCEEDED,
                f"a {_length_text(longest)} strand at {smallest * 1000:g}mm steps needs {needed} "
                f"steps, over the step limit max_steps = {max_steps}",
                span,
                f"raise max_steps (at most {limits.MAX_STEPS}) or take longer steps",
            )

    def falloff(self, c: Checked) -> ir.Falloff:
        cls = ir.FALLOFFS[c.kind]
        if cls is ir.ProductFalloff:
            return ir.ProductFalloff(factors=tuple(self.falloff(f) for f in c["factors"]))
        return cls(**{p.name: c[p.name] for p in own_params(cls, ir.Falloff)})

    def primitives(
        self, fields: list[tuple[str, Checked]] | None, regions: list[str], span: Span
    ) -> tuple[ir.Primitive, ...]:
        fields = fields or []
        if len(fields) > limits.MAX_PRIMITIVES:
            self.fail(
                codes.BUDGET_EXCEEDED,
                f"{len(fields)} field primitives, over the primitive limit of "
                f"{limits.MAX_PRIMITIVES}",
                span,
            )
        out = []
        failed = False
        for name, c in fields:
            try:
                out.append(self.primitive(name, c, regions))
            except _Fail:
                failed = True
        if failed:
            raise _Fail("fields")
        return tuple(out)

    def primitive(self, name: str, c: Checked, regions: list[str]) -> ir.Primitive:
        domain: tuple[str, ...]
        if c["domain"] is None:
            domain = tuple(regions)
        else:
            names = []
            for region, rspan in c["domain"]:
                if region not in regions:
                    self.fail(
                        codes.UNKNOWN_REGION,
                        f"field '{name}': no region '{region}' in this style",
                        rspan,
                        did_you_mean(region, regions) or f"regions: {', '.join(regions)}",
                    )
                names.append(region)
            domain = tuple(dict.fromkeys(names))
        cls = ir.PRIMITIVES[c.kind]
        return cls(
            name=name,
            strength=c["strength"],
            falloff=self.falloff(c["falloff"]),
            transform=c["transform"] or ir.IDENTITY,
            domain=domain,
            exclusive=c["exclusive"],
            **{p.name: c[p.name] for p in own_params(cls, ir.Primitive)},
        )

    def sweep(self, c: Checked) -> ir.Sweep:
        if c.kind == "straight":
            return ir.StraightSweep()
        pspan = c.spans.get("path", c.span)
        path = self.path(c["path"], pspan, "the sweep file", "sweep")
        fmt = c["format"]
        if fmt == "auto":
            found = formats.by_extension(path, "strands")
            if found is None:
                self.fail(
                    codes.UNSUPPORTED_FORMAT,
                    f"cannot tell the strand format of '{c['path']}' from its extension",
                    pspan,
                    f'name it: curves("...", format: tfx) ({", ".join(formats.STRAND_FORMATS)})',
                )
            fmt = found.name
        return ir.CurveSweep(
            path=path,
            format=fmt,
            scale=c["scale"],
            flip=tuple(sorted(set(c["flip"]))),
            transform=c["transform"] or ir.IDENTITY,
            match=c["match"],
        )

    def collision(self, c: Checked) -> ir.Collision:
        return ir.Collision(**_same_named(ir.Collision, c))

    def curl(self, c: Checked) -> ir.Curl | None:
        if c.kind == "none":
            return None
        scales = []
        for s in c["noise"]:
            variations = []
            for axis in ("x", "y"):
                vary = s[axis]
                if vary is None:
                    continue
                for param, ms in vary.values.items():
                    if ms is None:
                        continue
                    mean, std = ms
                    if std < 0:
                        self.fail(
                            codes.VALUE_OUT_OF_RANGE,
                            f"the standard deviation of {axis}.{param} must be >= 0",
                            vary.spans.get(param, vary.span),
                        )
                    variations.append(ir.Variation(axis, param, mean, std))
            rings, sectors = s["grid"]
            scales.append(ir.NoiseScale(rings, sectors, tuple(variations)))
        return ir.Curl(
            x=ir.Wave(**c["x"].values),
            y=ir.Wave(**c["y"].values),
            noise=tuple(scales),
            preset=c.preset or "custom",
            amount=self.optional_map(c["amount"], "curl amount"),
            locks=self.locks(c["locks"]),
        )

    def locks(self, c: Checked | None) -> ir.Locks | None:
        return None if c is None else ir.Locks(count=c["count"], phase=c["phase"])

    def optional_map(self, c: Checked | None, what: str) -> ir.ScalarMap | None:
        return None if c is None else self.painted(c, SCALAR, what)

    def cluster(self, c: Checked, curl: ir.Curl | None) -> ir.Cluster | None:
        if c.kind == "none":
            return None
        noise = curl.noise if curl is not None else ()
        if c["grid"] is not None:
            rings, sectors = c["grid"]
        elif c["scale"] is not None:
            if c["scale"] > len(noise):
                self.fail(
                    codes.VALUE_OUT_OF_RANGE,
                    f"cluster(scale: {c['scale']}): the curl has {len(noise)} noise scale"
                    f"{'s' if len(noise) != 1 else ''}",
                    c.spans.get("scale", c.span),
                    "scales count from 1 in the order of `noise`",
                )
            chosen = noise[c["scale"] - 1]
            rings, sectors = chosen.rings, chosen.sectors
        elif noise:
            finest = max(noise, key=lambda s: s.rings * s.sectors)
            rings, sectors = finest.rings, finest.sectors
        else:
            rings, sectors = 12, 24
        if c["strength"] is not None:
            return ir.Cluster("fraction", c["strength"], rings, sectors, c["grow"])
        return ir.Cluster("distance", c["distance"], rings, sectors, c["grow"])

    def render(self, c: Checked) -> ir.Render:
        cam = c["camera"]
        if isinstance(cam, str):
            camera = preset_camera(cam)
        else:
            eye, target = cam["eye"], cam["target"]
            if math.dist(eye, target) < 1e-6:
                self.fail(codes.VALUE_OUT_OF_RANGE, "camera(): eye and target coincide", cam.span)
            camera = ir.Camera(eye, target, cam["up"], cam["fov"], "custom")
        if c["lights"] is None:
            lights = DEFAULT_LIGHTS
        else:
            lights = tuple(
                ir.Light(li["direction"], li["colour"], li["intensity"]) for li in c["lights"]
            )
        hair_colour, melanin = c["hair_colour"], None
        if isinstance(hair_colour, Checked):  # melanin(...): the IR holds its colour too
            melanin = ir.Melanin(hair_colour["eumelanin"], hair_colour["pheomelanin"])
            hair_colour = melanin_colour(melanin.eumelanin, melanin.pheomelanin)
        transparent = c["background"] == "transparent"
        background = (0.0, 0.0, 0.0) if transparent else c["background"]
        width, height = c["size"]
        derived = dict(
            width=width,
            height=height,
            camera=camera,
            lights=lights,
            background=background,
            transparent=transparent,
            hair_colour=hair_colour,
            hair_melanin=melanin,
            scalp_colour=c["scalp_colour"]
            or tuple(
                0.35 * h + 0.65 * r for h, r in zip(c["head_colour"], hair_colour, strict=True)
            ),
        )
        return ir.Render(**{**_same_named(ir.Render, c), **derived})
