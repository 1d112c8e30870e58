"""hairc from Python: `import hairc`, then compile, grow, render, export.

    style = hairc.compile("stdlib:waves", set={"curl.magnitude": "3mm"}, seed=7, hairs=5000)
    groom = hairc.grow(style)            # numpy arrays: points, offsets, roots, per strand
    image = hairc.render(groom)          # linear RGBA float32 (height, width, 4)
    hairc.export(groom, "waves.data")    # any `hairc build` format, by extension

The command line (`hairc build`, `hairc render`) and the batch runner (`hairc batch`) go through
these functions, so a script and the command give the same bytes. A script's mistakes raise
`CompileError`, which carries the diagnostics (and their text, file:line:col with the source
line); the runtime raises the typed errors of `hairc.errors`. Nothing here prints.

This module imports only the standard library at import time: the compiler, numpy and the
runtime are imported by the functions that need them, so `import hairc` stays light."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

    from .diagnostics import Diagnostic
    from .ir.types import Style

__all__ = ["CompileError", "Groom", "check_render", "compile", "export", "grow", "render"]

# A stage callback: (the stage's name, its seconds), called as each stage of `grow` ends.
StageCallback = Callable[[str, float], None]


class CompileError(Exception):
    """A script (or IR file) that does not compile: `diagnostics` (hairc.diagnostics.Diagnostic,
    each with its stable code and span) and `text`, all of them rendered as `hairc check` shows
    them (file:line:col: error: message [code], the source line and a caret)."""

    def __init__(self, diagnostics: Sequence[Diagnostic], text: str):
        super().__init__(text)
        self.diagnostics = tuple(diagnostics)
        self.text = text

    def __reduce__(self) -> tuple:  # pickles whole (a Dask worker's error reaches the client)
        return (CompileError, (self.diagnostics, self.text))

    @property
    def codes(self) -> tuple[str, ...]:
        """The codes of the diagnostics, in order (E0301, ...)."""
        return tuple(str(d.code) for d in self.diagnostics)

    @property
    def wrong_setting(self) -> bool:
        """True when a `set=` override (a `--set`) is itself wrong: malformed, or a path or
        value the style does not take."""
        return any(d.span.file.startswith("<--set") for d in self.diagnostics)


def _value_text(value: Any) -> str:
    """A `set=` value as the language writes it: a str as it is (`"3mm"`, `"front"`), a bool
    as true/false, a number by its shortest exact digits, a tuple as `(x, y, z)`."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(_value_text(v) for v in value) + ")"
    raise TypeError(f"a set= value must be a str, number, bool or tuple, not {type(value)}")


def settings_list(
    set: Mapping[str, Any] | Iterable[str] | None = None,
    seed: int | None = None,
    hairs: int | None = None,
) -> list[str]:
    """The `--set PATH=VALUE` texts of `set=`, `hairs=` and `seed=`, in the order the command
    line gives them (`--set`s, then --hairs, then --seed)."""
    if set is None:
        out: list[str] = []
    elif isinstance(set, Mapping):
        out = [f"{path}={_value_text(value)}" for path, value in set.items()]
    elif isinstance(set, str):
        raise TypeError("set= takes a mapping {path: value} or a list of 'PATH=VALUE' texts")
    else:
        out = [str(s) for s in set]
    if hairs is not None:
        out.append(f"hairs={int(hairs)}")
    if seed is not None:
        out.append(f"seed={int(seed)}")
    return out


def _is_text(source: str) -> bool:
    """A `compile` source that is script text rather than a path: it has a newline or a brace
    (paths have neither; `stdlib:NAME` is a path)."""
    return not source.startswith("stdlib:") and ("\n" in source or "{" in source)


def compile(
    source: str | os.PathLike[str],
    *,
    set: Mapping[str, Any] | Iterable[str] | None = None,
    seed: int | None = None,
    hairs: int | None = None,
    style: str | None = None,
) -> Style:
    """The IR (`hairc.ir.Style`) of a script: `source` is a path, `stdlib:NAME`, a compiled
    NAME.ir.json, or the script's text itself (imports then resolve from the current folder).
    `set` overrides settings as `--set` does ({"render.camera": "front", "curl.magnitude":
    "3mm"}: a str value is written in the language, with its unit), `seed` and `hairs` as
    `--seed` and `--hairs`; `style` picks one style of a file that declares several (default:
    the last). Raises CompileError with the diagnostics."""
    from .compiler.pipeline import compile_target
    from .diagnostics import render_all

    settings = settings_list(set, seed, hairs)
    target = os.fspath(source)
    if not isinstance(target, str):
        raise TypeError("a source is a str or a path")
    if not _is_text(target) and target.lower().endswith(".json"):
        if settings or style is not None:
            raise ValueError(
                f"{target} is compiled IR: set=, seed=, hairs= and style= apply to scripts"
            )
        return _read_ir(target)
    if _is_text(target):
        result = compile_target("<string>", style=style, settings=settings, text=target)
    else:
        result = compile_target(target, style=style, settings=settings)
    if result.style is None:
        raise CompileError(result.diagnostics, render_all(result.diagnostics, result.sources))
    return result.style


def _read_ir(target: str) -> Style:
    from .compiler.resolve import read_source
    from .diagnostics import Diagnostics, SourceCache, render_all
    from .ir import IRError, from_json

    diags = Diagnostics()
    sources = SourceCache()
    found = read_source(target, diags)
    if found is None:
        raise CompileError(diags.sorted(), render_all(diags.sorted(), sources))
    shown, text = found
    try:
        return from_json(text, shown)
    except IRError as exc:
        sources.add(shown, exc.text)
        raise CompileError([exc.diagnostic], render_all([exc.diagnostic], sources)) from None


@dataclass(frozen=True, eq=False)
class Groom:
    """A grown style as numpy arrays (a structure of arrays, metres, Y up, the world frame):

    points:      float32 (V, 3); strand i is points[offsets[i]:offsets[i + 1]], root first
    offsets:     int64 (N + 1,), offsets[0] == 0 and offsets[-1] == V
    region:      int16 (N,), each strand's scalp region (an index into `region_names`)
    root_normal: float32 (N, 3), the scalp's normal at each root
    root_map:    float32 (N, 2), each root's (azimuth, polar) on the flattened scalp map
    roots, count, lengths(): the roots (N, 3), N, the arc length of each strand

    `style` is the IR it was grown from, `timings` the seconds of each stage of growing."""

    style: Style
    points: np.ndarray
    offsets: np.ndarray
    region: np.ndarray
    root_normal: np.ndarray
    root_map: np.ndarray
    timings: Mapping[str, float]
    runtime: Any = field(repr=False)  # runtime.pipeline.Groom: the head, the centroid, the fit

    @property
    def count(self) -> int:
        return int(self.offsets.shape[0] - 1)

    @property
    def roots(self) -> np.ndarray:
        return self.points[self.offsets[:-1]]

    @property
    def region_names(self) -> tuple[str, ...]:
        return tuple(r.name for r in self.style.regions)

    def strand(self, i: int) -> np.ndarray:
        return self.points[self.offsets[i] : self.offsets[i + 1]]

    def lengths(self) -> np.ndarray:
        """float64 (N,): the arc length of each strand, metres."""
        from .runtime.export.npz import strand_lengths

        return strand_lengths(self.points, self.offsets)


def _wrap(grown: Any) -> Groom:
    s = grown.strands
    return Groom(
        grown.style,
        s.points,
        s.offsets,
        s.region,
        s.root_normal,
        s.root_map,
        dict(grown.timings),
        grown,
    )


def grow(style: Style, *, on_stage: StageCallback | None = None) -> Groom:
    """Grow a compiled style (head, scalp, collision, shearing, sweeps, trace, offsets and
    clustering: `hairc.runtime.pipeline`). `on_stage(name, seconds)` is called as each stage
    ends (a progress bar). Raises `hairc.errors.HaircRuntimeError` subclasses (an input file,
    a budget)."""
    import inspect

    from .runtime import pipeline

    if on_stage is not None and "on_stage" in inspect.signature(pipeline.grow).parameters:
        return _wrap(pipeline.grow(style, on_stage=on_stage))
    return _wrap(pipeline.grow(style))


def _runtime_groom(groom: Groom, style: Style | None) -> Any:
    """The runtime's groom to render, with `style`'s render settings when given: a style that
    differs from the groom's in `render` only (the same script compiled with other `render.*`
    settings), so its strands are the ones this groom holds."""
    if style is None or style == groom.style:
        return groom.runtime
    if dataclasses.replace(style, render=groom.style.render) != groom.style:
        raise ValueError("style= differs from the groom's style beyond its render settings")
    return dataclasses.replace(groom.runtime, style=style)


ENGINES = ("builtin", "mitsuba")


def check_render(
    style: Style,
    path: str | os.PathLike[str] | None = None,
    engine: str = "builtin",
    spp: int | None = None,
) -> int | None:
    """What `render` checks before any work: the picture's path (extension, folder), the
    image budget (builtin) or that Mitsuba loads and the samples (mitsuba). Returns the
    samples per pixel the path tracer will take (None for builtin)."""
    from .runtime.image_io import check_image_path

    if path is not None:
        check_image_path(path)
    if engine == "mitsuba":
        from .runtime.render import mitsuba

        mitsuba.load()  # DependencyError when the extra is missing
        return mitsuba.check_spp(mitsuba.DEFAULT_SPP if spp is None else spp)
    if engine != "builtin":
        raise ValueError(f"unknown engine {engine!r}; expected one of {', '.join(ENGINES)}")
    from .runtime.render import check_render_settings

    check_render_settings(style.render)
    return None


def render(
    groom: Groom,
    path: str | os.PathLike[str] | None = None,
    *,
    style: Style | None = None,
    engine: str = "builtin",
    spp: int | None = None,
    stats: dict[str, float] | None = None,
) -> np.ndarray:
    """The groom's picture by its style's render settings: linear RGBA float32 (height,
    width, 4), alpha premultiplied. With `path` it is also written there (.png, .exr, .tif,
    with hairc's metadata), as `hairc render` writes it. `style`: the same script compiled
    with other `render.*` settings (another camera, a smaller picture), rendered without
    growing again. `engine`: "builtin" (the rasteriser) or "mitsuba" (the path tracer, `spp`
    samples per pixel; `pip install 'hairc[mitsuba]'`). `stats`, a dict, receives the
    built-in renderer's seconds per stage (head, attributes, projection, shadows, shading,
    binning, raster, composite + filter) and the picture's write ("write")."""
    import time

    from .runtime import pipeline

    grown = _runtime_groom(groom, style)
    spp = check_render(grown.style, path, engine, spp)
    if engine == "mitsuba":
        image = pipeline.render_groom_mitsuba(grown, spp)
    else:
        image = pipeline.render_groom(grown, stats=stats)
    if path is not None:
        start = time.perf_counter()
        from .runtime.image_io import write_image

        metadata = pipeline.image_metadata(grown.style)
        if engine == "mitsuba":
            from .runtime.render import mitsuba

            metadata.update(
                {
                    "hairc:engine": engine,
                    "hairc:spp": str(spp),
                    "hairc:mitsuba": str(mitsuba.load().__version__),
                }
            )
        write_image(path, image, metadata)
        if stats is not None:
            stats["write"] = time.perf_counter() - start
    return image


def check_export(path: str | os.PathLike[str], format: str | None = None) -> str:
    """The format `export` writes `path` in (`format`, else by the extension), checked with
    the path's folder before any work (hairc.errors.OutputError)."""
    from .runtime.export import output_format

    return output_format(path, format)


def export(groom: Groom, path: str | os.PathLike[str], format: str | None = None) -> None:
    """Write the groom to `path` in `format` (a name of `hairc build --format`: usc for
    USC-HairSalon .data, npz, cyhair, glb, gltf, usd, obj, tfx; default: by the extension),
    atomically, as `hairc build` writes it."""
    from .runtime.export import write_groom

    write_groom(groom.runtime, path, check_export(path, format))
