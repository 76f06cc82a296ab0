"""Environment throughput, side by side with Gymnasium's MuJoCo ``Reacher-v5``.

    python benchmarks/env_speed.py [--seconds 3] [--rounds 5] [--backend auto|numba|numpy]
                                   [--controllers]
    python benchmarks/env_speed.py --threads [--load 2] [--seconds 12] [--rounds 6]
    python benchmarks/env_speed.py --compare ROOT [--seconds 20] [--rounds 6]

Measures, in one run: env steps per second of ``RedundantPuma-v0`` (``env.unwrapped``, random
actions, resets included) and of ``Reacher-v5``; env-steps per second of the native vector env at
K = 1, 16, 256 and of ``make_vec("Reacher-v5", 16, "sync")``; prints the ratios. MuJoCo is a
benchmark-only dependency (``pip install -e ".[bench]"``); without it the Reacher rows are
skipped. ``--controllers`` adds the torque laws (``controller="pid"``, ``"adaptive"``) in the single
env and the vector env at K = 256, with their ratios to computed torque (``"pinv"``) measured in
the same rounds.

``--threads``: the compiled step's kernel choice at K = 256 and 1024 (``threads="auto"``, the
default) against the serial kernel (``threads=1``) and the threaded one (``threads=`` numba's
pool), each in its own vector env of v0, random actions; ``--load N`` starts ``N`` CPU-bound
processes beside it for the measurement (and ends them, by their ids). The default should run
within 0.9× of the better of the two in both conditions.

``--compare ROOT``: this checkout against another one (a ``git worktree`` of an older commit),
v0 and v1, the single env and the vector env at K = 256: two warm worker processes, one per
checkout (``PYTHONPATH``), measure each case in turn, one at a time, ``--rounds`` times in
alternating order (``--seconds`` in all); the table gives each case's rates and the per-round
ratio this / that. Run it once first to compile the other checkout's kernels (numba caches them
beside its sources).

Timings are wall-clock on a shared machine whose speed drifts by 2× within minutes, so the
measurements are interleaved: ``--rounds`` rounds each measure every environment for
``seconds / rounds``; a rate is the median over the rounds, and a ratio the median of the
per-round ratios (both sides measured within the same second). The script uses only the public
Gymnasium API, so it runs unchanged on older commits (``PYTHONPATH=<worktree>``).
"""

from __future__ import annotations

import argparse
import platform
import time
from typing import Any

import gymnasium as gym
import numpy as np

import redundant_env  # registers RedundantPuma-v0


def _rate_single(env: gym.Env, seconds: float, seed: int = 0) -> float:
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(1024)]
    # warm-up (JIT compilation, caches)
    for k in range(200):
        _, _, te, tr, _ = env.step(actions[k % 1024])
        if te or tr:
            env.reset()
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(200):
            _, _, te, tr, _ = env.step(actions[n % 1024])
            n += 1
            if te or tr:
                env.reset()
    return n / (time.perf_counter() - t0)


def _rate_vector(env, seconds: float, seed: int = 0) -> float:
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    shape = env.action_space.shape
    lo, hi = env.single_action_space.low, env.single_action_space.high
    actions = [rng.uniform(lo, hi, size=shape).astype(np.float32) for _ in range(64)]
    for k in range(20):
        env.step(actions[k % 64])
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(10):
            env.step(actions[n % 64])
            n += 1
    return n * env.num_envs / (time.perf_counter() - t0)


def _threads(seconds: float, rounds: int, load: int) -> None:
    """The ``threads`` option at K = 256 and 1024: auto against serial and threaded."""
    import subprocess
    import sys

    from redundant_env.engine.threads import pool_size, thread_cap

    width = pool_size()
    print(f"numba pool {width} threads, thread cap {thread_cap()}, {load} CPU-bound processes beside\n")
    kinds = {"auto": "auto", "serial": 1, "threaded": width}
    envs = {
        (k, kind): gym.make_vec("RedundantPuma-v0", num_envs=k, threads=value)
        for k in (256, 1024)
        for kind, value in kinds.items()
    }
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(load)]
    try:
        for env in envs.values():  # warm-up (and the auto kernel's calibration) under the same load
            _rate_vector(env, 0.3)
        per_round: dict[tuple[int, str], list[float]] = {key: [] for key in envs}
        share = seconds / max(1, rounds) / len(envs)
        for _ in range(rounds):
            for key, env in envs.items():
                per_round[key].append(_rate_vector(env, share))
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    print("| K | auto | serial | threaded | auto / better | auto's kernel now (serial, threaded calls) |")
    print("|---|---|---|---|---|---|")
    for k in (256, 1024):
        r = {kind: np.array(per_round[(k, kind)]) for kind in kinds}
        better = np.maximum(r["serial"], r["threaded"])
        kt = envs[(k, "auto")].unwrapped.kernel_threads
        print(
            f"| {k} | {np.median(r['auto']):,.0f} | {np.median(r['serial']):,.0f} | "
            f"{np.median(r['threaded']):,.0f} | {np.median(r['auto'] / better):.2f} | "
            f"{kt.choice} ({kt.counts[0]}, {kt.counts[1]}) |"
        )
    for k in (256, 1024):
        r = {kind: np.array(per_round[(k, kind)]) for kind in kinds}
        ratios = r["auto"] / np.maximum(r["serial"], r["threaded"])
        print(f"K = {k}, auto / better per round: {', '.join(f'{v:.2f}' for v in ratios)}")


#: The cases of ``--compare`` (and ``--worker``): env id and ``K`` (``None``: the single env).
COMPARE_CASES: dict[str, tuple[str, int | None]] = {
    "v0 single env": ("RedundantPuma-v0", None),
    "v0 vector env, K = 256": ("RedundantPuma-v0", 256),
    "v1 single env": ("RedundantPuma-v1", None),
    "v1 vector env, K = 256": ("RedundantPuma-v1", 256),
}


def _worker(backend: str) -> None:
    """A measuring process: builds :data:`COMPARE_CASES` once (warmed up), then for each line
    ``{"case": name, "seconds": s}`` on stdin answers one line ``{"rate": env-steps/s}``."""
    import json
    import sys

    envs: dict[str, tuple[Any, Any]] = {}
    for name, (env_id, k) in COMPARE_CASES.items():
        if k is None:
            envs[name] = (gym.make(env_id, backend=backend).unwrapped, _rate_single)
        else:
            vec = gym.make_vec(env_id, num_envs=k, vectorization_mode="vector_entry_point", backend=backend)
            envs[name] = (vec, _rate_vector)
    for env, rate in envs.values():
        rate(env, 0.5)
    print(json.dumps({"package": redundant_env.__file__}), flush=True)
    for line in sys.stdin:
        ask = json.loads(line)
        env, rate = envs[ask["case"]]
        print(json.dumps({"rate": rate(env, float(ask["seconds"]))}), flush=True)


def _compare(root: str, seconds: float, rounds: int, backend: str) -> None:
    """This checkout against the one at ``root`` (``PYTHONPATH``): two warm worker processes, one
    per checkout, measure each case in turn (only one runs at a time), ``rounds`` times in
    alternating order; each case's rate (median of the rounds) and this / that per round."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    here = str(Path(__file__).resolve().parents[1])
    share = seconds / max(1, rounds) / len(COMPARE_CASES) / 2
    workers, pkgs = {}, {}
    for side, path in (("this", here), ("that", str(Path(root).resolve()))):
        cmd = [sys.executable, __file__, "--worker", "--backend", backend]
        env = {**os.environ, "PYTHONPATH": path}
        workers[side] = subprocess.Popen(
            cmd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        pkgs[side] = json.loads(workers[side].stdout.readline())["package"]  # type: ignore[union-attr]
    per: dict[str, dict[str, list[float]]] = {"this": {}, "that": {}}
    try:
        for r in range(rounds):
            for name in COMPARE_CASES:
                for side in ("this", "that") if r % 2 == 0 else ("that", "this"):
                    w = workers[side]
                    w.stdin.write(json.dumps({"case": name, "seconds": share}) + "\n")  # type: ignore[union-attr]
                    w.stdin.flush()  # type: ignore[union-attr]
                    rate = json.loads(w.stdout.readline())["rate"]  # type: ignore[union-attr]
                    per[side].setdefault(name, []).append(rate)
    finally:
        for w in workers.values():
            w.stdin.close()  # type: ignore[union-attr]
            w.wait()
    print(f"this: {pkgs['this']}\nthat: {pkgs['that']}\n")
    print(f"| case | this (env-steps/s) | that | this / that (median of {rounds} rounds) | per round |")
    print("|---|---|---|---|---|")
    for name in COMPARE_CASES:
        a, b = np.array(per["this"][name]), np.array(per["that"][name])
        rounds_text = ", ".join(f"{v:.2f}" for v in a / b)
        print(
            f"| {name} | {np.median(a):,.0f} | {np.median(b):,.0f} | {np.median(a / b):.2f} | {rounds_text} |"
        )


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="time per environment (s), over all rounds")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds")
    ap.add_argument("--backend", default="auto", choices=["auto", "numba", "numpy"])
    ap.add_argument("--controllers", action="store_true", help="also measure controller='pid', 'adaptive'")
    ap.add_argument("--threads", action="store_true", help="the thread choice: auto, serial, threaded")
    ap.add_argument("--load", type=int, default=0, help="with --threads: CPU-bound processes run beside it")
    ap.add_argument("--compare", metavar="ROOT", default=None, help="this checkout against the one at ROOT")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    return ap


def _envs(backend: str, controllers: bool) -> tuple[dict[str, tuple[Any, Any]], tuple[str, ...]]:
    envs: dict[str, tuple[Any, Any]] = {
        "RedundantPuma-v0 single env": (gym.make("RedundantPuma-v0", backend=backend).unwrapped, _rate_single)
    }
    try:
        envs["Reacher-v5 single env"] = (gym.make("Reacher-v5").unwrapped, _rate_single)
    except Exception as exc:  # mujoco missing
        print(f"Reacher-v5 skipped: {type(exc).__name__}: {exc}")
    for k in (1, 16, 256):
        env = gym.make_vec("RedundantPuma-v0", num_envs=k, backend=backend)
        envs[f"RedundantPuma-v0 vector env, K = {k}"] = (env, _rate_vector)
    laws = ("pid", "adaptive") if controllers else ()
    for law in laws:
        envs[f"RedundantPuma-v0 single env, {law}"] = (
            gym.make("RedundantPuma-v0", backend=backend, controller=law).unwrapped,
            _rate_single,
        )
        env = gym.make_vec("RedundantPuma-v0", num_envs=256, backend=backend, controller=law)
        envs[f"RedundantPuma-v0 vector env, K = 256, {law}"] = (env, _rate_vector)
    if "Reacher-v5 single env" in envs:
        envs["Reacher-v5 sync vector env, K = 16"] = (
            gym.make_vec("Reacher-v5", num_envs=16, vectorization_mode="sync"),
            _rate_vector,
        )
    return envs, laws


def main() -> None:
    args = _parser().parse_args()
    if args.worker:
        _worker(args.backend)
        return
    if args.compare:
        _compare(args.compare, args.seconds, args.rounds, args.backend)
        return
    if args.threads:
        _threads(args.seconds, args.rounds, args.load)
        return
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, gymnasium {gym.__version__}, "
        f"backend {args.backend}, redundant_env from {redundant_env.__file__}"
    )
    envs, laws = _envs(args.backend, args.controllers)
    for env, rate in envs.values():  # warm-up: compilation, caches
        rate(env, 0.2)
    per_round: dict[str, list[float]] = {name: [] for name in envs}
    share = args.seconds / max(1, args.rounds)
    for _ in range(args.rounds):
        for name, (env, rate) in envs.items():
            per_round[name].append(rate(env, share))
    rates = {name: float(np.median(v)) for name, v in per_round.items()}
    print(f"\n| environment | env-steps/s (median of {args.rounds} rounds) |\n|---|---|")
    for name, r in rates.items():
        print(f"| {name} | {r:,.0f} |")
    _ratios(per_round, "Reacher-v5 single env" in envs, laws)


def _ratios(per_round: dict[str, list[float]], reacher: bool, laws: tuple[str, ...]) -> None:
    def ratio(a: str, b: str) -> str:
        x = np.array(per_round[a]) / np.array(per_round[b])
        return f"{np.median(x):.2f} (rounds: {', '.join(f'{v:.1f}' for v in x)})"

    print("\nratios (median of the per-round ratios):")
    single = "RedundantPuma-v0 single env"
    if reacher:
        print(f"  single env / Reacher-v5 single:        {ratio(single, 'Reacher-v5 single env')}")
        vec16, reacher16 = "RedundantPuma-v0 vector env, K = 16", "Reacher-v5 sync vector env, K = 16"
        print(f"  vector K=16 / Reacher-v5 sync K=16:    {ratio(vec16, reacher16)}")
    print(f"  vector K=256 / single env:             {ratio('RedundantPuma-v0 vector env, K = 256', single)}")
    print(f"  vector K=16 / single env:              {ratio('RedundantPuma-v0 vector env, K = 16', single)}")
    for law in laws:
        print(f"  {law} / pinv, single env:   {ratio(f'{single}, {law}', single)}")
        k256 = "RedundantPuma-v0 vector env, K = 256"
        print(f"  {law} / pinv, vector K=256: {ratio(f'{k256}, {law}', k256)}")


if __name__ == "__main__":
    main()
