"""The fuzz campaign (issue 9): scripts generated from the grammar and mutations of every real
script, through `check`, `fmt --check` and `ir`, and a sample through `build`; every run must
end with an exit code of the contract, within its time limit, never with a traceback.

    .venv/bin/python bench/fuzz.py [--generated 10000] [--mutations 1000] [--builds 200]
                                   [--seed 1] [--workers 2]

Prints the counts (recorded in docs/RELIABILITY.md) and the first failures, if any.
tests/test_fuzz.py runs a small seeded sample of the same campaign."""

from __future__ import annotations

import argparse
import contextlib
import io
import multiprocessing
import os
import random
import re
import signal
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# ---------------------------------------------------------------- the vocabulary
SETTINGS = ["seed", "hairs", "step", "max_steps", "integrator", "length", "pliability", "sweep",
            "curl", "cluster", "head"]  # fmt: skip
RENDER = ["size", "supersample", "camera", "ambient", "background", "hair_colour", "root_width",
          "tip_width", "specular", "shininess", "shadows", "shadow_resolution"]  # fmt: skip
UNITS = ["", "", "mm", "cm", "m", "deg", "rad", "%", "um", "furlong"]
CALLS = {
    "point_charge": ["strength", "falloff", "transform", "domain"],
    "line_charge": ["length", "strength", "falloff"],
    "uniform_field": ["direction", "strength"],
    "linear_current": ["length", "twist", "strength", "transform"],
    "arc_current": ["radius", "sweep", "twist"],
    "ellipsoid_charge": ["a", "b", "c", "strength"],
    "comb": ["length"],
    "volume_wave": ["width_x", "width_y", "period", "phase"],
    "gather": ["radius", "reach", "transform"],
    "smooth": ["s0", "s1", "r0", "r1"],
    "inverse_power": ["s0", "r0", "e"],
    "exponential": ["s0", "scale"],
    "constant": ["value"],
    "helix": ["magnitude", "period", "phase"],
    "uniplanar": ["magnitude", "period"],
    "dished": ["magnitude", "period"],
    "cluster": ["strength", "distance", "grid", "grow"],
    "adaptive": ["tolerance", "min", "max"],
    "bsp": [],
    "cut": ["normal", "point", "offset"],
    "split": ["normal", "point", "above", "below"],
    "diamond": ["top", "bottom", "front", "back", "left", "right"],
    "translate": [],
    "rotate": ["axis", "angle"],
    "euler": ["x", "y", "z"],
    "look_at": ["position", "target", "up"],
    "uniform": ["lo", "hi"],
    "normal": ["mean", "std"],
    "min": [],
    "max": [],
    "sqrt": [],
    "clamp": [],
    "mesh": ["scale"],
    "curves": ["scale", "flip", "format"],
    "offset": ["x", "y", "noise"],
    "wave": ["A", "P0", "phi0", "bias"],
    "nosuch": ["x"],
}
SYMBOLS = ["front", "three_quarter", "none", "builtin", "straight", "midpoint", "poisson",
           "transparent", "true", "false", "x", "i", "a", "lib.long"]  # fmt: skip
TOKENS = ["{", "}", "(", ")", ",", "=", ":", "-", "*", "//", "/*", '"', "#", "\n", " ", "..",
          "repeat", "let"]  # fmt: skip
NUMBERS = ["0", "1", "2", "-1", "0.5", "12", "273", "1e9", "1e308", "1e400", "1e-300", "3.",
           ".5", "007", "20000", "200001", "4096", "99999999999999999999"]  # fmt: skip


class Generator:
    """Random scripts that follow the grammar (mostly): statements, blocks, regions, fields,
    repeats, lets and imports, with expressions over the real vocabulary."""

    def __init__(self, rng: random.Random):
        self.rng = rng

    def number(self) -> str:
        r = self.rng
        return r.choice(NUMBERS) + r.choice(UNITS)

    def expr(self, depth: int = 0) -> str:
        r = self.rng
        pick = r.random()
        if depth > 4 or pick < 0.3:
            return self.number()
        if pick < 0.4:
            return r.choice(SYMBOLS)
        if pick < 0.5:
            return "(" + ", ".join(self.expr(depth + 1) for _ in range(r.choice([2, 3, 3]))) + ")"
        if pick < 0.6:
            return f"{self.expr(depth + 1)} {r.choice('+-*/')} {self.expr(depth + 1)}"
        if pick < 0.65:
            return "[" + ", ".join(self.expr(depth + 1) for _ in range(r.randint(0, 3))) + "]"
        if pick < 0.68:
            return r.choice(['"head.obj"', '"curly.data"', '"nowhere.tfx"', "#3b2314", "#zz"])
        name = r.choice(list(CALLS))
        args = []
        for key in r.sample(CALLS[name], r.randint(0, len(CALLS[name]))):
            args.append(f"{key}: {self.expr(depth + 1)}")
        if r.random() < 0.3:
            args.insert(0, self.expr(depth + 1))
        return f"{name}({', '.join(args)})"

    def statement(self, depth: int = 0) -> str:
        r = self.rng
        pick = r.random()
        if pick < 0.3:
            return f"{r.choice(SETTINGS)} = {self.expr()}"
        if pick < 0.5:
            kind = r.choice(["point_charge", "uniform_field", "linear_current", "gather", "comb"])
            keys = r.sample(CALLS[kind], min(2, len(CALLS[kind])))
            args = ", ".join(f"{k}: {self.expr(2)}" for k in keys if r.random() < 0.7)
            return f"field f{r.randint(0, 9)} = {kind}({args})"
        if pick < 0.6:
            body = "\n".join(f"    {k} = {self.expr(2)}" for k in r.sample(RENDER, 3))
            return "render {\n" + body + "\n}"
        if pick < 0.68:
            return (f"region r{r.randint(0, 3)} {{ contour = [(0deg, 10deg), (120deg, "
                    f"{self.number()}), (240deg, 40deg)] share = {self.expr(3)} }}")  # fmt: skip
        if pick < 0.76 and depth < 2:
            body = "\n".join(self.statement(depth + 1) for _ in range(r.randint(1, 3)))
            return f"repeat {r.choice(['3', '12', '0', '-2', '2.5', 'x'])} as i {{\n{body}\n}}"
        if pick < 0.82:
            return f"let v{r.randint(0, 5)} = {self.expr()}"
        return f"collision {{ resolution = {self.number()} }}"

    def script(self) -> str:
        r = self.rng
        lines = []
        if r.random() < 0.3:
            lines.append(f"let long = {self.expr()}")
        if r.random() < 0.1:
            lines.append(r.choice(['import "stdlib:bob" as bob', 'import "missing.hair"']))
        body = "\n".join("    " + self.statement() for _ in range(r.randint(1, 8)))
        extends = " extends bob.bob" if "bob" in "".join(lines) and r.random() < 0.5 else ""
        lines.append(f"style s{extends} {{\n{body}\n}}")
        return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- mutations of real scripts
def real_scripts() -> dict[str, str]:
    """Every script the project holds: the standard library, the golden cases, the docs' and
    the README's examples."""
    out = {}
    for folder in (REPO / "src" / "hairc" / "stdlib_styles", REPO / "tests" / "golden"):
        for p in sorted(folder.glob("*.hair")):
            out[str(p.relative_to(REPO))] = p.read_text(encoding="utf-8")
    for doc in (REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))):
        blocks = re.findall(r"```\n(.*?)```", doc.read_text(encoding="utf-8"), re.S)
        for i, block in enumerate(blocks):
            if "style " in block or "let " in block:
                out[f"{doc.relative_to(REPO)}#{i}"] = block
    return out


def mutate(text: str, rng: random.Random, gen: Generator) -> str:
    """One to three random edits: delete, duplicate or move a span, insert a token or a
    generated expression, swap numbers for extreme ones, nest deeply, add odd characters."""
    for _ in range(rng.randint(1, 3)):
        n = len(text)
        i, j = sorted(rng.randint(0, n) for _ in range(2))
        op = rng.random()
        if op < 0.15:
            text = text[:i] + text[j:]
        elif op < 0.25:
            text = text[:j] + text[i:j] + text[j:]
        elif op < 0.4:
            text = text[:i] + rng.choice(TOKENS) + text[i:]
        elif op < 0.55:
            text = text[:i] + " " + gen.expr() + " " + text[i:]
        elif op < 0.7:
            text = re.sub(r"\b\d+(\.\d+)?", lambda m: rng.choice(NUMBERS) if rng.random() < 0.3
                          else m.group(0), text)  # fmt: skip
        elif op < 0.8:
            names = re.findall(r"\b[a-z_][a-z_0-9]*\b", text)
            if names:
                old = rng.choice(names)
                text = re.sub(rf"\b{re.escape(old)}\b", rng.choice(list(CALLS) + SETTINGS), text)
        elif op < 0.85:
            k = rng.choice([20, 150, 2000])
            text = text[:i] + "(" * k + "1cm" + ")" * k + text[i:]
        elif op < 0.9:
            text = (
                text[:i]
                + rng.choice(["\ufeff", "\x00", "\u00e9", "\uff11", "\t", "\r", "💇"])
                + text[i:]
            )
        else:
            text = text[: rng.randint(0, n)]
    return text


# ---------------------------------------------------------------- running one input
class _Timeout(Exception):
    pass


def _alarm(signum, frame):  # noqa: ARG001 - signal handler signature
    raise _Timeout


ALLOWED = {"check": {0, 1}, "fmt": {0, 1}, "ir": {0, 1}, "build": {0, 1, 3}}


def run_one(command: str, text: str, folder: str, limit: float) -> tuple[str, str]:
    """('ok' | 'traceback' | 'hang' | 'exit N', detail) of one command on one script."""
    from hairc.cli import main

    path = os.path.join(folder, "fuzz.hair")
    with open(path, "w", encoding="utf-8", errors="surrogatepass") as f:
        f.write(text)
    argv = {
        "check": ["check", path],
        "fmt": ["fmt", "--check", path],
        "ir": ["ir", path],
        "build": ["build", path, "--hairs", "200", "-o", os.path.join(folder, "out.glb")],
    }[command]
    out, err = io.StringIO(), io.StringIO()
    signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, limit)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    except _Timeout:
        return "hang", text[:300]
    except BaseException:  # anything escaping main() is a traceback a user would see
        return "traceback", traceback.format_exc()[-1500:] + "\n--- input:\n" + text[:500]
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
    if "Traceback (most recent call last)" in err.getvalue():
        return "traceback", err.getvalue()[-1500:]
    if code not in ALLOWED[command]:
        return f"exit {code}", err.getvalue()[-500:] + "\n--- input:\n" + text[:300]
    return "ok", str(code)


def _work(job: tuple[str, int, int, list[str], float]) -> tuple[Counter, list[str]]:
    """One worker's share: (kind, seed, count, commands, limit) -> counts, failures."""
    kind, seed, count, commands, limit = job
    rng = random.Random(seed)
    gen = Generator(rng)
    sources = list(real_scripts().items())
    counts: Counter = Counter()
    failures: list[str] = []
    with tempfile.TemporaryDirectory() as folder:
        if kind == "build":
            return _builds(rng, gen, count, folder, limit)
        for k in range(count):
            if kind == "generated":
                label, text = f"generated #{k}", gen.script()
            else:
                name, original = sources[k % len(sources)]
                label, text = f"{name} mutation #{k // len(sources)}", mutate(original, rng, gen)
            for command in commands:
                outcome, detail = run_one(command, text, folder, limit)
                counts[(command, outcome)] += 1
                if outcome == "ok":
                    counts[(command, f"code {detail}")] += 1
                else:
                    failures.append(f"[{outcome}] {command} {label}:\n{detail}")
    return counts, failures


def _builds(
    rng: random.Random, gen: Generator, count: int, folder: str, limit: float
) -> tuple[Counter, list[str]]:
    """`count` builds of scripts that compile: light mutations of the real scripts that do
    (a number, a name, an inserted expression), and generated scripts, as they come."""
    counts: Counter = Counter()
    failures: list[str] = []
    good = [t for t in real_scripts().values() if run_one("ir", t, folder, limit) == ("ok", "0")]
    tries = 0
    while counts["build", "ok"] + counts["build", "traceback"] + counts["build", "hang"] < count:
        tries += 1
        text = gen.script() if rng.random() < 0.2 else mutate(rng.choice(good), rng, gen)
        if tries > 50 * count or run_one("ir", text, folder, limit) != ("ok", "0"):
            if tries > 50 * count:
                break
            continue
        outcome, detail = run_one("build", text, folder, 120.0)
        counts[("build", outcome)] += 1
        if outcome == "ok":
            counts[("build", f"code {detail}")] += 1
        else:
            failures.append(f"[{outcome}] build of:\n{detail}")
    return counts, failures


def campaign(generated: int, mutations: int, builds: int, seed: int, workers: int,
             limit: float = 20.0) -> tuple[Counter, list[str]]:  # fmt: skip
    """Run the campaign; `mutations` per real script; `builds` of generated scripts."""
    n_sources = len(real_scripts())

    def share(total: int, w: int) -> int:
        return total // workers + (1 if w < total % workers else 0)

    front = ["check", "fmt", "ir"]
    jobs = []
    for w in range(workers):
        jobs.append(("generated", seed * 1000 + w, share(generated, w), front, limit))
        jobs.append(("mutated", seed * 1000 + 100 + w, share(mutations * n_sources, w), front,
                     limit))  # fmt: skip
        jobs.append(("build", seed * 1000 + 200 + w, share(builds, w), ["build"], limit))
    counts: Counter = Counter()
    failures: list[str] = []
    if workers > 1:
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            results = pool.map(_work, jobs)
    else:
        results = [_work(j) for j in jobs]
    for c, f in results:
        counts.update(c)
        failures.extend(f)
    return counts, failures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bench/fuzz.py")
    parser.add_argument("--generated", type=int, default=10_000)
    parser.add_argument("--mutations", type=int, default=1000, help="per real script")
    parser.add_argument("--builds", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workers", type=int, default=2)
    opts = parser.parse_args(argv)
    start = time.perf_counter()
    counts, failures = campaign(opts.generated, opts.mutations, opts.builds, opts.seed,
                                opts.workers)  # fmt: skip
    seconds = time.perf_counter() - start
    sources = len(real_scripts())
    print(f"# fuzz campaign, seed {opts.seed}, {opts.workers} workers, {seconds:.0f} s")
    print(
        f"generated scripts: {opts.generated}; real scripts: {sources}, {opts.mutations} "
        f"mutations each ({opts.mutations * sources}); builds: {opts.builds}"
    )
    print("| command | runs | tracebacks | hangs | exit codes outside the contract | exit codes |")
    print("| --- | --- | --- | --- | --- | --- |")
    for command in ("check", "fmt", "ir", "build"):
        mine = {o: v for (c, o), v in counts.items() if c == command}
        bad = sum(v for o, v in mine.items() if o.startswith("exit "))
        runs = mine.get("ok", 0) + mine.get("traceback", 0) + mine.get("hang", 0) + bad
        codes = ", ".join(f"{o[5:]}: {v}" for o, v in sorted(mine.items()) if o.startswith("code "))
        print(
            f"| {command} | {runs} | {mine.get('traceback', 0)} | {mine.get('hang', 0)} | "
            f"{bad} | {codes} |"
        )
    for f in failures[:10]:
        print("\n" + f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
