"""Work done in a second process while this one goes on with its own.

A runtime command (`hairc build`, `hairc render`) starts with two serial, single-threaded jobs
that do not depend on each other: compiling the script (the compiler's modules and the compile
itself, 0.15-0.3 s) and importing the runtime (numpy, numba and the kernels' modules, about
0.35 s). Python runs one of them at a time, so a 2-core machine leaves a core idle while both
run. `run_beside(work, meanwhile)` runs `work()` in a forked child while `meanwhile()` runs here,
and returns the child's value (pickled back through a pipe). The compile is a pure function of
its inputs, so its value is the one this process would compute, and every output the same bytes
(tested). The price: a script with errors is reported once both are done (after about 0.35 s
rather than the compile's 0.15-0.3 s); `hairc check` compiles alone.

It forks only where that is safe and pays: on Linux, and only before numba is imported here
(its worker threads and any thread of this process would not survive a fork; and a process that
has the runtime already has nothing to import). Everywhere else, and when the child fails in any
way (it cannot fork, it dies, it sends nothing), it returns None and the caller runs `work()`
itself, which reports whatever went wrong as it always does.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import sys
import threading
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")

ENABLED = True  # False: never fork (tests compare both ways)


def can_fork() -> bool:
    """Whether `run_beside` would fork here, now."""
    return (
        ENABLED
        and sys.platform.startswith("linux")
        and hasattr(os, "fork")
        and "numba" not in sys.modules
        and threading.active_count() == 1
    )


def run_beside(work: Callable[[], T], meanwhile: Callable[[], object]) -> T | None:
    """work()'s value, computed in a forked child while meanwhile() runs in this process; None
    when no child computed it (see the module's doc): the caller then calls work() itself.
    meanwhile() runs only beside a child (where none can start, it is not run: the caller's
    later work does it after work(), as it would without this module); what it raises is
    raised here, the child killed first."""
    if not can_fork():
        return None
    try:
        read_end, write_end = os.pipe()
    except OSError:
        return None
    try:
        pid = os.fork()
    except OSError:
        os.close(read_end)
        os.close(write_end)
        return None
    if pid == 0:  # the child: compute, send, and leave without running this process's exits
        status = 1
        try:
            os.close(read_end)
            data = pickle.dumps(work(), protocol=pickle.HIGHEST_PROTOCOL)
            with os.fdopen(write_end, "wb") as sink:
                sink.write(data)
            status = 0
        except BaseException:  # noqa: BLE001, S110 - the parent computes it again
            pass
        finally:
            os._exit(status)
    os.close(write_end)
    pipe = os.fdopen(read_end, "rb")
    try:
        meanwhile()
        data = pipe.read()
        try:
            _, status = os.waitpid(pid, 0)
        except ChildProcessError:  # reaped already (SIGCHLD ignored here): the data tells
            status = 0
    except BaseException:  # meanwhile() raised, or Ctrl-C: the child's work is not wanted
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
        with contextlib.suppress(OSError):
            os.waitpid(pid, 0)
        raise
    finally:
        pipe.close()
    if status != 0 or not data:
        return None
    try:
        return pickle.loads(data)
    except Exception:  # noqa: BLE001 - torn: the caller computes it
        return None
