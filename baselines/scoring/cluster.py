"""The leaderboard's scoring spread over processes or a Ray cluster: ``benchmark evaluate
--workers N`` / ``--address ADDR``.

:class:`ProcessRunner` runs the jobs of :func:`~baselines.scoring.scorer.score_rows` in ``N``
worker processes of this machine (``spawn``; each with one torch thread and its share of the
cores for the compiled step — the kernels give the same bits on any number of threads): the main job's
default uses the machine's cores, and a job whose policies cannot be pickled (a lambda) runs
here instead. :func:`ray_runner` is a :data:`~baselines.scoring.scorer.Runner` too: each job of
:func:`~baselines.scoring.scorer.score_rows` (one group of policies on one task set under one
variant) becomes a Ray task of one CPU, on a local Ray instance (``--address local``) or a
cluster (``auto``, ``ray://host:10001``), as :mod:`baselines.training.ray_sweep` runs its trials.
The jobs are the same as on one machine — the same policies side by side on the same arms — so
the episodes, the tables and the result files are the same (a test checks it). The policies
travel to the workers pickled by Ray (they are the rows the driver loaded: the shipped agents
in their safe format, never an unpickled user zip unless ``--trust-pickle`` loaded it).
Needs the ``[tune]`` extra (``pip install "redundant-puma[tune]"``).
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from .runtime import one_torch_thread
from .scorer import Job, Runner, run_job

__all__ = ["ProcessRunner", "default_workers", "ray_runner"]


def default_workers() -> int:
    """The cores this process may use (at most 8): the main job's ``--workers``."""
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        n = os.cpu_count() or 1
    return max(1, min(n, 8))


def _worker(threads: int) -> None:
    """A worker's set-up: its share of the cores for the compiled step (read by
    :func:`redundant_env.engine.threads.thread_cap`), one torch thread."""
    os.environ["OMP_NUM_THREADS"] = str(threads)
    one_torch_thread()


class ProcessRunner:
    """Jobs in ``workers`` processes (a :data:`~baselines.scoring.scorer.Runner`); ``close()``
    (or ``with``) ends them."""

    def __init__(self, workers: int) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be an int >= 1, got {workers!r}")
        ctx = multiprocessing.get_context("spawn")  # never fork a process with torch/numba threads
        threads = max(1, default_workers() // workers)  # the cores shared out: no worker oversubscribes
        self.pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker, initargs=(threads,))

    def __call__(self, jobs: list[Job], on_result: Callable[[int], None]) -> list[Any]:
        out: list[Any] = [None] * len(jobs)
        futures, here = {}, []
        for i, job in enumerate(jobs):
            try:
                pickle.dumps(job[0])
            except Exception:  # e.g. a lambda: this job runs in this process
                here.append(i)
                continue
            futures[self.pool.submit(run_job, *job)] = i
        for i in here:
            out[i] = run_job(*jobs[i])
            on_result(i)
        for f in as_completed(futures):
            i = futures[f]
            out[i] = f.result()
            on_result(i)
        return out

    def close(self) -> None:
        self.pool.shutdown()

    def __enter__(self) -> ProcessRunner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _remote_job(policies: list[Any], seeds: list[int], env_kwargs: dict[str, Any]) -> Any:
    one_torch_thread()  # a worker's networks on one thread, as here
    return run_job(policies, seeds, env_kwargs)


def ray_runner(address: str, num_cpus: int | None = None) -> Runner:
    """A runner of jobs as Ray tasks on ``address`` (``local``: a Ray instance on this machine
    with ``num_cpus`` CPUs, default all). Joins Ray if it is initialised already."""
    try:
        import ray
    except ImportError as exc:
        raise ImportError('--address needs Ray: pip install "redundant-puma[tune]"') from exc
    if not ray.is_initialized():
        where = None if address == "local" else address
        ray.init(address=where, num_cpus=num_cpus if where is None else None,
                 include_dashboard=False, log_to_driver=False)  # fmt: skip
    remote = ray.remote(num_cpus=1)(_remote_job)

    def run(jobs: list[Job], on_result: Callable[[int], None]) -> list[Any]:
        refs = {remote.remote(*job): i for i, job in enumerate(jobs)}
        out: list[Any] = [None] * len(jobs)
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            i = refs[ready[0]]
            out[i] = ray.get(ready[0])
            on_result(i)
        return out

    return run
