"""The engine's backends: whether numba is there, the choice ``"auto"`` / ``"numba"`` /
``"numpy"``, the compiled module, and the announcement of a kernel's first (compiling) call."""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import os
import sys
import threading
import time
from collections.abc import Iterator
from types import ModuleType

__all__ = [
    "ANNOUNCE_AFTER_S",
    "BACKENDS",
    "HAVE_NUMBA",
    "WARM",
    "first_call",
    "load_kernels",
    "resolve_backend",
]

BACKENDS = ("auto", "numba", "numpy")


#: numba is installed and not disabled (``REDUNDANT_PUMA_NO_NUMBA=1``); checked without importing it.
def _numba_installed() -> bool:
    if os.environ.get("REDUNDANT_PUMA_NO_NUMBA", "") == "1":
        return False
    try:
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):  # a broken or blocked installation
        return False


HAVE_NUMBA: bool = _numba_installed()

#: Seconds a kernel's first call may take before :func:`first_call` says it is compiling.
ANNOUNCE_AFTER_S = 2.0
WARM: set[str] = set()


def resolve_backend(backend: str) -> str:
    """``"auto"`` -> ``"numba"`` when available, else ``"numpy"``; validates the name."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be 'auto', 'numba' or 'numpy', got {backend!r}")
    if backend == "auto":
        return "numba" if HAVE_NUMBA else "numpy"
    if backend == "numba" and not HAVE_NUMBA:
        raise ValueError("backend='numba' requested but numba is not available")
    return backend


def load_kernels() -> ModuleType:
    """The compiled backend's module (importing it imports numba)."""
    return importlib.import_module("redundant_env.engine._compiled")


@contextlib.contextmanager
def first_call(name: str) -> Iterator[None]:
    """Around a call of the compiled kernel ``name``: the first call in a process compiles it
    (numba: about 25 s for all kernels on an idle 2-core machine, up to 2 min on a loaded one)
    or loads it from numba's cache (about a second). If it is still running after
    :data:`ANNOUNCE_AFTER_S`, one line on stderr says what is happening, and one more when it is
    done. Later calls pass straight through."""
    if name in WARM:
        yield
        return
    done = threading.Event()
    shown: list[float] = []
    t0 = time.perf_counter()

    def announce() -> None:
        if not done.wait(ANNOUNCE_AFTER_S):
            shown.append(t0)
            print(
                f"redundant_env: compiling the numba kernels ({name}) on first use; this takes 20 s to "
                "2 min, once: numba caches them for later runs ...",
                file=sys.stderr,
                flush=True,
            )

    watcher = threading.Thread(target=announce, daemon=True)
    watcher.start()
    try:
        yield
    finally:
        done.set()
        watcher.join()
        WARM.add(name)
        if shown:
            print(
                f"redundant_env: {name} ready after {time.perf_counter() - t0:.0f} s",
                file=sys.stderr,
                flush=True,
            )
