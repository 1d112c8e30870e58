"""Python's `max`, `min` and `int` and numpy's `empty` and `zeros` for hairc's kernels,
lowered in place.

numba implements the builtins `max`, `min` and `int` and numpy's array constructors as
overloads: each signature a kernel calls them with (float64 and float64, float32 and
float64, int64 and int64, a 2-tuple shape and float32, ...) is compiled as a function of its
own, 30-60 ms each, in every process that compiles a kernel; hairc's kernels call them with
about 50 signatures, 1.5-2 s of a first run's compiling. These are numba intrinsics that emit
the same instructions at the call site (numba's own `do_minmax`, cast and array allocation),
so they give the same bits and compile nothing:

- `max2(a, b)`, `min2(a, b)`: Python's `max(a, b)` and `min(a, b)` of two numbers: both cast
  to their unified type, the first returned unless the second is greater (less), so a NaN
  second argument is never returned and `max2(-0.0, 0.0)` is -0.0. Python's three-argument
  `max(a, b, c)` is `max2(max2(a, b), c)` (numba's reduces the same way).
- `as_int(x)`: Python's `int(x)` of a number: an integer unchanged, a float or a boolean
  truncated to intp.
- `empty(shape, dtype)`, `zeros(shape, dtype)`: numpy's `np.empty(shape, dtype)` and
  `np.zeros(shape, dtype)` (C order; the dtype is not optional).
- `prefetch(arr, index)`: no Python counterpart: a hint that the element at flat index
  `index` of a C-ordered array is read soon (LLVM's prefetch; it changes no value). The hair
  raster reads its segments through a list in depth order, one cache miss each, and asks for
  the one 16 entries on while it draws (25 % of the raster, docs/PERFORMANCE.md).

They run only inside kernels (numba types them); Python code keeps the builtins.

`ENTRY` and `HELPER` are the options of hairc's kernels (cached on disk, `jit.py`). numba
makes every function it compiles callable from Python and from C, lowering, optimising and
emitting machine code for a CPython wrapper (unboxing each argument) and a C wrapper (for
`cfunc`-style calls) beside it. Nothing calls a hairc kernel from C, so no kernel has the C
wrapper (`ENTRY`, a kernel Python calls, and `parallel.KERNEL`); a helper, a function only
other kernels call, has neither (`HELPER`): its callers link its code, not its wrappers.
Together 10-15 % of a first run's compiling. Python cannot call a helper; a function that
tests or Python code call takes `ENTRY`.

A helper, and a kernel that `parallel.over` runs, is compiled without numba's reference
counting (`NO_NRT`): with it, every array handed to a helper (the depth map to
`push_out_point`, the packed field to `_primitive_at`) is an atomic increment and decrement
of the array's count at each call, once a vertex or a step, and the two threads' counts of
one array share a cache line: the tracer took 1.8x, the push out of the head 1.5x as long
(docs/PERFORMANCE.md, "Reference counting, ninth round"). Without it a function can
allocate no array (numba refuses to compile one that does) and must return none: the few
that allocate (`HELPER_NRT`, `parallel.KERNEL_NRT`) keep it and hand their loops to a
helper that has none. Every helper, and every kernel Python calls that kernels call too,
says which it is: numba compiles a function that does not with the reference counting of
the first kernel that calls it (tests/test_kernel_ops.py reads every kernel's source for
allocations and calls that break these rules). A numba without the `_nrt` option compiles
every kernel with the counting, as before.
"""

from __future__ import annotations

import operator

import numpy as np
from numba.core import cgutils, types
from numba.core.cpu import CPUTargetOptions
from numba.core.typing import signature
from numba.extending import intrinsic

try:  # numba's own code for these (internal: a numba that moved it gets the builtins below)
    from numba.core.typing.npydecl import parse_dtype, parse_shape
    from numba.cpython.builtins import do_minmax
    from numba.np.arrayobj import _empty_nd_impl, _parse_shape
except ImportError:  # a numba without them
    do_minmax = None

ENTRY = {"cache": True, "no_cfunc_wrapper": True}  # a kernel Python calls
# no reference counting: allocates no array, returns none (a numba without the option counts)
_COUNTING = "_nrt" if hasattr(CPUTargetOptions, "_nrt") else None
NO_NRT = {_COUNTING: False} if _COUNTING else {}
WITH_NRT = {_COUNTING: True} if _COUNTING else {}
HELPER = {**ENTRY, "no_cpython_wrapper": True, **NO_NRT}  # a function only kernels call
HELPER_NRT = {**ENTRY, "no_cpython_wrapper": True, **WITH_NRT}  # one that allocates


def _pairwise(cmpop):
    def typer(typingctx, a, b):
        if not all(isinstance(t, (types.Number, types.Boolean)) for t in (a, b)):
            return None
        unified = typingctx.unify_types(a, b)
        if unified is None:
            return None

        def codegen(context, builder, sig, args):
            return do_minmax(context, builder, list(sig.args), list(args), cmpop)

        return signature(unified, a, b), codegen

    return typer


max2 = intrinsic(_pairwise(operator.gt))
max2.__doc__ = "Python's max(a, b) of two numbers, in a kernel."
min2 = intrinsic(_pairwise(operator.lt))
min2.__doc__ = "Python's min(a, b) of two numbers, in a kernel."


@intrinsic
def as_int(typingctx, x):
    """Python's int(x) of a number, in a kernel."""
    if not isinstance(x, (types.Integer, types.Boolean, types.Float)):
        return None
    result = x if isinstance(x, types.Integer) else types.intp

    def codegen(context, builder, sig, args):
        return context.cast(builder, args[0], sig.args[0], sig.return_type)

    return signature(result, x), codegen


def _array_of(shape, dtype) -> types.Array | None:
    nb_dtype = parse_dtype(dtype)
    ndim = parse_shape(shape)
    if nb_dtype is None or ndim is None:
        return None
    return types.Array(nb_dtype, ndim, "C")


def _constructor(zeroed: bool):
    def typer(typingctx, shape, dtype):
        result = _array_of(shape, dtype)
        if result is None:
            return None

        def codegen(context, builder, sig, args):
            shapes = _parse_shape(context, builder, sig.args[0], args[0])
            ary = _empty_nd_impl(context, builder, sig.return_type, shapes)
            if zeroed:
                cgutils.memset(builder, ary.data, builder.mul(ary.itemsize, ary.nitems), 0)
            return ary._getvalue()

        return signature(result, shape, dtype), codegen

    return typer


@intrinsic
def prefetch(typingctx, arr, index):
    """Ask the CPU to bring the cache line of arr's element at flat index `index` (C order)
    into its caches, for a read soon (LLVM's prefetch: no effect on any value, no fault)."""
    if not isinstance(arr, types.Array) or not isinstance(index, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        from llvmlite import binding
        from llvmlite import ir as llir

        ary = context.make_array(sig.args[0])(context, builder, args[0])
        ptr = builder.bitcast(builder.gep(ary.data, [args[1]]), llir.IntType(8).as_pointer())
        i32 = llir.IntType(32)
        fnty = llir.FunctionType(llir.VoidType(), [ptr.type, i32, i32, i32])
        # the intrinsic's name carries its pointer type: opaque from LLVM 17, i8* before
        name = "llvm.prefetch.p0" if binding.llvm_version_info[0] >= 17 else "llvm.prefetch.p0i8"
        fn = cgutils.get_or_insert_function(builder.module, fnty, name)
        builder.call(fn, [ptr, i32(0), i32(3), i32(1)])  # read, keep in every level, data
        return context.get_dummy_value()

    return signature(types.void, arr, index), codegen


empty = intrinsic(_constructor(zeroed=False))
empty.__doc__ = "numpy's np.empty(shape, dtype), in a kernel."
zeros = intrinsic(_constructor(zeroed=True))
zeros.__doc__ = "numpy's np.zeros(shape, dtype), in a kernel."


if do_minmax is None:  # numba's builtins, compiled per signature as before
    max2, min2, as_int, empty, zeros = max, min, int, np.empty, np.zeros
