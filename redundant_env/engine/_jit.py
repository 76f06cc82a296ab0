"""numba decorators of the compiled backend (imported only when that backend is used).

Flags: ``fastmath`` without ``nnan``/``ninf`` (the finiteness checks must stay meaningful) and
without reassociation in the SIMD block kernel (a lane computes exactly what the scalar remainder
loop computes, so results do not depend on an arm's position in its block), numpy's error model
(no zero-division branches in the loop body). Helpers are inlined into their callers and
compiled with the caller's flags. Every kernel is cached on disk by numba.
"""

from __future__ import annotations

import numba

_FMV = {"contract", "nsz"}
#: a kernel called from Python (SIMD-friendly flags)
vjit = numba.njit(cache=True, nogil=True, fastmath=_FMV, error_model="numpy")
#: a kernel whose outer loop runs on numba's thread pool
pjit = numba.njit(cache=True, nogil=True, parallel=True, fastmath=_FMV, error_model="numpy")
#: a helper inlined into its callers
ijit = numba.njit(cache=True, nogil=True, fastmath=_FMV, error_model="numpy", inline="always")
prange = numba.prange


_width = [0]  # the thread count last set (numba's setting is per Python thread; a hint suffices)


def set_threads(n: int) -> None:
    """Threads of the next threaded call (at most numba's pool size); a no-op when unchanged."""
    if _width[0] != n:
        numba.set_num_threads(n)
        _width[0] = n
