"""The reference tables of the docs, generated from the registries so they cannot drift: the
primitives and falloffs (`ir.PRIMITIVES`, `ir.FALLOFFS`, their parameters with units, ranges
and defaults), the file formats (`ir.formats`) and the error codes (`hairc.codes`).

`python -m hairc.reference` (`make docs`) rewrites the marked blocks of the docs
(`<!-- generated: NAME -->` ... `<!-- end: NAME -->`) and docs/ERRORS.md; `--check` only reports
a stale file (the test suite runs it)."""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path

from . import codes, ir
from .ir import formats
from .ir.spec import (
    REQUIRED,
    ColourT,
    Int,
    OneOf,
    Param,
    Q,
    VecT,
    describe_type,
    own_params,
    params_of,
)
from .ir.units import ANGLE, LENGTH

DOCS = Path(__file__).resolve().parents[2] / "docs"


def _number(x: float, dim: object) -> str:
    if dim == LENGTH:
        if x == 0:
            return "0"
        return f"{x * 1000:g}mm" if abs(x) < 0.01 else f"{x * 100:g}cm"
    if dim == ANGLE:
        return f"{math.degrees(x):g}deg"
    return f"{x:g}"


def _range(t: Q) -> str:
    if t.lo is None and t.hi is None:
        return ""
    lo = "" if t.lo is None else ("> " if t.lo_open else ">= ") + _number(t.lo, t.dim)
    hi = "" if t.hi is None else ("< " if t.hi_open else "<= ") + _number(t.hi, t.dim)
    return ", ".join(x for x in (lo, hi) if x)


def _type(p: Param) -> str:
    t = p.type
    if t in ("record", "regions", "fields"):
        return "a block" if t == "record" else "declarations"
    if isinstance(t, Int):
        bounds = f"{t.lo}..{t.hi}" if t.hi is not None else f">= {t.lo}"
        return f"a whole number ({bounds})" if t.lo is not None else "a whole number"
    if isinstance(t, Q):
        text = describe_type(t)
        bounds = _range(t)
        return f"{text} ({bounds})" if bounds else text
    if isinstance(t, VecT) and t.unit:
        return "a direction (x, y, z), normalised"
    return describe_type(t)


def _default(p: Param) -> str:
    d = p.default
    if d is REQUIRED:
        return "required"
    if d is None:
        return {"transform": "identity", "domain": "every region"}.get(p.name, "none")
    if isinstance(d, str):
        return f"`{d}()`" if d in ir.FALLOFFS else f"`{d}`"
    if isinstance(d, bool):
        return "`true`" if d else "`false`"
    if isinstance(d, float | int) and isinstance(p.type, Q):
        return _number(float(d), p.type.dim)
    if isinstance(d, float | int) and isinstance(p.type, OneOf):
        dims = [o.dim for o in p.type.options if isinstance(o, Q)]
        return _number(float(d), dims[0]) if dims else f"`{d}`"
    if isinstance(d, tuple) and _is_colour(p.type) and len(d) == 3:
        return "`#" + "".join(f"{round(c * 255):02x}" for c in d) + "`"
    if isinstance(d, tuple):
        return "`(" + ", ".join(f"{x:g}" for x in d) + ")`"
    return f"`{d}`"


def _is_colour(t: object) -> bool:
    if isinstance(t, ColourT):
        return True
    return isinstance(t, OneOf) and any(isinstance(o, ColourT) for o in t.options)


def _params(params: tuple[Param, ...]) -> str:
    if not params:
        return "none"
    return "<br>".join(f"`{p.name}`: {_type(p)}, {_default(p)}" for p in params)


def settings_table(block: str) -> str:
    """The settings of the style, or of one of its blocks (render, collision, region)."""
    from .compiler import schema

    table = {"style": schema.STYLE, "region": schema.REGION, **schema.BLOCKS}[block]
    rows = ["| setting | type | default | what it does |", "| --- | --- | --- | --- |"]
    for p in table.params:
        rows.append(f"| `{p.name}` | {_type(p)} | {_default(p)} | {p.doc} |")
    return "\n".join(rows) + "\n"


def primitives_table() -> str:
    rows = ["| primitive | what it is | parameters (type, default) |", "| --- | --- | --- |"]
    for cls in ir.PRIMITIVES:
        rows.append(f"| `{cls.kind}` | {cls.summary} | {_params(own_params(cls, ir.Primitive))} |")
    common = ", ".join(f"`{p.name}` ({_default(p)})" for p in params_of(ir.Primitive))
    return "\n".join(rows) + f"\n\nEvery primitive also takes {common}.\n"


def falloffs_table() -> str:
    rows = ["| falloff | what it is | parameters (type, default) |", "| --- | --- | --- |"]
    for cls in ir.FALLOFFS:
        rows.append(f"| `{cls.kind}` | {cls.summary} | {_params(params_of(cls))} |")
    return "\n".join(rows) + "\n"


def formats_table() -> str:
    roles = (("strands", "`curves(...)` sweep"), ("mesh", "`mesh(...)` head"),
             ("output", "`hairc build -o`"), ("image", "`hairc render -o`"))  # fmt: skip
    rows = ["| format | extensions | what | " + " | ".join(r for _, r in roles) + " |"]
    rows.append("| --- | --- | --- |" + " --- |" * len(roles))
    for f in formats.FORMATS:
        marks = " | ".join("yes" if getattr(f, key) else "" for key, _ in roles)
        rows.append(f"| `{f.name}` | {' '.join(f.extensions)} | {f.title} | {marks} |")
    return "\n".join(rows) + "\n"


def components_table() -> str:
    """The standard library's components: their parameters and what each does."""
    from .compiler.components import stdlib_components

    rows = ["| component | what it is | parameters (type = default) |", "| --- | --- | --- |"]
    for c in stdlib_components():
        params = "<br>".join(f"`{p}`" for p in c.params) or "none"
        rows.append(f"| `{c.name}` | {c.summary.replace('|', chr(92) + '|')} | {params} |")
    return "\n".join(rows) + "\n"


def landmarks_table() -> str:
    """The head's landmarks: their scalp-map places and points on the built-in head."""
    rows = [
        "| landmark | map place (azimuth, polar) | on the built-in head (cm) | what it marks |",
        "| --- | --- | --- | --- |",
    ]
    for name, (azimuth, polar, what) in ir.LANDMARKS.items():
        point = ", ".join(f"{x * 100:.2f}" for x in ir.REFERENCE[name])
        rows.append(f"| `head.{name}` | ({azimuth:g}deg, {polar:g}deg) | ({point}) | {what} |")
    centre = ", ".join(f"{x * 100:.2f}" for x in ir.REFERENCE_CENTROID)
    rows.append(f"| `head.centroid` | | ({centre}) | the scalp centroid, the map's centre |")
    return "\n".join(rows) + "\n"


def codes_table() -> str:
    rows = ["| code | what |", "| --- | --- |"]
    rows += [f"| [{c}](ERRORS.md#{c.lower()}) | {c.title} |" for c in codes.CODES.values()]
    return "\n".join(rows) + "\n"


def errors_page() -> str:
    out = [
        "# Error codes",
        "",
        "Every error hairc reports has one of these stable codes (a code never changes meaning).",
        "This page is generated from `src/hairc/codes.py` by `make docs`.",
        "",
    ]
    for c in codes.CODES.values():
        out += [f"## {c}", "", f"**{c.title}.** {c.explanation}", ""]
    return "\n".join(out)


BLOCKS: dict[str, Callable[[], str]] = {
    "settings": lambda: settings_table("style"),
    "region": lambda: settings_table("region"),
    "collision": lambda: settings_table("collision"),
    "render": lambda: settings_table("render"),
    "primitives": primitives_table,
    "falloffs": falloffs_table,
    "formats": formats_table,
    "codes": codes_table,
    "components": components_table,
    "landmarks": landmarks_table,
}
_BLOCK = re.compile(r"(<!-- generated: (\w+) -->\n)(.*?)(<!-- end: \2 -->)", re.S)


def rendered(text: str) -> str:
    """`text` with every generated block filled in anew."""

    def fill(m: re.Match[str]) -> str:
        name = m.group(2)
        if name not in BLOCKS:
            raise KeyError(f"no generated block named {name!r}")
        return m.group(1) + BLOCKS[name]() + m.group(4)

    return _BLOCK.sub(fill, text)


def outputs(docs: Path = DOCS) -> dict[Path, str]:
    """Every generated file with its current text."""
    out = {docs / "ERRORS.md": errors_page()}
    for path in sorted(docs.glob("*.md")):
        if path.name != "ERRORS.md" and "<!-- generated:" in path.read_text(encoding="utf-8"):
            out[path] = rendered(path.read_text(encoding="utf-8"))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hairc.reference")
    parser.add_argument("--check", action="store_true", help="report stale files, change none")
    opts = parser.parse_args(argv)
    stale = []
    for path, text in outputs().items():
        if not path.exists() or path.read_text(encoding="utf-8") != text:
            stale.append(path)
            if not opts.check:
                path.write_text(text, encoding="utf-8")
    for path in stale:
        print(f"{path}: {'stale (run make docs)' if opts.check else 'rewritten'}", file=sys.stderr)
    return 1 if stale and opts.check else 0


if __name__ == "__main__":
    raise SystemExit(main())
