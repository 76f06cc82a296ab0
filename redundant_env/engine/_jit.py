"""numba decorators of the compiled backend (imported only when that backend is used).

Flags: ``fastmath`` without ``nnan``/``ninf`` (the finiteness checks must stay meaningful) and
without reassociation in the SIMD block kernel (a lane computes exactly what the scalar remainder
loop computes, so results do not depend on an arm's position in its block), numpy's error model
(no zero-division branches in the loop body). Helpers are inlined into their callers and
compiled with the caller's flags. Every kernel is cached on disk by numba.

numba's cache checks a kernel's own source file only, not the files it inlines from nor the
layouts whose offsets it bakes in: after an edit of ``_scalar.py``, ``_loaders.py`` or
``redundant_env/layout.py`` a cached kernel would read its rows at the old offsets. So on import
this module fingerprints the engine's sources and the layouts and, where the fingerprint
differs from the one the cache was built under, clears the engine's numba cache first (the
kernels then compile afresh, once).
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numba

_HERE = Path(__file__).resolve().parent
_STAMP = _HERE / "__pycache__" / "numba-sources.sha256"


def _fingerprint() -> str:
    """The SHA-256 of the engine's sources and of the layouts (``redundant_env/layout.py``)."""
    h = hashlib.sha256()
    for f in [*sorted(_HERE.glob("*.py")), _HERE.parent / "layout.py"]:
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def refresh_stale_cache() -> bool:
    """Clear the engine's numba cache (``__pycache__/*.nbi``, ``*.nbc``) if it was built from
    other sources; whether it did. A read-only install is left as it is."""
    try:
        now = _fingerprint()
        if _STAMP.exists() and _STAMP.read_text().strip() == now:
            return False
        for f in [*_STAMP.parent.glob("*.nbi"), *_STAMP.parent.glob("*.nbc")]:
            f.unlink(missing_ok=True)
        _STAMP.parent.mkdir(exist_ok=True)
        tmp = _STAMP.with_suffix(f".{id(now)}.tmp")
        tmp.write_text(now + "\n")
        tmp.replace(_STAMP)
        return True
    except OSError:
        return False


refresh_stale_cache()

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
    """Threads of the next threaded call (at most numba's pool size); a no-op when unchanged.

    Under numba's ``omp`` threading layer ``numba.set_num_threads`` (and the layer's launch, at
    the first call) also sets the calling thread's OpenMP thread count, and torch's CPU build runs
    on the same ``libgomp``: its ``torch.get_num_threads()`` *is* that count. A trainer that set
    torch to one thread would find it at numba's width after the env's first threaded call, and
    its gradient steps 50-100× slower on a busy machine. So where torch is loaded its thread
    count is read before and put back after; numba's kernels keep their own width (numba passes
    it to each parallel region), so the threaded kernel runs as wide as before
    (``tests/test_threads.py`` checks both)."""
    if _width[0] != n:
        torch = sys.modules.get("torch")
        before = torch.get_num_threads() if torch is not None else None
        numba.set_num_threads(n)
        if torch is not None and torch.get_num_threads() != before:
            torch.set_num_threads(before)
        _width[0] = n
