"""`hairc batch SPEC -o DIR`: the command line of the batch runner (docs/BATCH.md).

Exit codes as every command's: 0 every item built; 1 the spec has errors, or some items
failed (their rows say why); 2 a wrong command line, or DIR holds another dataset (E0805,
unless --force); 3 an output that cannot be written, or a scheduler that cannot be reached."""

from __future__ import annotations

import argparse
import os
import shlex
import sys

from hairc.cli import EXIT_IO, EXIT_OK, EXIT_SCRIPT, EXIT_USAGE, _count  # the one parser

MAX_WORKERS = 1024


def add_parser(sub, add_compile_options) -> None:
    p = sub.add_parser(
        "batch",
        help="build a dataset: many styles drawn from a spec, on Dask (docs/BATCH.md)",
        description="Build the items of a batch spec (base styles, settings drawn from "
        "distributions, a count, a seed, the files of each item) into DIR, on a local Dask "
        "cluster or an existing one; a rerun resumes. See docs/BATCH.md.",
    )
    p.add_argument("spec", metavar="SPEC", help="the batch spec file")
    p.add_argument("-o", "--output-dir", dest="output", required=True, metavar="DIR",
                   help="the dataset folder (new, empty, or this spec's to resume)")  # fmt: skip
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=_count(1, MAX_WORKERS, "--workers"),
        metavar="N",
        help="worker processes of the local cluster (default: the machine's cores)",
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster (tcp://HOST:8786)"
    )
    p.add_argument("--force", action="store_true",
                   help="write into DIR even when it holds another spec's dataset")  # fmt: skip
    p.add_argument("--item", type=_count(0, 10**9, "--item"), metavar="K",
                   help="with --print: item K alone")  # fmt: skip
    p.add_argument("--print", dest="print_only", action="store_true",
                   help="print the hairc commands that write item K's files, and stop")  # fmt: skip
    add_feedback_options(p)


def add_feedback_options(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true", help="no progress, no summary")
    g.add_argument("-v", "--verbose", action="store_true", help="print the seconds of each stage")


def run(opts: argparse.Namespace) -> int:
    from ..diagnostics import render_all
    from ..errors import HaircRuntimeError
    from .manifest import FolderError
    from .spec import precheck, read_spec

    if opts.print_only != (opts.item is not None):
        sys.stderr.write("hairc: error: --item K and --print go together\n")
        return EXIT_USAGE
    spec, diagnostics, sources = read_spec(opts.spec)
    if spec is None:
        sys.stderr.write(render_all(diagnostics, sources))
        return EXIT_SCRIPT
    if opts.print_only:
        if opts.item >= spec.count:
            sys.stderr.write(f"hairc: error: --item {opts.item}: the spec has items "
                             f"0..{spec.count - 1}\n")  # fmt: skip
            return EXIT_USAGE
        for argv in spec.item(opts.item).commands(opts.output):
            print(" ".join(shlex.quote(a) for a in argv))
        return EXIT_OK
    found, other = precheck(spec)
    if found or other:
        if found:
            sys.stderr.write(render_all(found, sources))
        if other:
            sys.stderr.write(other)
        return EXIT_SCRIPT
    from .runner import run_batch

    workers = opts.workers or os.cpu_count() or 1
    try:
        done = run_batch(spec, opts.output, workers=workers, scheduler=opts.scheduler,
                         force=opts.force, show_progress=_show(opts))  # fmt: skip
    except FolderError as exc:
        sys.stderr.write(exc.render() + "\n")
        return EXIT_USAGE
    except HaircRuntimeError as exc:
        sys.stderr.write(exc.render() + "\n")
        return EXIT_IO
    except OSError as exc:  # the folder, a subfolder or the journal cannot be made or written
        from ..codes import OUTPUT_FAILURE

        where = f"{exc.filename}: " if exc.filename else ""
        sys.stderr.write(f"{where}error: {exc.strerror or exc}  [{OUTPUT_FAILURE}]\n")
        return EXIT_IO
    s = done.summary
    if not opts.quiet:
        print(
            f"{spec.count} items in {opts.output}: {s['done']} done, {s['failed']} failed "
            f"({done.kept} kept from an earlier run); this run {done.built + done.failed} "
            f"items in {done.seconds:.1f} s, {done.rate:.2f} items/s"
        )
    if opts.verbose and done.timings:
        ran = max(done.built + done.failed, 1)
        sys.stderr.write("seconds per item, mean over this run:\n")
        for name, seconds in done.timings.items():
            sys.stderr.write(f"  {name:<15} {seconds / ran:8.3f} s\n")
    return EXIT_SCRIPT if s["failed"] else EXIT_OK


def _show(opts: argparse.Namespace) -> bool:
    from ..progress import wanted

    return wanted(opts.quiet)
