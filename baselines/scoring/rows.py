"""The v0 leaderboard's rows and the running of one episode.

An :class:`Entry` is a row: a name, a loader that builds its policies (one per stratum, e.g. per
training seed) when the row runs, not before, and a note. :func:`available_entries` lists every
row the evaluator knows without reading any artefact. :func:`run_episodes` runs a policy's
episodes on the one scorer's vector env and returns their metrics
(:func:`baselines.scoring.metrics.episode_metrics`) and, for the figures, an agent-rate trace.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from redundant_env.envs.env import RedundantPumaEnv
from redundant_env.envs.spec import V0
from redundant_env.layout import H_MAX, STEP
from redundant_env.tasks.circle import TaskSetup

from ..agents import AGENTS
from ..policies import Policy, classical_policies
from .metrics import episode_metrics
from .scorer import drive, make_arms

__all__ = ["AgentTrace", "Entry", "anfis_models", "available_entries", "puma", "run_episodes", "shown"]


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


def run_episodes(
    policy: Policy, seeds: Sequence[int], env_id: str = V0.id, trace: bool = False, **env_kwargs: Any
) -> tuple[list[dict[str, Any]], AgentTrace | None, TaskSetup | None]:
    """One episode of ``policy`` per seed on the one scorer's vector env
    (:func:`baselines.scoring.scorer.drive`), as v0's leaderboard has always run them: the env
    and the policy reset with the episode's seed (``reset(seed=s)``, ``policy.reset(s)``), one
    episode after another. Returns each episode's metrics
    (:func:`baselines.scoring.metrics.episode_metrics`, with the seed) and, if ``trace``, the
    first episode's agent-rate trace and task for the figures. Raises what the policy raised."""
    env = make_arms(env_id, 1, [policy], **env_kwargs)
    eps: list[dict[str, Any]] = []
    rec = setup = None
    for k, seed in enumerate(seeds):
        a = drive(env, [policy], [int(seed)], trace=(0,) if trace and k == 0 else (), policy_seed=int(seed))
        if a.failed[0] is not None:
            env.close()
            raise a.failed[0]
        steps = int(a.steps[0])
        m = episode_metrics(
            a.totals[0], a.ret[0], steps, bool(a.term[0]), a.reason[0], a.t_end[0], H_MAX, a.seconds[0]
        )
        eps.append({**m, "seed": int(seed)})
        if k == 0:
            setup = a.setups[0]
            rows, qs = a.traces.get(0, ([], []))
            if rows:
                out = np.array(rows)
                x, x_d, tau, h = out[:, STEP.x], out[:, STEP.x_d], out[:, STEP.tau_cmd], out[:, STEP.h]
                rec = AgentTrace(out[:, STEP.t], np.array(qs), x, x_d, tau, h)
    env.close()
    return eps, rec, setup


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
        from ..agents import load_agent

        return [load_agent(folder, agents, None, f"{algo}-seed{seed}") for seed, folder in runs]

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
