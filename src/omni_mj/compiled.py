"""How omni_mj compiles its kernels (numba): the one decorator every kernel uses.

``cache=True``: compiled once per machine and kept on disk, next to the source (or in
``NUMBA_CACHE_DIR``); ``nogil``: the batch's threads and a sweep's workers are not serialised by
the GIL; ``error_model="numpy"``: a division by zero gives inf/NaN as numpy does (which the
engine then reports as a non-finite state or a controller fault), never an exception inside a
kernel. ``fastmath`` stays off: IEEE arithmetic, with LLVM's ``sin``, ``cos``, ``exp``, ``atan2``,
which may differ from numpy's SIMD ones in the last bit; the reproducibility check's noise
floors are what absorbs that, never a bit-equality test.
"""

from __future__ import annotations

import numba

jit = numba.njit(cache=True, nogil=True, error_model="numpy")
"""The kernels' decorator (see the module doc)."""
