"""Write the sweep curves the stdlib ships (`src/hairc/stdlib_styles/sweeps/`).

    .venv/bin/python tools/make_sweeps.py          # rewrite the files
    .venv/bin/python tools/make_sweeps.py --check  # exit 1 when a file differs

curly_tips.obj: 16 original sweeps for curly tips (Fig. 3(d), Fig. 6(f)): each falls
straight down for 8 to 12 cm and then winds into a helix about a vertical axis, 1 to 1.6 cm
in radius, 2.4 to 3.4 cm a turn, for 20 cm more; phases and hands vary. Roots sit on a
sphere of 9.5 cm about the origin (over the crown, the sides and the back), so
`match: nearest` gives neighbouring strands the same curl. Deterministic: a fixed seed and
fixed formatting, so the file is byte-identical on every machine.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent.parent / "src" / "hairc" / "stdlib_styles" / "sweeps"
SPACING = 0.003  # metres between control points


def curly_tips() -> str:
    rng = np.random.default_rng(6)
    lines = [
        "# hairc stdlib sweep: curly tips (Fig. 3(d), Fig. 6(f)); written by tools/make_sweeps.py",
        "# 16 polylines in metres: straight, then a helix about a vertical axis",
    ]
    strands = []
    for k in range(16):
        azimuth = 2.0 * math.pi * k / 16 + rng.uniform(-0.15, 0.15)
        polar = rng.uniform(0.35, 1.45)
        root = 0.095 * np.array(
            [
                math.sin(polar) * math.sin(azimuth),
                math.cos(polar),
                math.sin(polar) * math.cos(azimuth),
            ]
        )
        straight = rng.uniform(0.08, 0.12)
        radius = rng.uniform(0.010, 0.016)
        pitch = rng.uniform(0.024, 0.034)
        phase = rng.uniform(0.0, 2.0 * math.pi)
        hand = 1.0 if k % 2 == 0 else -1.0
        pts = [root + np.array([0.0, -s, 0.0]) for s in np.arange(0.0, straight, SPACING)]
        top = root + np.array([0.0, -straight, 0.0])
        turn_length = math.hypot(2.0 * math.pi * radius, pitch)
        centre = top - radius * np.array([math.cos(phase), 0.0, math.sin(phase)])
        for s in np.arange(0.0, 0.20, SPACING):
            a = phase + hand * 2.0 * math.pi * s / turn_length
            drop = pitch * s / turn_length
            pts.append(centre + np.array([radius * math.cos(a), -drop, radius * math.sin(a)]))
        strands.append(np.array(pts))
    first = 1
    for pts in strands:
        lines.extend(f"v {x:.5f} {y:.5f} {z:.5f}" for x, y, z in pts)
    for pts in strands:
        lines.append("l " + " ".join(str(i) for i in range(first, first + len(pts))))
        first += len(pts)
    return "\n".join(lines) + "\n"


FILES = {"curly_tips.obj": curly_tips}


def main(argv: list[str]) -> int:
    check = "--check" in argv
    stale = []
    for name, make in FILES.items():
        text = make()
        path = OUT / name
        if check:
            if not path.is_file() or path.read_text() != text:
                stale.append(name)
        else:
            OUT.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
    if stale:
        print("stale: " + ", ".join(stale) + " (run tools/make_sweeps.py)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
