"""Stage 5, lower: the checked settings tree -> the IR (`ir.Style`).

Rules:
- Every default becomes explicit: no region declared means the default `scalp` region; no
  domain means every region; no lights means the default key and fill lights.
- Directions and plane normals are normalised (a zero vector is E0503); r0 < r1 for Eq. (2).
- Cross references are checked: domain names (E0504), the cluster's noise scale, shares.
- Budgets that the script alone decides are checked here (E0506): primitives, and the steps a
  strand of the longest fixed or diamond length needs at the smallest step.
- File paths (meshes, sweeps) are resolved against the folder of the script that names them and
  stored relative to the working directory (E0510 when the file does not exist)."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

from . import ir
from .check import Checked
from .diagnostics import Diagnostics, Span, did_you_mean
from .schema import CAMERA_PRESETS, MAX_PRIMITIVES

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

# A head of about 25 cm with some hair below it: a 30 degree vertical field of view 0.75 m away
# sees 0.40 m top to bottom.
PRESET_TARGET: tuple[float, float, float] = (0.0, -0.03, 0.0)
PRESET_DISTANCE = 0.75
PRESET_FOV = math.radians(30.0)
# The three-quarter view: 45 degrees towards the character's left, 10 degrees above.
_THREE_QUARTER_AZIMUTH = math.radians(45.0)
_THREE_QUARTER_ELEVATION = math.radians(10.0)

# curves(...) with format "auto": the strand format by file extension (else E0511)
SWEEP_FORMATS = {
    ".hair": "cyhair",
    ".data": "usc",
    ".tfx": "tfx",
    ".glb": "gltf",
    ".gltf": "gltf",
    ".usda": "usd",
    ".usdc": "usd",
    ".usd": "usd",
    ".obj": "obj",
}

DEFAULT_LIGHTS = (
    ir.Light(direction=(0.45, 0.65, 0.62), colour=(1.0, 0.97, 0.92), intensity=1.0),
    ir.Light(direction=(-0.6, 0.2, 0.3), colour=(0.75, 0.8, 1.0), intensity=0.35),
)


def preset_camera(name: str) -> ir.Camera:
    """The named camera preset (front, back, left, right, three_quarter) as an IR camera.

    "left" looks at the character's left side (the eye is at +X), "right" at -X."""
    if name == "three_quarter":
        ce, se = math.cos(_THREE_QUARTER_ELEVATION), math.sin(_THREE_QUARTER_ELEVATION)
        direction = (
            math.sin(_THREE_QUARTER_AZIMUTH) * ce,
            se,
            math.cos(_THREE_QUARTER_AZIMUTH) * ce,
        )
    else:
        directions = {
            "front": (0.0, 0.0, 1.0),
            "back": (0.0, 0.0, -1.0),
            "left": (1.0, 0.0, 0.0),
            "right": (-1.0, 0.0, 0.0),
        }
        if name not in directions:
            known = ", ".join(CAMERA_PRESETS)
            raise ValueError(f"unknown camera preset {name!r}; expected one of {known}")
        direction = directions[name]
    eye = tuple(t + PRESET_DISTANCE * d for t, d in zip(PRESET_TARGET, direction, strict=True))
    return ir.Camera(
        eye=(float(eye[0]), float(eye[1]), float(eye[2])),
        target=PRESET_TARGET,
        up=(0.0, 1.0, 0.0),
        fov=PRESET_FOV,
        preset=name,
    )


class _Fail(Exception):
    pass


class Lowerer:
    def __init__(self, diags: Diagnostics, folders: dict[str, Path | None], source: str):
        self.diags = diags
        self.folders = folders
        self.source = source

    def fail(self, code: str, message: str, span: Span, hint: str | None = None):
        self.diags.error(code, message, span, hint)
        raise _Fail(message)

    # ------------------------------------------------------------ the style
    def style(self, name: str, c: Checked, seed: int) -> ir.Style | None:
        parts: dict[str, Any] = {}
        steps = [
            ("regions", lambda: self.regions(c["regions"], c.span)),
            ("head", lambda: self.head(c["head"])),
            ("length", lambda: self.length(c["length"], c.spans.get("length", c.span))),
            ("step", lambda: self.step(c["step"], c.spans.get("step", c.span))),
            ("sweep", lambda: self.sweep(c["sweep"])),
            ("collision", lambda: self.collision(c["collision"])),
            ("curl", lambda: self.curl(c["curl"])),
            ("render", lambda: self.render(c["render"])),
        ]
        for key, fn in steps:
            try:
                parts[key] = fn()
            except _Fail:
                parts[key] = None
        region_names = [r.name for r in parts["regions"] or ()]
        try:
            parts["primitives"] = self.primitives(c["fields"], region_names, c.span)
        except _Fail:
            parts["primitives"] = None
        try:
            parts["cluster"] = self.cluster(c["cluster"], parts["curl"])
        except _Fail:
            parts["cluster"] = None
        if any(v is None for v in parts.values()):
            return None
        try:
            self.step_budget(parts, c["max_steps"], c.spans.get("max_steps", c.span))
        except _Fail:
            return None
        return ir.Style(
            name=name,
            source=self.source,
            seed=seed,
            hairs=c["hairs"],
            head=parts["head"],
            regions=parts["regions"],
            length=parts["length"],
            step=parts["step"],
            max_steps=c["max_steps"],
            integrator=c["integrator"],
            primitives=parts["primitives"],
            pliability=c["pliability"],
            sweep=parts["sweep"],
            collision=parts["collision"],
            curl=parts["curl"],
            cluster=parts["cluster"],
            render=parts["render"],
        )

    # ------------------------------------------------------------ pieces
    def path(self, text: str, span: Span, what: str) -> str:
        folder = self.folders.get(span.file)
        p = Path(text)
        if not p.is_absolute() and folder is not None:
            p = folder / p
        if not p.is_file():
            self.fail(
                "E0510",
                f"{what} '{text}' does not exist",
                span,
                "paths are relative to the script that names them",
            )
        try:
            rel = os.path.relpath(p)
        except ValueError:
            rel = str(p)
        return rel.replace(os.sep, "/")

    def head(self, c: Checked) -> ir.Head:
        transform = c["transform"] or ir.IDENTITY
        if c.kind == "builtin":
            return ir.BuiltinHead(transform=transform)
        path = self.path(c["path"], c.spans.get("path", c.span), "the head mesh")
        ext = Path(path).suffix.lower()
        if ext not in (".obj", ".gltf", ".glb"):
            self.fail(
                "E0511",
                f"'{c['path']}' is not a mesh hairc reads (OBJ, glTF, GLB)",
                c.spans.get("path", c.span),
                "convert it to .obj or .glb",
            )
        return ir.MeshHead(path=path, scale=c["scale"], transform=transform)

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
            points = [ir.ContourPoint(azimuth, polar) for azimuth, polar in r["contour"]]
            length = None
            if r["length"] is not None:
                try:
                    length = self.length(r["length"], r.spans.get("length", r.span))
                except _Fail:
                    failed = True
            share = r["share"]
            if share is None:
                all_explicit = False
            else:
                explicit += share
            out.append(ir.Region(name, tuple(points), share, length, r["sampling"]))
        if failed:
            raise _Fail("regions")
        if explicit > 1.0 + 1e-9 or (all_explicit and abs(explicit - 1.0) > 1e-6):
            first = next(iter(regions.values()))
            self.fail(
                "E0503",
                f"the regions' shares add up to {explicit * 100:g}%"
                + (", not 100%" if all_explicit else ", over 100%"),
                first.spans.get("share", first.span),
                "shares are fractions of `hairs`; leave one out to give it the rest",
            )
        return tuple(out)

    def plane(self, c: Checked) -> ir.Plane:
        normal = self.unit(c["normal"], c.spans.get("normal", c.span), "the plane normal")
        if c["point"] is not None:
            offset = sum(n * p for n, p in zip(normal, c["point"], strict=True))
        else:
            offset = c["offset"] or 0.0
        return ir.Plane(normal, offset)

    def bsp_node(self, c: Checked) -> ir.BspNode:
        if c.kind == "cut":
            return ir.BspCut(self.plane(c))
        return ir.BspSplit(self.plane(c), self.bsp_node(c["above"]), self.bsp_node(c["below"]))

    def length(self, c: Any, span: Span) -> ir.LengthModel:
        if isinstance(c, float):
            return ir.FixedLength(c)
        if c.kind == "bsp":
            return ir.BspLength(self.bsp_node(c["root"]))
        values = {k: c[k] for k in ("top", "bottom", "front", "back", "left", "right")}
        return ir.DiamondLength(**values)

    def step(self, c: Any, span: Span) -> ir.Step:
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
        step = parts["step"]
        smallest = step.size if isinstance(step, ir.FixedStep) else step.min_size
        needed = math.ceil(longest / smallest - 1e-9) if longest > 0 else 0
        if needed > max_steps:
            self.fail(
                "E0506",
                f"a {longest * 100:g}cm strand at {smallest * 1000:g}mm steps needs {needed} "
                f"steps, over the step limit max_steps = {max_steps}",
                span,
                "raise max_steps (at most 20000) or take longer steps",
            )

    def unit(self, v: tuple[float, float, float], span: Span, what: str):
        n = math.sqrt(sum(x * x for x in v))
        if n < 1e-12:
            self.fail("E0503", f"{what} must not be the zero vector", span)
        return (v[0] / n, v[1] / n, v[2] / n)

    def falloff(self, c: Checked) -> ir.Falloff:
        k = c.kind
        if k == "constant":
            return ir.ConstantFalloff(c["value"])
        if k == "inverse_power":
            return ir.InversePowerFalloff(c["s0"], c["r0"], c["e"])
        if k == "smooth":
            return ir.SmoothFalloff(c["s0"], c["s1"], c["r0"], c["r1"])
        if k == "exponential":
            return ir.ExponentialFalloff(c["s0"], c["scale"])
        return ir.ProductFalloff(tuple(self.falloff(f) for f in c["factors"]))

    def primitives(
        self, fields: list[tuple[str, Checked]] | None, regions: list[str], span: Span
    ) -> tuple[ir.Primitive, ...]:
        fields = fields or []
        if len(fields) > MAX_PRIMITIVES:
            self.fail(
                "E0506",
                f"{len(fields)} field primitives, over the primitive limit of {MAX_PRIMITIVES}",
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
        common = {"strength", "falloff", "transform", "domain"}
        params: dict[str, Any] = {k: v for k, v in c.values.items() if k not in common}
        if "direction" in params:
            params["direction"] = self.unit(
                params["direction"], c.spans.get("direction", c.span), "the direction"
            )
        domain: tuple[str, ...]
        if c["domain"] is None:
            domain = tuple(regions)
        else:
            names = []
            for region, rspan in c["domain"]:
                if region not in regions:
                    self.fail(
                        "E0504",
                        f"field '{name}': no region '{region}' in this style",
                        rspan,
                        did_you_mean(region, regions) or f"regions: {', '.join(regions)}",
                    )
                names.append(region)
            domain = tuple(dict.fromkeys(names))
        kind = {"uniform_field": "uniform", "volume_wave": "wave"}.get(c.kind, c.kind)
        return ir.Primitive(
            name=name,
            kind=kind,
            strength=c["strength"],
            falloff=self.falloff(c["falloff"]),
            transform=c["transform"] or ir.IDENTITY,
            domain=domain,
            params=tuple(sorted(params.items())),
        )

    def sweep(self, c: Checked) -> ir.Sweep:
        if c.kind == "straight":
            return ir.StraightSweep()
        pspan = c.spans.get("path", c.span)
        path = self.path(c["path"], pspan, "the sweep file")
        fmt = c["format"]
        if fmt == "auto":
            fmt = SWEEP_FORMATS.get(Path(path).suffix.lower())
            if fmt is None:
                self.fail(
                    "E0511",
                    f"cannot tell the strand format of '{c['path']}' from its extension",
                    pspan,
                    'name it: curves("...", format: tfx) (cyhair, usc, tfx, gltf, usd or obj)',
                )
        return ir.CurveSweep(
            path=path,
            format=fmt,
            scale=c["scale"],
            flip=tuple(sorted(set(c["flip"]))),
            transform=c["transform"] or ir.IDENTITY,
            match=c["match"],
        )

    def collision(self, c: Checked) -> ir.Collision:
        return ir.Collision(c["enabled"], c["resolution"], c["margin"])

    def curl(self, c: Checked) -> ir.Curl:
        if c.kind == "none":
            return ir.NO_CURL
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
                            "E0503",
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
        )

    def cluster(self, c: Checked, curl: ir.Curl | None) -> ir.Cluster:
        if c.kind == "none":
            return ir.NO_CLUSTER
        noise = curl.noise if curl is not None else ()
        if c["grid"] is not None:
            rings, sectors = c["grid"]
        elif c["scale"] is not None:
            if c["scale"] > len(noise):
                self.fail(
                    "E0503",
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
                self.fail("E0503", "camera(): eye and target coincide", cam.span)
            camera = ir.Camera(eye, target, self.unit(cam["up"], cam.span, "up"), cam["fov"],
                               "custom")  # fmt: skip
        if c["lights"] is None:
            lights = DEFAULT_LIGHTS
        else:
            lights = tuple(
                ir.Light(
                    self.unit(li["direction"], li.span, "the light direction"),
                    li["colour"],
                    li["intensity"],
                )
                for li in c["lights"]
            )
        transparent = c["background"] == "transparent"
        background = (0.0, 0.0, 0.0) if transparent else c["background"]
        width, height = c["size"]
        return ir.Render(
            width=width,
            height=height,
            supersample=c["supersample"],
            camera=camera,
            lights=lights,
            ambient=c["ambient"],
            background=background,
            transparent=transparent,
            hair_colour=c["hair_colour"],
            hair_colour_variation=c["hair_colour_variation"],
            root_width=c["root_width"],
            tip_width=c["tip_width"],
            specular=c["specular"],
            shininess=c["shininess"],
            head_colour=c["head_colour"],
            scalp_colour=c["scalp_colour"]
            or tuple(
                0.35 * h + 0.65 * r for h, r in zip(c["head_colour"], c["hair_colour"], strict=True)
            ),
            shadows=c["shadows"],
            shadow_resolution=c["shadow_resolution"],
        )
