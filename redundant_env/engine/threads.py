"""How many threads the compiled step may use, and whether threads pay.

The compiled step has a serial kernel and a threaded one (its blocks of arms spread over
numba's thread pool). Threads pay on an idle machine from a few blocks of arms on (about 1.3–1.5×
at K = 256 on two cores). They cost on a busy one: numba's OpenMP layer spins its workers
after each call, and a worker that waits for a core holds up the whole call, so with two other
CPU-bound processes on a 2-core machine the threaded kernel ran 1.6–5× *slower* than the serial
one (``benchmarks/env_speed.py --threads`` measures both). No fixed rule gets both cases right,
so by default the engine measures:

* :func:`thread_cap` — the threads this process was given: the CPU affinity mask, numba's pool
  (``NUMBA_NUM_THREADS``) and ``OMP_NUM_THREADS`` when set (Ray sets it to a task's CPU count:
  a Ray trial with one CPU runs serial kernels). With a cap of 1 the threaded kernel never runs.
* :class:`KernelThreads` ``("auto")`` — below :data:`MIN_THREADED_ARMS` arms, serial. From there
  it times its calls: a calibration runs each kernel for about 30 ms of kernel time, then it
  runs the faster one (by the mean time per call) and runs the other for 30 ms now and then —
  after 0.5 s of kernel time following a switch, the interval doubling to 8 s while the choice
  holds, or at once when the chosen kernel slows by half — so a change in the machine's load
  moves it to the other kernel within about a second. Once settled the probes cost about 1 %.
* ``threads=1`` forces the serial kernel, ``threads=k`` the threaded one on ``k`` threads (at
  most numba's pool, :func:`pool_size`): the env option ``threads``.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["MIN_THREADED_ARMS", "KernelThreads", "check_threads", "pool_size", "thread_cap"]

#: Fewer arms than this (two blocks of 32) always run the serial kernel.
MIN_THREADED_ARMS = 64
_RUN_S = 0.03  # kernel seconds of one measuring run (several scheduler slices: a stalled worker shows)
_FIRST_INTERVAL_S = 0.5  # kernel seconds between probes after a switch; doubles while the choice holds
_MAX_INTERVAL_S = 8.0
_SWITCH_RATIO = 0.95  # switch when the other kernel's mean time per call is below this fraction
_SLOWDOWN = 1.5  # probe at once when the chosen kernel's window mean grows by this factor


def _env_int(name: str) -> int | None:
    value = os.environ.get(name, "").strip()
    if not value:
        return None
    try:
        n = int(value.split(",")[0])  # OMP_NUM_THREADS may list nested levels: "4,2"
    except ValueError:
        return None
    return n if n >= 1 else None


def pool_size() -> int:
    """The size of numba's thread pool (``NUMBA_NUM_THREADS``, by default the affinity mask's
    CPU count); 1 when numba is not installed."""
    try:
        from numba import config
    except ImportError:
        return 1
    return max(1, int(getattr(config, "NUMBA_NUM_THREADS", 1)))


def thread_cap() -> int:
    """The threads this process may use: the smallest of the CPU affinity mask's size, numba's
    pool and ``OMP_NUM_THREADS`` (when set). Read at each call: Ray sets ``OMP_NUM_THREADS`` per
    task."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        cpus = os.cpu_count() or 1
    caps = [cpus, pool_size()]
    omp = _env_int("OMP_NUM_THREADS")
    if omp is not None:
        caps.append(omp)
    return max(1, min(caps))


def check_threads(threads: object) -> int | str:
    """The ``threads`` option: ``"auto"`` or an int in ``[1, pool_size()]``; ``ValueError``
    otherwise."""
    if isinstance(threads, str) and threads == "auto":
        return "auto"
    top = pool_size()
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or not 1 <= threads <= top:
        raise ValueError(
            f"threads must be 'auto' or an int in [1, {top}] (numba's thread pool, NUMBA_NUM_THREADS), "
            f"got {threads!r}"
        )
    return int(threads)


class KernelThreads:
    """Which kernel the compiled step of ``n`` arms runs: :meth:`pick` before a call,
    :meth:`record` its wall time after it.

    ``threads``: ``"auto"`` (measured, see the module docs), 1 (serial) or ``k`` (threaded on
    ``k`` threads). Under ``"auto"`` the kernels are compared by their *mean* time per call over
    runs of about 30 ms of kernel time: on a busy machine the threaded kernel is usually fast
    and now and then stalls for a scheduler slice (4 ms and more), so its median flatters it.
    The calibration runs each kernel once; afterwards the chosen kernel runs in windows of the
    same length, and a probe runs the other one for a window after :data:`_FIRST_INTERVAL_S`
    of kernel time (doubling to :data:`_MAX_INTERVAL_S` while the choice holds), or at once
    when a window of the chosen kernel is 1.5× slower than when it was chosen. The first call
    of each run is not counted (it wakes or quiets the thread pool).
    """

    def __init__(self, n: int, threads: int | str = "auto") -> None:
        threads = check_threads(threads)
        self.fixed: int | None = None
        if threads != "auto":
            self.fixed = int(threads)
        elif n < MIN_THREADED_ARMS or thread_cap() < 2:
            self.fixed = 1
        #: threads of the threaded kernel
        self.width = self.fixed if self.fixed is not None else min(thread_cap(), pool_size())
        self._running = False  # the chosen kernel (False: serial, True: threaded)
        self._mode = False  # the kernel of the current run
        self._calibrating = True
        self._probing = True  # the current run is a calibration or a probe run
        self._fresh = True  # the next call is the first of a run: not counted
        self._sum, self._calls = 0.0, 0  # the current run's counted seconds and calls
        self._mean = [float("inf"), float("inf")]  # last measured mean per call (serial, threaded)
        self._chosen_mean = float("inf")  # the chosen kernel's mean when it was chosen
        self._clock = 0.0  # kernel seconds so far
        self._next_probe = 0.0
        self._interval = _FIRST_INTERVAL_S
        #: how often each kernel ran (serial, threaded), for benchmarks and tests
        self.counts = [0, 0]

    @property
    def threads(self) -> int:
        """Threads of the kernel the next call runs (1: serial)."""
        if self.fixed is not None:
            return self.fixed
        return self.width if self._mode else 1

    @property
    def choice(self) -> str:
        """``"serial"`` or ``"threaded"``: the kernel chosen now (or fixed)."""
        if self.fixed is not None:
            return "serial" if self.fixed == 1 else "threaded"
        return "threaded" if self._running else "serial"

    def pick(self) -> bool:
        """Whether the next call runs the threaded kernel."""
        return self.fixed > 1 if self.fixed is not None else self._mode

    def record(self, seconds: float, counted: bool = True) -> None:
        """The wall time (s) of the call :meth:`pick` chose; ``counted=False`` for a call that
        compiled or loaded its kernel and says nothing about its speed."""
        if self.fixed is not None:
            return
        self.counts[int(self._mode)] += 1
        self._clock += seconds
        if not counted or self._fresh:
            self._fresh = False
            return
        self._sum += seconds
        self._calls += 1
        if self._sum < _RUN_S or self._calls < 4:
            return
        mean = self._sum / self._calls
        self._sum, self._calls = 0.0, 0
        self._mean[int(self._mode)] = mean
        if self._probing:
            self._decide()
        elif mean > _SLOWDOWN * self._chosen_mean or self._clock >= self._next_probe:
            self._start_run(not self._running, probing=True)  # look at the other kernel

    def _start_run(self, mode: bool, probing: bool) -> None:
        self._mode, self._probing, self._fresh = mode, probing, True
        self._sum, self._calls = 0.0, 0

    def _decide(self) -> None:
        if self._calibrating and not self._mode:  # calibration: the threaded kernel next
            self._start_run(True, probing=True)
            return
        serial, threaded = self._mean
        mine, other = (threaded, serial) if self._running else (serial, threaded)
        if self._calibrating:
            self._running, self._calibrating = threaded < serial, False
        elif other < _SWITCH_RATIO * mine:
            self._running, self._interval = not self._running, _FIRST_INTERVAL_S
        else:
            self._interval = min(2.0 * self._interval, _MAX_INTERVAL_S)
        self._chosen_mean = self._mean[int(self._running)]
        self._next_probe = self._clock + self._interval
        self._start_run(self._running, probing=False)
