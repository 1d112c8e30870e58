"""runtime/kernel_ops.py: the kernels' max, min and int give Python's answers, bit for bit, and
their empty and zeros numpy's arrays."""

from __future__ import annotations

import itertools
import math
import struct

import numpy as np
import pytest
from numba import njit

from hairc.runtime.kernel_ops import as_int, empty, max2, min2, prefetch, zeros

_FLOATS = (0.0, -0.0, 1.5, -2.5, 1e300, -1e-300, math.inf, -math.inf, math.nan)
_INTS = (0, 1, -7, 2**40)


@njit(cache=False)
def _ours(a, b):
    return max2(a, b), min2(a, b), max2(max2(a, b), 0.5), min2(min2(a, b), 0.5)


@njit(cache=False)
def _numbas(a, b):
    return max(a, b), min(a, b), max(a, b, 0.5), min(a, b, 0.5)


@njit(cache=False)
def _ints(x):
    return as_int(x), int(x)


def _bits(values) -> list:
    return [struct.pack("<d", v) if isinstance(v, float) else (type(v), v) for v in values]


def test_max2_and_min2_are_pythons_max_and_min_to_the_bit() -> None:
    """GIVEN pairs of floats (signed zeros, infinities, NaN in either place), ints and a
    float32 with a float64 WHEN max2 and min2 (and max2(max2(a, b), c), the three-argument
    form) run in a kernel THEN each gives the bits Python's max and min give in Python and
    numba's builtins give in a kernel, of the same type (NaN only where Python returns it:
    max(1.5, nan) is 1.5, max(nan, 1.5) is nan; max(-0.0, 0.0) is -0.0)."""
    pairs = list(itertools.product(_FLOATS, _FLOATS)) + list(itertools.product(_INTS, _INTS))
    pairs += [(1.5, 3), (3, 1.5), (-0.0, 0)]
    for a, b in pairs:
        ours = _ours(a, b)
        python = (max(a, b), min(a, b), max(a, b, 0.5), min(a, b, 0.5))
        assert _bits(ours) == _bits(_numbas(a, b)), (a, b)
        assert _bits(ours) == _bits(tuple(type(o)(p) for o, p in zip(ours, python, strict=True))), (
            a,
            b,
        )
        assert [type(o) for o in ours] == [type(o) for o in _numbas(a, b)]
    for a, b in ((np.float32(0.1), 0.1), (0.1, np.float32(0.1)), (np.float32(-0.0), 0.0)):
        # a float32 with a float64: both widened to float64 (numpy's own scalars compare
        # in float32 in Python, so only numba's builtins are the reference here)
        assert _bits(_ours(a, b)) == _bits(_numbas(a, b)), (a, b)


def test_as_int_truncates_as_int_does() -> None:
    """GIVEN floats either side of zero, a float32, a boolean and ints WHEN as_int runs in a
    kernel THEN it gives Python's int(x): truncation toward zero, an int unchanged, True 1."""
    for x in (2.7, -2.7, 0.5, -0.5, 1e15 + 0.5, np.float32(3.99), True, False, 7, -(2**40)):
        ours, numbas = _ints(x)
        assert ours == numbas == int(x), x


@njit(cache=False)
def _allocated(n):
    return (
        empty((3, n), np.float32), empty(n, np.int64), zeros((2, n), np.float64),
        zeros(n + 1, np.bool_), zeros(n, np.int64),
    )  # fmt: skip


@njit(cache=False)
def _negative(n):
    return empty(n, np.float64)


def test_empty_and_zeros_make_numpys_arrays() -> None:
    """GIVEN shapes as an int and as tuples and float32, float64, int64 and bool dtypes WHEN
    empty and zeros run in a kernel THEN they return C-ordered arrays of those shapes and
    dtypes, the zeros all zero (every byte: memset), writable; a negative size
    raises numpy's error, as np.empty in a kernel does."""
    a, b, c, d, e = _allocated(5)
    assert (a.shape, a.dtype, b.shape, b.dtype) == ((3, 5), np.float32, (5,), np.int64)
    assert (c.shape, c.dtype, d.shape, d.dtype) == ((2, 5), np.float64, (6,), np.bool_)
    for x in (a, b, c, d, e):
        assert x.flags.c_contiguous and x.flags.writeable
    assert not c.any() and not d.any() and not e.any()
    assert c.tobytes() == bytes(c.nbytes)
    with pytest.raises(ValueError, match="negative dimensions"):
        _negative(-1)


@njit(cache=False)
def _gathered(table, index, ahead):
    total = 0.0
    for e in range(index.shape[0]):
        if ahead and e + ahead < index.shape[0]:
            prefetch(table, table.shape[1] * index[e + ahead])
            prefetch(table, table.size - 1)  # the last element
        total += table[index[e], 0] * (e + 1)
    return total


def test_prefetch_is_a_hint_that_changes_no_value() -> None:
    """GIVEN a table and a random list of its rows WHEN a kernel sums the rows' first
    elements, asking for the row 16 entries on (and for the table's last element) at each,
    and the same kernel without asking THEN both give the same bits, and the table is
    unchanged."""
    rng = np.random.default_rng(3)
    table = rng.random((100_000, 4))
    index = rng.integers(0, len(table), 50_000)
    before = table.copy()
    assert _gathered(table, index, 16) == _gathered(table, index, 0)
    np.testing.assert_array_equal(table, before)


_FALLBACK = r"""
import numba.cpython.builtins as numbas

saved = numbas.do_minmax
del numbas.do_minmax  # a numba that moved it, while kernel_ops is imported
from hairc.runtime.kernel_ops import as_int, empty, max2, min2, zeros

numbas.do_minmax = saved  # numba's own max and min lower with it
import numpy as np
from numba import njit

assert (max2, min2, as_int, empty, zeros) == (max, min, int, np.empty, np.zeros)


@njit(cache=False)
def f(n):
    a = zeros(n, np.float64)
    b = empty((2, n), np.float32)
    b[:] = 1.5
    return max2(max2(a[0], -1.0), 0.5) + min2(b[1, 0], 2.0) + as_int(2.7), a.dtype == b.dtype


print(f(3)[0])
"""


def test_a_numba_without_the_internals_gets_the_builtins(tmp_path) -> None:
    """GIVEN a numba whose internal code the intrinsics emit has moved WHEN kernel_ops is
    imported THEN max2, min2, as_int, empty and zeros are Python's and numpy's own (numba
    compiles them per signature as before) and a kernel calling them gives the same answer."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    src = Path(__file__).resolve().parents[1] / "src"
    env = dict(os.environ, PYTHONPATH=str(src), HAIRC_CACHE_DIR=str(tmp_path))
    run = subprocess.run(
        [sys.executable, "-c", _FALLBACK], env=env, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "4.0"  # 0.5 + 1.5 + 2


# ---------------------------------------------------------------- reference counting
def _nrt_calls(dispatcher) -> int:
    """How many calls to numba's reference counting the optimised code of every compiled
    signature of `dispatcher` (and the helpers linked into it) makes."""
    text = "".join(dispatcher.inspect_asm().values())
    return sum(text.count(name) for name in ("NRT_incref", "NRT_decref"))


def _kernels(options_kernel: dict, options_helper: dict):
    """A kernel over a range that hands an array to a helper at every index, as the tracer
    hands the depth map to push_out_point, compiled with the given options (not cached)."""

    @njit(**{**options_helper, "cache": False})
    def helper(table, k):
        return table[k % table.shape[0]] * 2.0

    @njit(**{**options_kernel, "cache": False})
    def kernel(lo, hi, table, out):
        for k in range(lo, hi):
            out[k] = helper(table, k)

    return kernel


def test_kernels_and_helpers_hand_arrays_on_without_reference_counting() -> None:
    """GIVEN a kernel compiled with parallel.KERNEL that passes an array to a helper compiled
    with kernel_ops.HELPER at every index WHEN it runs THEN it computes what the same code with
    numba's default reference counting computes, and its machine code makes no call to the
    reference counting, where the default code makes one at every index (the check can fail:
    the default kernel has the calls)."""
    from hairc.runtime import parallel
    from hairc.runtime.kernel_ops import HELPER

    ours = _kernels(parallel.KERNEL, HELPER)
    counted = _kernels({"nogil": True}, {"no_cfunc_wrapper": True})
    table = np.arange(7, dtype=np.float64)
    a, b = np.zeros(20), np.ones(20)
    ours(0, 20, table, a)
    counted(0, 20, table, b)
    assert np.array_equal(a, b) and a[8] == 2.0
    assert _nrt_calls(counted) > 0
    assert _nrt_calls(ours) == 0


def test_an_allocating_kernel_keeps_reference_counting() -> None:
    """GIVEN parallel.KERNEL_NRT and kernel_ops.HELPER_NRT, for the kernels that allocate
    scratch WHEN a kernel allocates an array and a helper returns one THEN they compile and
    give numpy's values; a kernel under parallel.KERNEL that allocates is refused at compile
    time (no reference counting, no allocation), not run."""
    from numba.core.errors import NumbaError

    from hairc.runtime import parallel
    from hairc.runtime.kernel_ops import HELPER_NRT

    @njit(**{**HELPER_NRT, "cache": False})
    def ramp(n):
        r = empty(n, np.float64)
        for k in range(n):
            r[k] = k
        return r

    def with_helper(lo, hi, out):
        scratch = ramp(hi - lo)
        for k in range(lo, hi):
            out[k] = scratch[k - lo] + lo

    def allocating(lo, hi, out):
        scratch = empty(hi - lo, np.float64)
        for k in range(lo, hi):
            scratch[k - lo] = k
            out[k] = scratch[k - lo]

    for body in (with_helper, allocating):
        out = np.zeros(6)
        njit(**{**parallel.KERNEL_NRT, "cache": False})(body)(0, 6, out)
        assert np.array_equal(out, np.arange(6.0))
    with pytest.raises(NumbaError):
        njit(**{**parallel.KERNEL, "cache": False})(allocating)(0, 6, np.zeros(6))


_ALLOCATING = {
    *("empty", "zeros", "empty_like", "zeros_like", "full", "ones", "array", "copy", "astype"),
    *("arange", "concatenate", "cumsum", "argsort", "unique", "stack"),
}


def _counts(decorators: list[str]) -> bool:
    """Whether a kernel so decorated keeps numba's reference counting."""
    text = " ".join(decorators)
    if "_NRT" in text.replace("NO_NRT", ""):
        return True  # parallel.KERNEL_NRT, kernel_ops.HELPER_NRT
    return not any(word in text for word in ("KERNEL", "HELPER", "NO_NRT"))


def test_no_kernel_without_reference_counting_allocates_or_calls_one_that_does() -> None:
    """GIVEN every numba function of the runtime, read from its source WHEN those compiled
    without reference counting (parallel.KERNEL, kernel_ops.HELPER and NO_NRT) are looked
    through THEN none allocates an array (numba would refuse it, but only when that kernel
    first compiles, perhaps on a user's machine) and none calls a function that keeps the
    counting (HELPER_NRT: an array it returned would never be freed)."""
    import ast
    from pathlib import Path

    import hairc.runtime

    functions = {}
    for path in sorted(Path(hairc.runtime.__file__).parent.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef):
                decorators = [ast.unparse(d) for d in node.decorator_list]
                if any("njit" in d for d in decorators):
                    functions[node.name] = (path.name, decorators, node)
    assert len(functions) > 100  # the runtime's kernels were found
    counting = {name for name, (_, decorators, _) in functions.items() if _counts(decorators)}
    assert "_close_pairs" in counting and "_offset_kernel" in counting
    assert "_trace_range" not in counting and "push_out_point" not in counting
    offenders = []
    for name, (file, _, node) in functions.items():
        if name in counting:
            continue
        for call in ast.walk(node):
            if not isinstance(call, ast.Call):
                continue
            func = call.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if called in _ALLOCATING:
                offenders.append(f"{file}:{call.lineno} {name} allocates ({ast.unparse(func)})")
            elif called in counting and called in functions:
                offenders.append(f"{file}:{call.lineno} {name} calls {called} (counting)")
    assert offenders == []
