"""Python's `max`, `min` and `int` for hairc's kernels, lowered in place.

numba implements the builtins `max`, `min` and `int` as overloads: each signature a kernel
calls them with (float64 and float64, float32 and float64, int64 and int64, ...) is compiled
as a function of its own, about 30 ms each, in every process that compiles a kernel; hairc's
kernels call them with about 40 signatures, a second of a first run. These are numba
intrinsics that emit the same instructions at the call site (numba's own `do_minmax` and
cast), so they give the same bits and compile nothing:

- `max2(a, b)`, `min2(a, b)`: Python's `max(a, b)` and `min(a, b)` of two numbers: both cast
  to their unified type, the first returned unless the second is greater (less), so a NaN
  second argument is never returned and `max2(-0.0, 0.0)` is -0.0. Python's three-argument
  `max(a, b, c)` is `max2(max2(a, b), c)` (numba's reduces the same way).
- `as_int(x)`: Python's `int(x)` of a number: an integer unchanged, a float or a boolean
  truncated to intp.

They run only inside kernels (numba types them); Python code keeps the builtins.
"""

from __future__ import annotations

import operator

from numba.core import types
from numba.core.typing import signature
from numba.cpython.builtins import do_minmax
from numba.extending import intrinsic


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
