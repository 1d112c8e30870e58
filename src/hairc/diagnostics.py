"""Diagnostics: collected, never raised one by one (mypy's `Errors` is the model).

Each diagnostic has a stable code (a constant of `hairc.codes`), a span, a message that says what
was found and what was expected, and a hint when one is knowable. The compiler and the IR reader
report through them. They are rendered once as

    file:line:col: error: message  [E0301]
       |
     4 |     step = 2cm + 3deg
       |            ^~~~~~~~~~
       = hint: ...
"""

from __future__ import annotations

import difflib
import functools
from collections.abc import Iterable
from dataclasses import dataclass, field

from .codes import Code


@dataclass(frozen=True, order=True)
class Span:
    """A source range: 1-based line and column, end exclusive; `file` as the user named it."""

    file: str
    line: int
    col: int
    end_line: int
    end_col: int

    @staticmethod
    def point(file: str, line: int, col: int) -> Span:
        return Span(file, line, col, line, col + 1)

    def to(self, other: Span) -> Span:
        return Span(self.file, self.line, self.col, other.end_line, other.end_col)


@dataclass(frozen=True)
class Diagnostic:
    code: Code
    message: str
    span: Span
    hint: str | None = None
    severity: str = "error"
    notes: tuple[tuple[Span, str], ...] = ()


@dataclass
class Diagnostics:
    """The collector every pass writes to."""

    items: list[Diagnostic] = field(default_factory=list)
    _seen: set[Diagnostic] = field(default_factory=set, repr=False, compare=False)

    def error(
        self,
        code: Code,
        message: str,
        span: Span,
        hint: str | None = None,
        notes: Iterable[tuple[Span, str]] = (),
    ) -> None:
        self._add(Diagnostic(code, message, span, hint, "error", tuple(notes)))

    def extend(self, other: Iterable[Diagnostic]) -> None:
        for d in other:
            self._add(d)

    def _add(self, diag: Diagnostic) -> None:
        """Keep each diagnostic once (a set: reporting stays linear in their number)."""
        if diag not in self._seen:
            self._seen.add(diag)
            self.items.append(diag)

    @property
    def has_errors(self) -> bool:
        return any(d.severity == "error" for d in self.items)

    def sorted(self) -> list[Diagnostic]:
        return sorted(self.items, key=lambda d: (d.span.file, d.span.line, d.span.col, d.code))


def did_you_mean(word: str, candidates: Iterable[str]) -> str | None:
    """A hint naming the closest candidate, or None when nothing is close."""
    return _closest(word, frozenset(candidates))


@functools.lru_cache(maxsize=1024)
def _closest(word: str, candidates: frozenset[str]) -> str | None:
    pool = sorted(candidates)
    matches = difflib.get_close_matches(word, pool, n=1, cutoff=0.6)
    if not matches:
        lowered = {c.lower(): c for c in pool}
        matches = [lowered[word.lower()]] if word.lower() in lowered else []
    return f"did you mean '{matches[0]}'?" if matches else None


class SourceCache:
    """Source texts by file name, for rendering the offending line."""

    def __init__(self) -> None:
        self._texts: dict[str, list[str]] = {}

    def add(self, file: str, text: str) -> None:
        self._texts[file] = text.splitlines()

    def line(self, file: str, number: int) -> str | None:
        lines = self._texts.get(file)
        if lines is None or not 1 <= number <= len(lines):
            return None
        return lines[number - 1]


def render(diag: Diagnostic, sources: SourceCache) -> str:
    s = diag.span
    out = [f"{s.file}:{s.line}:{s.col}: {diag.severity}: {diag.message}  [{diag.code}]"]
    out.extend(_excerpt(s, sources))
    for span, note in diag.notes:
        out.append(f"{span.file}:{span.line}:{span.col}: note: {note}")
        out.extend(_excerpt(span, sources))
    if diag.hint:
        out.append(f"  = hint: {diag.hint}")
    return "\n".join(out)


def _excerpt(s: Span, sources: SourceCache) -> list[str]:
    text = sources.line(s.file, s.line)
    if text is None:
        return []
    text = text.replace("\t", " ")
    number = str(s.line)
    gutter = " " * len(number)
    end_col = s.end_col if s.end_line == s.line else len(text) + 1
    width = max(1, min(end_col, len(text) + 1) - s.col)
    col = s.col
    if len(text) > EXCERPT_WIDTH:  # a long line: the window around the caret
        start = max(0, min(col - 1 - EXCERPT_WIDTH // 3, len(text) - EXCERPT_WIDTH))
        shown = text[start : start + EXCERPT_WIDTH]
        more = start + EXCERPT_WIDTH < len(text)
        text = ("..." if start else "") + shown + ("..." if more else "")
        col = col - start + (3 if start else 0)
        width = max(1, min(width, EXCERPT_WIDTH - (col - 1)))
    marker = " " * (col - 1) + "^" + "~" * (width - 1)
    return [f" {gutter} |", f" {number} | {text}", f" {gutter} | {marker}"]


EXCERPT_WIDTH = 100  # characters of a source line shown around a caret


MAX_SHOWN = 50  # diagnostics rendered in full; the rest are counted


def render_all(diags: Iterable[Diagnostic], sources: SourceCache, most: int = MAX_SHOWN) -> str:
    """Every diagnostic (the first `most` of them in full, then a count of the others) and a
    summary line."""
    items = list(diags)
    shown = "\n".join(render(d, sources) for d in items[:most])
    if len(items) > most:
        rest = len(items) - most
        shown += f"\n... and {rest} more error{'s' if rest != 1 else ''} (fix these first)"
    errors = sum(1 for d in items if d.severity == "error")
    summary = f"found {errors} error{'s' if errors != 1 else ''}"
    return shown + "\n" + summary + "\n"
