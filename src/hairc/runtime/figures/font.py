"""A small embedded bitmap font for the figures' labels, so that text is byte-identical on every
machine (OpenImageIO's text rendering would depend on the system's fonts).

Each glyph is 5 columns by 9 rows: rows 0-6 hold capitals and digits (the baseline is under row
6), rows 7-8 the descenders of g, j, p, q, y and the tails of , and ;. A glyph advances 6 columns
(one column of space); a line is 11 rows. Drawn at an integer `scale` (each font pixel becomes
a scale x scale block), the blocks are smoothed where two of them touch only at a corner: the
convex hull of the pair is filled, sampled SUPERSAMPLE x SUPERSAMPLE times per output pixel and
box-filtered, so diagonals come out as antialiased strokes rather than staircases. The result is
a coverage mask in 0..1; `hairc.runtime.figures.draw` composites it onto a picture.

The font covers printable ASCII (32-126) and a few symbols the figures use: degree, times,
arrows and the micro sign."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

GLYPH_WIDTH = 5
GLYPH_HEIGHT = 9
ADVANCE = 6  # columns per character, the space included
LINE_HEIGHT = 11  # rows per line of text
CAP_HEIGHT = 7  # rows above the baseline
SUPERSAMPLE = 4  # subsamples per output pixel along each axis, for the smoothed diagonals

# fmt: off
_ROWS: dict[str, str] = {
    " ": ".....|.....|.....|.....|.....|.....|.....",
    "!": "..#..|..#..|..#..|..#..|..#..|.....|..#..",
    '"': ".#.#.|.#.#.|.#.#.|.....|.....|.....|.....",
    "#": ".#.#.|.#.#.|#####|.#.#.|#####|.#.#.|.#.#.",
    "$": "..#..|.####|#.#..|.###.|..#.#|####.|..#..",
    "%": "##...|##..#|...#.|..#..|.#...|#..##|...##",
    "&": ".##..|#..#.|#.#..|.#...|#.#.#|#..#.|.##.#",
    "'": "..#..|..#..|.#...|.....|.....|.....|.....",
    "(": "...#.|..#..|.#...|.#...|.#...|..#..|...#.",
    ")": ".#...|..#..|...#.|...#.|...#.|..#..|.#...",
    "*": ".....|..#..|#.#.#|.###.|#.#.#|..#..|.....",
    "+": ".....|..#..|..#..|#####|..#..|..#..|.....",
    ",": ".....|.....|.....|.....|.....|.##..|.##..|..#..|.#...",
    "-": ".....|.....|.....|.###.|.....|.....|.....",
    ".": ".....|.....|.....|.....|.....|.##..|.##..",
    "/": "....#|....#|...#.|..#..|.#...|#....|#....",
    "0": ".###.|#...#|#..##|#.#.#|##..#|#...#|.###.",
    "1": "..#..|.##..|..#..|..#..|..#..|..#..|.###.",
    "2": ".###.|#...#|....#|...#.|..#..|.#...|#####",
    "3": "#####|...#.|..#..|...#.|....#|#...#|.###.",
    "4": "...#.|..##.|.#.#.|#..#.|#####|...#.|...#.",
    "5": "#####|#....|####.|....#|....#|#...#|.###.",
    "6": "..##.|.#...|#....|####.|#...#|#...#|.###.",
    "7": "#####|....#|...#.|..#..|.#...|.#...|.#...",
    "8": ".###.|#...#|#...#|.###.|#...#|#...#|.###.",
    "9": ".###.|#...#|#...#|.####|....#|...#.|.##..",
    ":": ".....|.##..|.##..|.....|.##..|.##..|.....",
    ";": ".....|.##..|.##..|.....|.##..|.##..|..#..|.#...",
    "<": "...#.|..#..|.#...|#....|.#...|..#..|...#.",
    "=": ".....|.....|#####|.....|#####|.....|.....",
    ">": ".#...|..#..|...#.|....#|...#.|..#..|.#...",
    "?": ".###.|#...#|....#|...#.|..#..|.....|..#..",
    "@": ".###.|#...#|#.###|#.#.#|#.###|#....|.###.",
    "A": ".###.|#...#|#...#|#####|#...#|#...#|#...#",
    "B": "####.|#...#|#...#|####.|#...#|#...#|####.",
    "C": ".###.|#...#|#....|#....|#....|#...#|.###.",
    "D": "###..|#..#.|#...#|#...#|#...#|#..#.|###..",
    "E": "#####|#....|#....|####.|#....|#....|#####",
    "F": "#####|#....|#....|####.|#....|#....|#....",
    "G": ".###.|#...#|#....|#.###|#...#|#...#|.####",
    "H": "#...#|#...#|#...#|#####|#...#|#...#|#...#",
    "I": ".###.|..#..|..#..|..#..|..#..|..#..|.###.",
    "J": "..###|...#.|...#.|...#.|...#.|#..#.|.##..",
    "K": "#...#|#..#.|#.#..|##...|#.#..|#..#.|#...#",
    "L": "#....|#....|#....|#....|#....|#....|#####",
    "M": "#...#|##.##|#.#.#|#.#.#|#...#|#...#|#...#",
    "N": "#...#|#...#|##..#|#.#.#|#..##|#...#|#...#",
    "O": ".###.|#...#|#...#|#...#|#...#|#...#|.###.",
    "P": "####.|#...#|#...#|####.|#....|#....|#....",
    "Q": ".###.|#...#|#...#|#...#|#.#.#|#..#.|.##.#",
    "R": "####.|#...#|#...#|####.|#.#..|#..#.|#...#",
    "S": ".####|#....|#....|.###.|....#|....#|####.",
    "T": "#####|..#..|..#..|..#..|..#..|..#..|..#..",
    "U": "#...#|#...#|#...#|#...#|#...#|#...#|.###.",
    "V": "#...#|#...#|#...#|#...#|#...#|.#.#.|..#..",
    "W": "#...#|#...#|#...#|#.#.#|#.#.#|#.#.#|.#.#.",
    "X": "#...#|#...#|.#.#.|..#..|.#.#.|#...#|#...#",
    "Y": "#...#|#...#|.#.#.|..#..|..#..|..#..|..#..",
    "Z": "#####|....#|...#.|..#..|.#...|#....|#####",
    "[": ".###.|.#...|.#...|.#...|.#...|.#...|.###.",
    "\\": "#....|#....|.#...|..#..|...#.|....#|....#",
    "]": ".###.|...#.|...#.|...#.|...#.|...#.|.###.",
    "^": "..#..|.#.#.|#...#|.....|.....|.....|.....",
    "_": ".....|.....|.....|.....|.....|.....|.....|#####",
    "`": ".#...|..#..|...#.|.....|.....|.....|.....",
    "a": ".....|.....|.###.|....#|.####|#...#|.####",
    "b": "#....|#....|#.##.|##..#|#...#|#...#|####.",
    "c": ".....|.....|.###.|#....|#....|#...#|.###.",
    "d": "....#|....#|.##.#|#..##|#...#|#...#|.####",
    "e": ".....|.....|.###.|#...#|#####|#....|.###.",
    "f": "..##.|.#..#|.#...|###..|.#...|.#...|.#...",
    "g": ".....|.....|.####|#...#|#...#|#..##|.##.#|....#|.###.",
    "h": "#....|#....|#.##.|##..#|#...#|#...#|#...#",
    "i": "..#..|.....|.##..|..#..|..#..|..#..|.###.",
    "j": "...#.|.....|..##.|...#.|...#.|...#.|...#.|#..#.|.##..",
    "k": "#....|#....|#..#.|#.#..|##...|#.#..|#..#.",
    "l": ".##..|..#..|..#..|..#..|..#..|..#..|.###.",
    "m": ".....|.....|##.#.|#.#.#|#.#.#|#.#.#|#.#.#",
    "n": ".....|.....|#.##.|##..#|#...#|#...#|#...#",
    "o": ".....|.....|.###.|#...#|#...#|#...#|.###.",
    "p": ".....|.....|####.|#...#|#...#|##..#|#.##.|#....|#....",
    "q": ".....|.....|.####|#...#|#...#|#..##|.##.#|....#|....#",
    "r": ".....|.....|#.##.|##..#|#....|#....|#....",
    "s": ".....|.....|.####|#....|.###.|....#|####.",
    "t": ".#...|.#...|###..|.#...|.#...|.#..#|..##.",
    "u": ".....|.....|#...#|#...#|#...#|#..##|.##.#",
    "v": ".....|.....|#...#|#...#|#...#|.#.#.|..#..",
    "w": ".....|.....|#...#|#...#|#.#.#|#.#.#|.#.#.",
    "x": ".....|.....|#...#|.#.#.|..#..|.#.#.|#...#",
    "y": ".....|.....|#...#|#...#|#...#|#..##|.##.#|....#|.###.",
    "z": ".....|.....|#####|...#.|..#..|.#...|#####",
    "{": "...#.|..#..|..#..|.#...|..#..|..#..|...#.",
    "|": "..#..|..#..|..#..|..#..|..#..|..#..|..#..",
    "}": ".#...|..#..|..#..|...#.|..#..|..#..|.#...",
    "~": ".....|.....|.#...|#.#.#|...#.|.....|.....",
    "\u00b0": ".##..|#..#.|#..#.|.##..|.....|.....|.....",  # degree sign
    "\u00b5": ".....|.....|#...#|#...#|#...#|##..#|#.##.|#....|#....",  # micro sign
    "\u00d7": ".....|#...#|.#.#.|..#..|.#.#.|#...#|.....",  # multiplication sign
    "\u2190": ".....|..#..|.#...|#####|.#...|..#..|.....",  # leftwards arrow
    "\u2191": "..#..|.###.|#.#.#|..#..|..#..|..#..|..#..",  # upwards arrow
    "\u2192": ".....|..#..|...#.|#####|...#.|..#..|.....",  # rightwards arrow
    "\u2193": "..#..|..#..|..#..|..#..|#.#.#|.###.|..#..",  # downwards arrow
}
# fmt: on


def _bitmap(rows: str) -> np.ndarray:
    lines = rows.split("|")
    lines += ["....."] * (GLYPH_HEIGHT - len(lines))
    return np.array([[ch == "#" for ch in line] for line in lines], dtype=bool)


GLYPHS: dict[str, np.ndarray] = {ch: _bitmap(rows) for ch, rows in _ROWS.items()}
CHARACTERS = "".join(GLYPHS)  # every character the font draws


def _check_table() -> None:
    for ch, bits in GLYPHS.items():
        if bits.shape != (GLYPH_HEIGHT, GLYPH_WIDTH):  # a typo in the table above
            raise ValueError(f"glyph {ch!r} is not {GLYPH_WIDTH} x {GLYPH_HEIGHT}")


_check_table()


def unknown_characters(text: str) -> str:
    """The characters of `text` that the font has no glyph for (drawn as '?'), in order."""
    return "".join(dict.fromkeys(ch for ch in text if ch not in GLYPHS))


@lru_cache(maxsize=512)
def glyph_coverage(ch: str, scale: int) -> np.ndarray:
    """float32 (GLYPH_HEIGHT * scale, GLYPH_WIDTH * scale): the glyph's coverage, 0..1, its
    blocks smoothed where they meet at a corner (see the module's docstring). Read-only."""
    bits = GLYPHS.get(ch, GLYPHS["?"])
    k = SUPERSAMPLE
    n = scale * k  # subsamples per font pixel
    hi = np.kron(bits, np.ones((n, n), dtype=bool))
    # subsample centres in font-pixel units
    yy, xx = np.meshgrid((np.arange(GLYPH_HEIGHT * n) + 0.5) / n,
                         (np.arange(GLYPH_WIDTH * n) + 0.5) / n, indexing="ij")  # fmt: skip
    for r in range(GLYPH_HEIGHT - 1):
        for c in range(GLYPH_WIDTH):
            for dc in (-1, 1):
                c2 = c + dc
                if not 0 <= c2 < GLYPH_WIDTH or not bits[r, c] or not bits[r + 1, c2]:
                    continue
                if bits[r, c2] or bits[r + 1, c]:
                    continue  # an elbow, already filled: no corner-only contact
                hi |= _pair_hull(yy, xx, r, c, dc)
    cov = hi.reshape(GLYPH_HEIGHT * scale, k, GLYPH_WIDTH * scale, k).mean(axis=(1, 3))
    cov = cov.astype(np.float32)
    cov.setflags(write=False)
    return cov


def _pair_hull(yy: np.ndarray, xx: np.ndarray, r: int, c: int, dc: int) -> np.ndarray:
    """Subsamples inside the convex hull of font pixels (r, c) and (r + 1, c + dc): the two
    squares and the band joining their touching corners, a diagonal stroke of their width."""
    # in the pair's own frame: x' runs along the diagonal, the band is |y'| <= 1 / sqrt(2)
    x0 = c + 0.5
    y0 = r + 0.5
    u = (xx - x0) * dc  # mirror so the pair always runs down-right
    v = yy - y0
    along = (u + v) / np.sqrt(2.0)
    across = (v - u) / np.sqrt(2.0)
    return (np.abs(across) <= 0.5 * np.sqrt(2.0)) & (along >= 0.0) & (along <= np.sqrt(2.0))


def text_size(text: str, scale: int) -> tuple[int, int]:
    """(width, height) in pixels of one line of `text` at `scale`: ADVANCE per character less
    the trailing space, and the full glyph height (descenders included)."""
    if not text:
        return 0, GLYPH_HEIGHT * scale
    return (ADVANCE * len(text) - (ADVANCE - GLYPH_WIDTH)) * scale, GLYPH_HEIGHT * scale


def text_coverage(text: str, scale: int) -> np.ndarray:
    """float32 (h, w): the coverage of one line of `text` at `scale`, its top row the top of
    the capitals (the baseline CAP_HEIGHT * scale rows down)."""
    if scale < 1:
        raise ValueError(f"a text scale is a whole number >= 1, not {scale}")
    w, h = text_size(text, scale)
    out = np.zeros((h, max(w, 0)), dtype=np.float32)
    for i, ch in enumerate(text):
        x = i * ADVANCE * scale
        cov = glyph_coverage(ch, scale)
        np.maximum(out[:, x : x + cov.shape[1]], cov, out=out[:, x : x + cov.shape[1]])
    return out
