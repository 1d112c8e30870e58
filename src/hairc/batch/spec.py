"""The batch spec: a small line-based file (docs/BATCH.md), checked like a script.

    // 200 wavy styles
    style = stdlib:waves                  // or: style ~ choice(stdlib:waves, "mine.hair")
    count = 200
    seed = 1
    set render.supersample = 2            // the same for every item
    hairs ~ choice(10000, 20000)          // drawn per item
    curl.x.A ~ uniform(1mm, 6mm)
    strands = usc, npz                    // `hairc build` formats
    renders = front, three_quarter        // a picture from each named camera
    thumbnail = 128                       // a small picture, the style's own camera

Rules, each with its code: a line is `KEY = VALUE`, `set PATH = VALUE` or `PATH ~
DISTRIBUTION(ARGS)` (E0801); keys are known, given once, `style` and `count` required, a
setting set or drawn once (E0802); distributions and their arguments (E0803); values and
limits (E0804). Diagnostics point at the text (file:line:col, a caret).

Item k draws each setting from its own stream, seeded by (the spec's seed, k, the setting's
path), and its style's seed from (the spec's seed, k): the items do not depend on the number
of workers or their order, and adding a drawn setting leaves the others' values as they
were."""

from __future__ import annotations

import hashlib
import json
import math
import re
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from .. import __version__, codes
from ..diagnostics import Diagnostic, Diagnostics, SourceCache, Span, did_you_mean

MAX_SPEC_BYTES = 1024 * 1024  # the largest spec file read
MAX_ITEMS = 1_000_000  # items in one dataset
MAX_SETTINGS = 256  # `set` lines and drawn settings together
MAX_CHOICES = 10_000  # arguments of one choice(...)
MAX_RENDERS = 8  # named cameras per item
MIN_THUMBNAIL, MAX_THUMBNAIL = 16, 1024  # pixels on a side
MAX_SEED = 2**63 - 1
MAX_PRECHECK = 24  # compiles of the base styles before the batch starts
DEFAULT_STRANDS = ("npz",)

KEYS = ("style", "count", "seed", "strands", "renders", "thumbnail")
DISTRIBUTIONS = {
    "uniform": "uniform(LO, HI): any value from LO to HI",
    "normal": "normal(MEAN, SD): a normal distribution",
    "randint": "randint(LO, HI): a whole number from LO to HI, both included",
    "choice": "choice(A, B, ...): one of the values, each as likely",
}

_PATH = r"[A-Za-z_][A-Za-z_0-9]*(?:\.(?:[A-Za-z_][A-Za-z_0-9]*|\d+))*"
_SET_LINE = re.compile(rf"(\s*)set(\s+)({_PATH})\s*=\s*(.*?)\s*$")
_LINE = re.compile(rf"(\s*)({_PATH})\s*([=~])\s*(.*?)\s*$")
_CALL = re.compile(r"([A-Za-z_][A-Za-z_0-9]*)\s*\((.*)\)$", re.S)
_NUMBER = re.compile(r"([+-]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?)([A-Za-z_%][A-Za-z_0-9%]*)?")
_WHOLE = re.compile(r"[+-]?\d+")


@dataclass(frozen=True)
class Setting:
    """`set PATH = VALUE`: the same value (the language's text) for every item."""

    path: str
    value: str
    span: Span


@dataclass(frozen=True)
class Draw:
    """`PATH ~ KIND(ARGS)`: a value drawn per item. `numbers` and `unit` for the numeric
    kinds (in the unit as written), `args` the texts as written."""

    path: str
    kind: str
    args: tuple[str, ...]
    numbers: tuple[float, ...]
    unit: str
    span: Span

    def describe(self) -> str:
        return f"{self.kind}({', '.join(self.args)})"

    def draw(self, rng) -> str:
        """One value as the language writes it (six significant digits, with the unit)."""
        if self.kind == "choice":
            return self.args[int(rng.integers(len(self.args)))]
        if self.kind == "randint":
            lo, hi = (int(x) for x in self.numbers)
            return f"{int(rng.integers(lo, hi + 1))}{self.unit}"
        a, b = self.numbers
        x = (
            a + (b - a) * float(rng.random())
            if self.kind == "uniform"
            else a + b * float(rng.standard_normal())
        )
        return f"{_number_text(x)}{self.unit}"

    def centre(self) -> str:
        """The value at the distribution's centre (the pre-check compiles it)."""
        if self.kind == "choice":
            return self.args[0]
        a, b = self.numbers
        if self.kind == "randint":
            return f"{(int(a) + int(b)) // 2}{self.unit}"
        x = (a + b) / 2 if self.kind == "uniform" else a
        return f"{_number_text(x)}{self.unit}"


def _number_text(x: float) -> str:
    return repr(float(f"{x:.6g}"))


@dataclass(frozen=True)
class Item:
    """One item: its base style, the `--set` texts and the seed that make its style, and the
    files it writes (paths relative to the dataset folder)."""

    index: int
    seed: int
    style: str  # stdlib:NAME or an absolute path
    settings: tuple[str, ...]  # PATH=VALUE, the spec's `set` lines then its drawn settings
    values: dict[str, str]  # every drawn value by its path ("style" when the style is drawn)
    strands: tuple[str, ...]
    renders: tuple[str, ...]
    thumbnail: int | None
    key: str = ""  # a digest of everything above but the index: what a rerun compares

    def outputs(self) -> dict[str, str]:
        """Output name -> path: the strand formats by name, `render:CAMERA`, `thumbnail`."""
        from ..ir import formats

        name = f"{self.index:06d}"
        out = {}
        for fmt in self.strands:
            out[fmt] = f"{fmt}/{name}{formats.BY_NAME[fmt].extensions[0]}"
        for camera in self.renders:
            out[f"render:{camera}"] = f"render-{camera}/{name}.png"
        if self.thumbnail is not None:
            out["thumbnail"] = f"thumbnail/{name}.png"
        return out

    def render_settings(self, output: str) -> tuple[str, ...]:
        """The `--set` texts of a picture output, after the item's own."""
        if output == "thumbnail":
            return (*self.settings, f"render.size=({self.thumbnail},{self.thumbnail})")
        return (*self.settings, f"render.camera={output.split(':', 1)[1]}")

    def commands(self, folder: str) -> list[list[str]]:
        """The single `hairc build` / `hairc render` commands that write this item's files."""
        out = []
        for name, rel in self.outputs().items():
            picture = name.startswith("render:") or name == "thumbnail"
            settings = self.render_settings(name) if picture else self.settings
            argv = ["hairc", "render" if picture else "build", self.style]
            for s in settings:
                argv += ["--set", s]
            argv += ["--seed", str(self.seed), "-o", str(Path(folder) / rel)]
            out.append(argv)
        return out


@dataclass(frozen=True)
class BatchSpec:
    file: str  # as the user named it
    text: str
    styles: tuple[str, ...]  # stdlib:NAME or absolute paths
    style_spans: tuple[Span, ...]
    count: int
    seed: int
    settings: tuple[Setting, ...]
    draws: tuple[Draw, ...]
    strands: tuple[str, ...]
    renders: tuple[str, ...]
    thumbnail: int | None

    def canonical(self) -> dict:
        """What defines the items, the count aside (raising it extends a dataset)."""
        return {
            "styles": list(self.styles),
            "seed": self.seed,
            "set": [[s.path, s.value] for s in self.settings],
            "draw": [[d.path, d.kind, list(d.args)] for d in self.draws],
            "strands": list(self.strands),
            "renders": list(self.renders),
            "thumbnail": self.thumbnail,
            "hairc": __version__,
        }

    def identity(self) -> str:
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def item(self, index: int) -> Item:
        import numpy as np

        if not 0 <= index < self.count:
            raise IndexError(f"item {index} is not in 0..{self.count - 1}")
        base = np.random.SeedSequence([self.seed, index])
        seed = int(base.generate_state(1, np.uint64)[0]) >> 1
        values: dict[str, str] = {}
        style = self.styles[0]
        if len(self.styles) > 1:
            style = self.styles[int(_stream(self.seed, index, "style").integers(len(self.styles)))]
            values["style"] = style
        settings = [f"{s.path}={s.value}" for s in self.settings]
        for d in self.draws:
            values[d.path] = d.draw(_stream(self.seed, index, d.path))
            settings.append(f"{d.path}={values[d.path]}")
        item = Item(
            index, seed, style, tuple(settings), values, self.strands, self.renders, self.thumbnail
        )
        key = json.dumps(
            [style, settings, seed, self.strands, self.renders, self.thumbnail, __version__]
        )
        return _with_key(item, hashlib.sha256(key.encode()).hexdigest())

    def items(self) -> Iterator[Item]:
        for k in range(self.count):
            yield self.item(k)


def _with_key(item: Item, key: str) -> Item:
    import dataclasses

    return dataclasses.replace(item, key=key)


def _stream(seed: int, index: int, path: str):
    """The random stream of one drawn setting of one item."""
    import numpy as np

    return np.random.default_rng(np.random.SeedSequence([seed, index, zlib.crc32(path.encode())]))


def number_of(text: str) -> float | None:
    """The number a drawn value's text holds, in its unit as written (None: not a number)."""
    m = _NUMBER.fullmatch(text.strip())
    return float(m.group(1)) if m else None


# ---------------------------------------------------------------- parsing
def read_spec(path: str) -> tuple[BatchSpec | None, list[Diagnostic], SourceCache]:
    """Read and check a spec file: (the spec, or None, and the diagnostics with their
    sources)."""
    from ..errors import InputError
    from ..files import read_bytes

    sources = SourceCache()
    diags = Diagnostics()
    try:
        data = read_bytes(path, "batch spec", limit=MAX_SPEC_BYTES)
        text = data.decode("utf-8")
    except InputError as exc:
        diags.error(
            codes.BATCH_VALUE, f"cannot read the spec: {exc.message}", Span.point(path, 1, 1)
        )
        return None, diags.sorted(), sources
    except UnicodeDecodeError as exc:
        diags.error(
            codes.BATCH_SYNTAX,
            f"the spec is not UTF-8 text (byte {exc.start})",
            Span.point(path, 1, 1),
        )
        return None, diags.sorted(), sources
    sources.add(path, text)
    spec = parse_spec(text, path, Path(path).resolve().parent, diags)
    return spec, diags.sorted(), sources


def parse_spec(text: str, file: str, folder: Path, diags: Diagnostics) -> BatchSpec | None:
    p = _Parser(file, folder, diags)
    for n, line in enumerate(text.splitlines(), start=1):
        p.line(n, line)
    return p.finish(text)


def _split_args(text: str) -> list[tuple[str, int]] | None:
    """Top-level comma-separated arguments with their offsets in `text`, each stripped; None
    when brackets or quotes do not balance."""
    out, depth, start, quote = [], 0, 0, False
    for i, ch in enumerate(text):
        if quote:
            quote = ch != '"'
        elif ch == '"':
            quote = True
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
            if depth < 0:
                return None
        elif ch == "," and depth == 0:
            out.append((text[start:i], start))
            start = i + 1
    if quote or depth:
        return None
    out.append((text[start:], start))
    stripped = []
    for arg, offset in out:
        lead = len(arg) - len(arg.lstrip())
        stripped.append((arg.strip(), offset + lead))
    return stripped


def _comment_start(line: str) -> int | None:
    """Where a `//` comment starts outside strings; -1 for a string left open."""
    quote = False
    for i, ch in enumerate(line):
        if ch == '"':
            quote = not quote
        elif not quote and line.startswith("//", i):
            return i
    return -1 if quote else None


class _Parser:
    def __init__(self, file: str, folder: Path, diags: Diagnostics):
        self.file, self.folder, self.diags = file, folder, diags
        self.seen: dict[str, Span] = {}  # keys and setting paths -> their first span
        self.values: dict[str, object] = {}
        self.settings: list[Setting] = []
        self.draws: list[Draw] = []
        self.styles: list[tuple[str, Span]] = []

    def sp(self, n: int, start: int, length: int) -> Span:
        """The span of `length` characters from offset `start` (0-based) of line n."""
        return Span(self.file, n, start + 1, n, start + 1 + max(length, 1))

    def error(self, code, message: str, span: Span, hint: str | None = None, notes=()) -> None:
        self.diags.error(code, message, span, hint, notes)

    # -------------------------------------------------------- a line
    def line(self, n: int, raw: str) -> None:
        cut = _comment_start(raw)
        if cut == -1:
            q = raw.index('"')
            self.error(
                codes.BATCH_SYNTAX,
                "a string that does not close on its line",
                self.sp(n, q, len(raw.rstrip()) - q),
                'close it with "',
            )
            return
        content = raw if cut is None else raw[:cut]
        if not content.strip():
            return
        whole = self.sp(n, len(content) - len(content.lstrip()), len(content.strip()))
        m = _SET_LINE.fullmatch(content)
        if m:
            self.fixed(n, m.group(3), m.start(3), m.group(4), whole)
            return
        m = _LINE.fullmatch(content)
        if not m:
            self.error(
                codes.BATCH_SYNTAX,
                "expected `KEY = VALUE`, `set PATH = VALUE` or `PATH ~ DISTRIBUTION(...)`",
                whole,
                "such as `count = 200` or `curl.x.A ~ uniform(1mm, 6mm)`",
            )
            return
        key, op, rest = m.group(2), m.group(3), m.group(4)
        key_span = self.sp(n, m.start(2), len(key))
        rest_at = m.start(4)
        if not rest:
            self.error(codes.BATCH_SYNTAX, f"`{key} {op}` has no value after it", whole)
            return
        rest_span = self.sp(n, rest_at, len(rest))
        if op == "=":
            self.assign(n, key, key_span, rest, rest_at, rest_span, whole)
        else:
            self.drawn(n, key, key_span, rest, rest_at, rest_span, whole)

    def once(self, name: str, span: Span, what: str) -> bool:
        first = self.seen.get(name)
        if first is not None:
            self.error(
                codes.BATCH_ENTRY,
                f"{what} is given twice",
                span,
                notes=[(first, "first given here")],
            )
            return False
        self.seen[name] = span
        return True

    def fixed(self, n: int, path: str, path_at: int, value: str, whole: Span) -> None:
        if not value:
            self.error(codes.BATCH_SYNTAX, f"`set {path} =` has no value after it", whole)
            return
        if path == "seed":
            self.error(
                codes.BATCH_ENTRY,
                "an item's seed is derived from the spec's `seed`; it is not set",
                self.sp(n, path_at, len(path)),
                "write `seed = N` for the spec's base seed",
            )
            return
        if self.once(f"path:{path}", whole, f"the setting `{path}`") and self.room(whole):
            self.settings.append(Setting(path, value, whole))

    def room(self, span: Span) -> bool:
        if len(self.settings) + len(self.draws) >= MAX_SETTINGS:
            self.error(
                codes.BATCH_VALUE,
                f"more than {MAX_SETTINGS} set and drawn settings, the spec's limit",
                span,
            )
            return False
        return True

    def assign(self, n, key, key_span, rest, rest_at, rest_span, whole) -> None:
        if key not in KEYS:
            hint = did_you_mean(key, KEYS)
            self.error(
                codes.BATCH_ENTRY,
                f"unknown entry `{key}`",
                key_span,
                hint
                or "a setting for every item is `set PATH = VALUE`; a drawn one "
                "`PATH ~ uniform(LO, HI)`",
            )
            return
        if not self.once(key, whole, f"`{key}`"):
            return
        if key == "style":
            ref = self.style_ref(rest, rest_span)
            if ref is not None:
                self.styles.append((ref, rest_span))
        elif key in ("count", "seed"):
            lo, hi = (1, MAX_ITEMS) if key == "count" else (0, MAX_SEED)
            if not _WHOLE.fullmatch(rest):
                self.error(
                    codes.BATCH_VALUE, f"`{key}` must be a whole number, not `{rest}`", rest_span
                )
            elif not lo <= int(rest) <= hi:
                limit = " (the dataset limit)" if key == "count" else ""
                self.error(
                    codes.BATCH_VALUE,
                    f"`{key}` must lie in {lo}..{hi}{limit}, not {rest}",
                    rest_span,
                )
            else:
                self.values[key] = int(rest)
        elif key in ("strands", "renders"):
            self.names(n, key, rest, rest_at, rest_span)
        elif key == "thumbnail":
            if not _WHOLE.fullmatch(rest) or not MIN_THUMBNAIL <= int(rest) <= MAX_THUMBNAIL:
                self.error(
                    codes.BATCH_VALUE,
                    f"`thumbnail` is the picture's side in pixels, "
                    f"a whole number in {MIN_THUMBNAIL}..{MAX_THUMBNAIL}, not `{rest}`",
                    rest_span,
                )
            else:
                self.values[key] = int(rest)

    def names(self, n: int, key: str, rest: str, rest_at: int, rest_span: Span) -> None:
        from ..ir import formats
        from ..ir.types import CAMERA_PRESETS

        known = formats.OUTPUT_FORMATS if key == "strands" else CAMERA_PRESETS
        what = "strand format" if key == "strands" else "camera"
        args = _split_args(rest)
        if args is None:
            self.error(codes.BATCH_SYNTAX, "unbalanced brackets or quotes", rest_span)
            return
        chosen: list[str] = []
        for name, at in args:
            span = self.sp(n, rest_at + at, len(name))
            if name not in known:
                hint = did_you_mean(name, known) or f"{what}s: {', '.join(known)}"
                self.error(codes.BATCH_VALUE, f"unknown {what} `{name}`", span, hint)
            elif name in chosen:
                self.error(codes.BATCH_ENTRY, f"the {what} `{name}` is named twice", span)
            else:
                chosen.append(name)
        if key == "renders" and len(chosen) > MAX_RENDERS:
            self.error(
                codes.BATCH_VALUE,
                f"{len(chosen)} cameras, over the limit of {MAX_RENDERS} pictures an item",
                rest_span,
            )
        self.values[key] = tuple(chosen)

    def style_ref(self, text: str, span: Span) -> str | None:
        """A base style: stdlib:NAME or a script's path (relative to the spec), checked to be
        readable."""
        from ..compiler.resolve import stdlib_names
        from ..files import input_problem

        ref = text[1:-1] if len(text) >= 2 and text[0] == text[-1] == '"' else text
        if ref.startswith("stdlib:"):
            name = ref[len("stdlib:") :]
            if name not in stdlib_names():
                hint = did_you_mean(name, stdlib_names()) or "`hairc styles` lists them"
                self.error(
                    codes.BATCH_VALUE, f"no style '{name}' in the standard library", span, hint
                )
                return None
            return ref
        path = (self.folder / ref).resolve()
        problem = input_problem(path)
        if problem is not None:
            self.error(
                codes.BATCH_VALUE,
                f"the base style '{ref}' {problem}",
                span,
                "paths are relative to the spec's folder",
            )
            return None
        return str(path)

    def drawn(self, n, key, key_span, rest, rest_at, rest_span, whole) -> None:
        if key == "seed":
            self.error(
                codes.BATCH_ENTRY,
                "an item's seed is derived from the spec's `seed`; it is not drawn",
                key_span,
                "write `seed = N`",
            )
            return
        if key in KEYS and key != "style":
            self.error(
                codes.BATCH_ENTRY,
                f"`{key}` is the same for every item: write `{key} = ...`",
                key_span,
            )
            return
        m = _CALL.fullmatch(rest)
        args = _split_args(m.group(2)) if m else None
        if m is None or args is None:
            self.error(
                codes.BATCH_SYNTAX,
                "expected a distribution, such as `uniform(1mm, 6mm)` or `choice(10000, 20000)`",
                rest_span,
            )
            return
        kind = m.group(1)
        kind_span = self.sp(n, rest_at, len(kind))
        args_at = rest_at + m.start(2)
        if kind not in DISTRIBUTIONS:
            hint = did_you_mean(kind, DISTRIBUTIONS) or "distributions: " + ", ".join(DISTRIBUTIONS)
            self.error(codes.BATCH_DISTRIBUTION, f"unknown distribution `{kind}`", kind_span, hint)
            return
        spans = [self.sp(n, args_at + at, len(a)) for a, at in args]
        for (a, _), span in zip(args, spans, strict=True):
            if not a:
                self.error(codes.BATCH_SYNTAX, "an empty argument", span)
                return
        if key == "style":
            if kind != "choice":
                self.error(
                    codes.BATCH_DISTRIBUTION,
                    "a drawn `style` is `choice(STYLE, STYLE, ...)`",
                    kind_span,
                )
                return
            if not self.once("style", whole, "`style`"):
                return
            for (a, _), span in zip(args, spans, strict=True):
                ref = self.style_ref(a, span)
                if ref is not None:
                    self.styles.append((ref, span))
            return
        draw = self.distribution(key, kind, args, spans, kind_span, whole)
        if draw and self.once(f"path:{key}", whole, f"the setting `{key}`") and self.room(whole):
            self.draws.append(draw)

    def distribution(self, path, kind, args, spans, kind_span, whole) -> Draw | None:
        texts = tuple(a for a, _ in args)
        if kind == "choice":
            if len(texts) > MAX_CHOICES:
                self.error(
                    codes.BATCH_VALUE,
                    f"{len(texts)} choices, over the limit of {MAX_CHOICES}",
                    kind_span,
                )
                return None
            return Draw(path, kind, texts, (), "", whole)
        if len(texts) != 2:
            self.error(
                codes.BATCH_DISTRIBUTION,
                f"`{DISTRIBUTIONS[kind]}` takes 2 arguments, not {len(texts)}",
                kind_span,
            )
            return None
        from ..compiler.values import UNITS

        numbers, units = [], []
        for text, span in zip(texts, spans, strict=True):
            m = _NUMBER.fullmatch(text)
            if not m:
                self.error(
                    codes.BATCH_DISTRIBUTION,
                    f"`{text}` is not a number (with a unit or none)",
                    span,
                    "such as 3mm, 0.5, 12deg or 30%",
                )
                return None
            unit = m.group(2) or ""
            if unit and unit not in UNITS:
                hint = did_you_mean(unit, UNITS) or "units: " + " ".join(UNITS)
                self.error(codes.BATCH_DISTRIBUTION, f"unknown unit `{unit}`", span, hint)
                return None
            value = float(m.group(1))
            if not math.isfinite(value):
                self.error(codes.BATCH_DISTRIBUTION, f"`{text}` is not finite", span)
                return None
            if kind == "randint" and not _WHOLE.fullmatch(m.group(1)):
                self.error(codes.BATCH_DISTRIBUTION, "randint takes whole numbers", span)
                return None
            numbers.append(value)
            units.append(unit)
        if units[0] != units[1]:
            self.error(
                codes.BATCH_DISTRIBUTION,
                f"the arguments' units differ: `{units[0] or 'none'}` and `{units[1] or 'none'}`",
                spans[1],
                "write both in one unit, such as uniform(1mm, 6mm)",
            )
            return None
        a, b = numbers
        if kind in ("uniform", "randint") and a > b:
            self.error(
                codes.BATCH_DISTRIBUTION,
                f"LO ({texts[0]}) is above HI ({texts[1]})",
                spans[0].to(spans[1]),
            )
            return None
        if kind == "normal" and b < 0:
            self.error(
                codes.BATCH_DISTRIBUTION, f"the standard deviation {texts[1]} is negative", spans[1]
            )
            return None
        return Draw(path, kind, texts, (a, b), units[0], whole)

    # -------------------------------------------------------- the whole spec
    def finish(self, text: str) -> BatchSpec | None:
        top = Span.point(self.file, 1, 1)
        for key in ("style", "count"):
            if key not in self.seen:
                example = "style = stdlib:waves" if key == "style" else "count = 100"
                self.error(
                    codes.BATCH_ENTRY,
                    f"the spec has no `{key}`",
                    top,
                    f"add a line such as `{example}`",
                )
        if self.diags.has_errors:
            return None
        v = self.values
        return BatchSpec(
            file=self.file,
            text=text,
            styles=tuple(s for s, _ in self.styles),
            style_spans=tuple(sp for _, sp in self.styles),
            count=int(v["count"]),  # type: ignore[call-overload]
            seed=int(v.get("seed", 0)),  # type: ignore[call-overload]
            settings=tuple(self.settings),
            draws=tuple(self.draws),
            strands=tuple(v.get("strands", DEFAULT_STRANDS)),  # type: ignore[arg-type]
            renders=tuple(v.get("renders", ())),  # type: ignore[arg-type]
            thumbnail=v.get("thumbnail"),  # type: ignore[arg-type]
        )


# ---------------------------------------------------------------- the pre-check
def precheck(spec: BatchSpec) -> tuple[list[Diagnostic], str]:
    """Compile each base style with every drawn setting at its distribution's centre (and
    each choice of a drawn choice), before any item runs: a path the style does not take, or
    a value of the wrong kind, is reported at the spec's line that sets it. Returns (the
    spec's diagnostics, the text of diagnostics in the base styles themselves)."""
    from .. import api

    tried: set[tuple[str, tuple[str, ...]]] = set()
    plans: list[tuple[str, list[str], list[Span]]] = []
    base_settings = [f"{s.path}={s.value}" for s in spec.settings]
    base_spans = [s.span for s in spec.settings]
    centre = [f"{d.path}={d.centre()}" for d in spec.draws]
    spans = base_spans + [d.span for d in spec.draws]
    for style in spec.styles:
        plans.append((style, base_settings + centre, spans))
    for k, d in enumerate(spec.draws):
        for choice in d.args[1:] if d.kind == "choice" else ():
            varied = list(centre)
            varied[k] = f"{d.path}={choice}"
            plans.append((spec.styles[0], base_settings + varied, spans))
    found: list[Diagnostic] = []
    other = ""
    for style, settings, where in plans[:MAX_PRECHECK]:
        if (style, tuple(settings)) in tried:
            continue
        tried.add((style, tuple(settings)))
        try:
            api.compile(style, set=settings)
        except api.CompileError as exc:
            mapped, rest = _mapped(exc.diagnostics, settings, where)
            found += [d for d in mapped if d not in found]
            if rest and not other:
                other = exc.text
        if found or other:
            break
    return found, other


def _mapped(diagnostics, settings: list[str], spans: list[Span]):
    """The diagnostics of `--set N` texts moved onto the spec's lines that made them."""
    import dataclasses

    mapped, rest = [], []
    for d in diagnostics:
        m = re.fullmatch(r"<--set (\d+)>", d.span.file)
        if m and 1 <= int(m.group(1)) <= len(spans):
            k = int(m.group(1)) - 1
            path = settings[k].split("=", 1)[0]
            message = f"{d.message} (`{settings[k]}`)" if path not in d.message else d.message
            mapped.append(dataclasses.replace(d, span=spans[k], message=message, notes=()))
        else:
            rest.append(d)
    return mapped, rest
