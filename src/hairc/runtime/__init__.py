"""The runtime: a pure function of the IR (see pipeline.py for its stages in order).

Importing it first points numba's compile cache at `jit.KernelCacheLocator`, before any module
here defines a kernel, and has a terminal told when kernels compile (`jit.announce_compiles`)."""

from . import jit

jit.install()
jit.announce_compiles()
