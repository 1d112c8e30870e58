"""The runtime: a pure function of the IR (see pipeline.py for its stages in order).

Importing it first points numba's compile cache at `jit.KernelCacheLocator`, before any module
here defines a kernel."""

from . import jit

jit.install()
