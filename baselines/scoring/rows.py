"""The v0 leaderboard's rows and the running of one episode.

An :class:`Entry` is a row: a name, a loader that builds its policies (one per stratum, e.g. per
training seed) when the row runs, not before, and a note. :func:`available_entries` lists every
row the evaluator knows without reading any artefact. :func:`run_episode` runs one episode of a
policy and returns its metrics (:func:`baselines.scoring.metrics.episode_metrics`) and, for the figures,
an agent-rate trace.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from redundant_env.envs.env import RedundantPumaEnv
from redundant_env.layout import H_MAX, STEP

from ..agents import AGENTS
from ..policies import Policy, SB3Policy, classical_policies
from .metrics import episode_metrics

__all__ = ["AgentTrace", "Entry", "anfis_models", "available_entries", "puma", "run_episode", "shown"]


@dataclass
class Entry:
    """A leaderboard row: one policy per stratum (e.g. per training seed), evaluated alike.

    ``load`` builds the policies when the row is evaluated, not before: a trained artefact is
    read only for the rows asked for, and one that is missing or corrupt makes its own row
    fail (with the reason) while the others run.
    """

    name: str
    load: Callable[[], list[Policy]]
    note: str = ""
    strata: list[str] = field(default_factory=lambda: ["0"])

    @classmethod
    def single(cls, policy: Policy, note: str = "") -> Entry:
        return cls(policy.name, lambda: [policy], note, ["0"])


def puma(env: gym.Env) -> RedundantPumaEnv:
    """The ``RedundantPumaEnv`` under the wrappers of ``env`` (``TypeError`` for another env)."""
    u = env.unwrapped
    if not isinstance(u, RedundantPumaEnv):
        raise TypeError(f"expected a RedundantPuma env, got {type(u).__name__}")
    return u


@dataclass
class AgentTrace:
    """An episode sampled at the agent rate (a :class:`redundant_env.figures.RunTrace`): per
    step the state after it and the last control step's target, tool point, commanded torque
    and ``h`` (SI units)."""

    t: np.ndarray
    q: np.ndarray
    x: np.ndarray
    x_d: np.ndarray
    tau_cmd: np.ndarray
    h: np.ndarray


def run_episode(
    env: gym.Env, policy: Policy, seed: int, trace: bool = False
) -> tuple[dict[str, Any], AgentTrace | None]:
    """One episode; returns its metrics and (optionally) an agent-rate trace for the figures."""
    obs, _ = env.reset(seed=seed)
    policy.reset(seed)
    rewards: list[float] = []
    seconds = 0.0
    u = puma(env)
    rows: list[np.ndarray] = []
    qs: list[np.ndarray] = []
    terminated = truncated = False
    info: dict[str, Any] = {}
    while not (terminated or truncated):
        t0 = time.perf_counter()
        action = policy(obs)
        seconds += time.perf_counter() - t0
        obs, r, terminated, truncated, info = env.step(action)
        rewards.append(float(r))
        if trace:
            rows.append(u.last_step)
            qs.append(u.state[0])
    m = episode_metrics(u.episode_totals, rewards, terminated, info["termination"], info["t"], H_MAX, seconds)
    rec = None
    if trace and rows:
        out = np.array(rows)
        rec = AgentTrace(
            t=out[:, STEP.t],
            q=np.array(qs),
            x=out[:, STEP.x],
            x_d=out[:, STEP.x_d],
            tau_cmd=out[:, STEP.tau_cmd],
            h=out[:, STEP.h],
        )
    return m, rec


def shown(path: Path) -> str:
    """``path`` relative to the leaderboards' parent when inside it (as the docs name it)."""
    root = AGENTS.parent.parent
    try:
        return str(path.resolve().relative_to(root))
    except ValueError:
        return str(path)


def anfis_models() -> Path:
    """The folder of the shipped ANFIS nets, ``anfis/models/`` (found without importing torch)."""
    import anfis  # the package alone: its nets' folder

    return Path(anfis.__file__).resolve().parent / "models"


def _anfis_loader(models: Path, files: tuple[str, ...], build: str) -> Callable[[], list[Policy]]:
    def load() -> list[Policy]:
        missing = [f for f in files if not (models / f).is_file()]
        if missing:
            raise FileNotFoundError(
                f"{', '.join(missing)} missing in {models}: train the nets with `python -m anfis.train`"
            )
        from anfis import policy as ap  # imports torch: only when the row runs

        return [getattr(ap, build).from_folder(models)]

    return load


def _agent_loader(algo: str, runs: list[tuple[str, Path]], agents: Path) -> Callable[[], list[Policy]]:
    def load() -> list[Policy]:
        from ..agents import load_policy

        return [SB3Policy(load_policy(folder, agents)[0], f"{algo}-seed{seed}") for seed, folder in runs]

    return load


def available_entries(agents: Path = AGENTS, models: Path | None = None) -> dict[str, Entry]:
    """Every row the evaluator knows, by name; nothing is loaded until a row runs.

    The classical baselines; the ANFIS nets (``anfis``, ``anfis-miso``), expected in
    ``models`` (default ``anfis/models/``); the SB3 agents shipped in ``agents`` (one row per
    algorithm, its training seeds as strata), found by folder name (``<algo>-seed<S>``) in the
    safe format of :mod:`baselines.agents`.
    """
    from ..agents import discover

    models = anfis_models() if models is None else Path(models)
    entries = {p.name: Entry.single(p) for p in classical_policies()}
    note = "trained by `python -m anfis.train` (anfis/models/)"
    entries["anfis"] = Entry(
        "anfis", _anfis_loader(models, ("net1.json", "net2.json", "net3.json"), "ANFISPolicy"), note
    )
    entries["anfis-miso"] = Entry("anfis-miso", _anfis_loader(models, ("miso.json",), "MISOPolicy"), note)
    for algo, runs in discover(agents).items():
        seeds = [s for s, _ in runs]
        entries[algo] = Entry(
            algo,
            _agent_loader(algo, runs, Path(agents)),
            note=f"stable-baselines3 {algo.upper()}, {len(runs)} training seeds ({', '.join(seeds)}) as "
            f"strata; {shown(Path(agents))}/{algo}-seed*/",
            strata=seeds,
        )
    return entries
