"""The compiled step's kernel choice: never more threads than the process was given, threads
only where they pay (measured), either kernel forced by the ``threads`` option."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import redundant_env  # noqa: F401
from redundant_env.engine import threads as kt
from redundant_env.engine.threads import MIN_THREADED_ARMS, KernelThreads, pool_size, thread_cap


@pytest.fixture
def two_cpus(monkeypatch):
    """A process with two CPUs and a two-thread pool, whatever this machine has."""
    monkeypatch.setattr(kt, "pool_size", lambda: 2)
    monkeypatch.setattr(kt.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)


def _run(chooser: KernelThreads, cost: dict[bool, float], calls: int) -> list[bool]:
    """``calls`` calls on a fake machine where a call costs ``cost[threaded]`` s."""
    picked = []
    for _ in range(calls):
        threaded = chooser.pick()
        chooser.record(cost[threaded])
        picked.append(threaded)
    return picked


def test_the_cap_is_the_affinity_mask_the_pool_and_omp_num_threads(monkeypatch, two_cpus):
    assert thread_cap() == 2
    monkeypatch.setattr(kt.os, "sched_getaffinity", lambda pid: {3}, raising=False)
    assert thread_cap() == 1  # taskset -c 3
    monkeypatch.setattr(kt.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "1")  # a Ray task with num_cpus=1 runs with this
    assert thread_cap() == 1
    monkeypatch.setenv("OMP_NUM_THREADS", "not a number")
    assert thread_cap() == 2
    monkeypatch.setattr(kt, "pool_size", lambda: 1)  # NUMBA_NUM_THREADS=1
    assert thread_cap() == 1


def test_one_cpu_or_few_arms_never_run_the_threaded_kernel(monkeypatch, two_cpus):
    assert KernelThreads(MIN_THREADED_ARMS - 1).choice == "serial"
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    chooser = KernelThreads(1024)
    assert not any(_run(chooser, {False: 1e-3, True: 1e-4}, 500))
    assert chooser.counts == [0, 0] and chooser.threads == 1


def test_auto_follows_the_faster_kernel_as_the_load_changes(two_cpus):
    chooser = KernelThreads(256)
    idle = {False: 1.0e-3, True: 0.7e-3}  # threads pay
    busy = {False: 1.6e-3, True: 4.0e-3}  # threads fight for the cores
    picked = _run(chooser, idle, 20_000)
    assert chooser.choice == "threaded"
    assert np.mean(picked[-10_000:]) > 0.99  # probes of the serial kernel: under 1 % of calls
    picked = _run(chooser, busy, 3_000)
    assert chooser.choice == "serial"
    assert np.mean(picked[-1_500:]) < 0.02
    _run(chooser, idle, 20_000)
    assert chooser.choice == "threaded"


def test_auto_judges_by_the_mean_not_by_the_typical_call(two_cpus):
    """On a busy machine the threaded call is usually fast and now and then stalls for a
    scheduler slice; the mean decides (its median would pick the slower kernel)."""
    chooser = KernelThreads(256)
    rng = np.random.default_rng(0)
    for _ in range(20_000):
        threaded = chooser.pick()
        chooser.record((0.2e-3 + (4e-3 if rng.random() < 0.15 else 0.0)) if threaded else 0.35e-3)
    assert chooser.choice == "serial"  # mean 0.8 ms against 0.35 ms; median 0.2 ms


def test_the_threads_option_forces_either_kernel():
    venv = gym.make_vec("RedundantPuma-v0", num_envs=MIN_THREADED_ARMS, threads=1)
    assert venv.unwrapped.kernel_threads.choice == "serial"
    if pool_size() >= 2:
        venv = gym.make_vec("RedundantPuma-v0", num_envs=8, threads=2)
        assert venv.unwrapped.kernel_threads.choice == "threaded"
    for bad in (0, -1, 1.5, "two", True, pool_size() + 1):
        with pytest.raises(ValueError, match="threads"):
            gym.make_vec("RedundantPuma-v0", num_envs=2, threads=bad)


def test_serial_threaded_and_auto_give_the_same_bits():
    """The choice changes the speed, never the result."""
    runs = []
    for threads in (1, "auto", pool_size()):
        venv = gym.make_vec("RedundantPuma-v1", num_envs=MIN_THREADED_ARMS, threads=threads)
        venv.reset(seed=3)
        rng = np.random.default_rng(0)
        obs = [venv.step(rng.uniform(-1, 1, (MIN_THREADED_ARMS, 1)).astype(np.float32))[0] for _ in range(30)]
        runs.append(np.array(obs))
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])


_TORCH_CHECK = """
import numba, numpy as np, torch, gymnasium as gym
import redundant_env
torch.set_num_threads(1)
out = {}
for threads in (2, "auto"):
    venv = gym.make_vec("RedundantPuma-v1", num_envs=64, threads=threads)
    venv.reset(seed=0)
    for _ in range(3000):  # auto: past its calibration (30 ms of kernel time on each kernel)
        venv.step(np.zeros((64, 1), np.float32))
    counts = venv.unwrapped.kernel_threads.counts
    out[str(threads)] = [torch.get_num_threads(), numba.get_num_threads(), counts]
print(out)
"""


def test_stepping_a_threaded_env_leaves_torchs_threads_alone():
    """numba's OpenMP layer sets the calling thread's OpenMP count when its width is set, and
    torch's CPU build reads the same count: the env puts torch's back (a fresh interpreter, so
    that numba's layer starts here, with a pool of two whatever the machine has)."""
    import ast
    import os
    import subprocess
    import sys

    pytest.importorskip("torch")
    env = {**os.environ, "NUMBA_NUM_THREADS": "2", "OMP_NUM_THREADS": ""}
    res = subprocess.run(
        [sys.executable, "-c", _TORCH_CHECK], capture_output=True, text=True, env=env, timeout=600
    )
    assert res.returncode == 0, res.stderr[-2000:]
    out = ast.literal_eval(res.stdout.strip().splitlines()[-1])
    assert out["2"][:2] == [1, 2]  # torch at its one thread, numba's threaded kernel at two
    assert out["2"][2] == [0, 0]  # a fixed kernel is not counted
    torch_threads, _, (_, threaded) = out["auto"]
    assert torch_threads == 1 and threaded > 0  # auto's calibration ran the threaded kernel
