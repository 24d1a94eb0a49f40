"""How omni_mj compiles its kernels (numba): the one decorator every kernel uses.

Every kernel is compiled ``nogil`` (the batch's threads and a sweep's workers are not serialised
by the GIL) with ``error_model="numpy"`` (a division by zero gives inf/NaN as numpy does, which
the engine then reports as a non-finite state or a controller fault, never an exception inside a
kernel). ``fastmath`` stays off: IEEE arithmetic, with LLVM's ``sin``, ``cos``, ``exp``,
``atan2``, which may differ from numpy's SIMD ones in the last bit; the reproducibility check's
noise floors are what absorbs that, never a bit-equality test.

Compiled code is kept in numba's on-disk cache (next to the source, else the user's cache folder,
or ``NUMBA_CACHE_DIR``), so that only a machine's first run compiles. A fault of the cache never
costs a run, only a compile, with one note on stderr per process: a cache file that is corrupt
or truncated is treated as missing (and replaced), and with no writable cache folder anywhere
(a read-only install, a read-only home) the kernels are compiled in each process.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba
from numba.core.caching import FunctionCache

F = TypeVar("F", bound=Callable[..., Any])

_noted = False


def note(what: str) -> None:
    """One line on stderr, the first time a cache fault is met in this process."""
    global _noted
    if not _noted:
        _noted = True
        print(f"omni_mj: {what}; the kernels are compiled in this process instead", file=sys.stderr)


class GuardedCache(FunctionCache):
    """numba's on-disk cache of one kernel, whose faults cost a compile, never the run."""

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        """The cached compile of ``sig``, or ``None`` (missing, or unreadable: then removed)."""
        try:
            return super().load_overload(sig, target_context)
        except Exception as exc:  # a corrupt or truncated index or data file
            note(f"numba's cache file for {self._name} is unreadable ({type(exc).__name__})")
            with contextlib.suppress(OSError):  # the next save writes a fresh index
                os.remove(self._cache_file._index_path)
            return None

    def save_overload(self, sig: Any, data: Any) -> None:
        """Keep a compile in the cache, if the cache can take it."""
        try:
            super().save_overload(sig, data)
        except Exception as exc:  # a full disk, a folder made read-only meanwhile
            note(f"numba's cache cannot keep {self._name} ({type(exc).__name__}: {exc})")


def jit(fn: F) -> F:
    """Compile ``fn`` as a kernel (see the module doc), cached through :class:`GuardedCache`."""
    dispatcher: Any = numba.njit(nogil=True, error_model="numpy")(fn)
    try:
        # what numba's own ``cache=True`` does (Dispatcher.enable_caching), with the guarded cache
        dispatcher._cache = GuardedCache(dispatcher.py_func)
    except RuntimeError as exc:  # "no locator available": nowhere to write a cache
        note(f"no writable folder for numba's cache ({exc})")
    return cast(F, dispatcher)
