"""The trained ANFIS nets as leaderboard policies.

``anfis`` (the paper's §4): ``h(q)`` in (``obs[:, OBS.h] · h_max``), the three SISO nets give the
self-motion velocities ``q̇_n,j``, and their projection on the null-space direction
``n = obs[:, OBS.n]`` is the coefficient ``s = n · q̇_n`` (rad/s), so the learned self-motion
never disturbs the task; the action is ``s / s_max`` clipped to [-1, 1].

``anfis-miso``: ``(h, n·∇h)`` in (``OBS.h``, ``OBS.n_grad_h`` times ``h_max``), one net gives ``s``.

``anfis-v1`` (``RedundantPuma-v1``): the arm's shape ``(θ3, θ5)`` in — θ3 from its sine and
cosine, θ5 from its position in its range (``OBS_V1.q_range``, θ5 spans more than a turn) — one
net gives ``s`` (rad/s). Manipulability, the null-space direction and the joint-range term of
the multi-criterion law are all functions of the shape (not of θ2), so the net replaces that
law's gradient computation by a lookup, as the paper's nets replace the analytic one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from redundant_env.control.self_motion import AnfisLaw
from redundant_env.layout import H_MAX, MAX_SELF_MOTION_SPEED, OBS, OBS_V1
from redundant_env.policy import Policy

from .model import ANFIS

__all__ = ["MODELS", "ANFISPolicy", "MISOPolicy", "V1Policy", "available", "shape_inputs"]

MODELS = Path(__file__).parent / "models"


class ANFISPolicy(Policy):
    """Three SISO nets ``h -> q̇_n,j``, projected on ``n``."""

    name = "anfis"

    def __init__(self, nets: list[ANFIS], s_max: float = MAX_SELF_MOTION_SPEED) -> None:
        if len(nets) != 3 or any(n.n_inputs != 1 for n in nets):
            raise ValueError("ANFISPolicy needs three single-input nets")
        self.nets = nets
        self.s_max = float(s_max)

    @classmethod
    def from_folder(cls, folder: Path = MODELS) -> ANFISPolicy:
        return cls([ANFIS.load(folder / f"net{j}.json") for j in (1, 2, 3)])

    def act(self, obs: np.ndarray) -> np.ndarray:
        h = obs[:, OBS.h].astype(np.float64) * H_MAX
        qdn = np.stack([net.predict(h) for net in self.nets], axis=1)
        s = np.einsum("bj,bj->b", obs[:, OBS.n].astype(np.float64), qdn)
        return np.clip(s / self.s_max, -1.0, 1.0)[:, None]


class MISOPolicy(Policy):
    """One net ``(h, n·∇h) -> s``."""

    name = "anfis-miso"

    def __init__(self, net: ANFIS, s_max: float = MAX_SELF_MOTION_SPEED) -> None:
        if net.n_inputs != 2:
            raise ValueError("MISOPolicy needs a two-input net")
        self.net = net
        self.s_max = float(s_max)

    @classmethod
    def from_folder(cls, folder: Path = MODELS) -> MISOPolicy:
        return cls(ANFIS.load(folder / "miso.json"))

    def act(self, obs: np.ndarray) -> np.ndarray:
        x = np.stack([obs[:, OBS.h], obs[:, OBS.n_grad_h]], axis=1).astype(np.float64) * H_MAX
        return np.clip(self.net.predict(x) / self.s_max, -1.0, 1.0)[:, None]


def shape_inputs(obs: np.ndarray) -> np.ndarray:
    """``(θ3, θ5)`` (rad) of v1 observations, ``(B, 2)``: θ3 by ``atan2`` of its sine and
    cosine, θ5 from ``q_range`` and the suite's joint range."""
    from redundant_env.tasks.suite import JOINT_LIMITS

    lo, hi = JOINT_LIMITS[2]
    o = obs.astype(np.float64)
    q3 = np.arctan2(o[:, OBS.sin_q][:, 1], o[:, OBS.cos_q][:, 1])
    q5 = 0.5 * (lo + hi) + o[:, OBS_V1.q_range][:, 2] * 0.5 * (hi - lo)
    return np.stack([q3, q5], axis=1)


class V1Policy(Policy):
    """One net ``(θ3, θ5) -> s`` trained on ``RedundantPuma-v1`` (``baselines.training.anfis_v1``)."""

    name = "anfis-v1"

    def __init__(self, net: ANFIS, s_max: float = MAX_SELF_MOTION_SPEED) -> None:
        if net.n_inputs != 2:
            raise ValueError("V1Policy needs a two-input net")
        self.net = net
        self.s_max = float(s_max)

    @classmethod
    def from_folder(cls, folder: Path = MODELS) -> V1Policy:
        return cls(ANFIS.load(folder / "v1.json"))

    def engine_law(self) -> AnfisLaw:
        """The net as the engine's ANFIS law (``Engine.step(..., law=...)``: evaluated from the
        state at every control step)."""
        prem = [mf.params.detach().numpy() for mf in self.net.memberships]
        theta = self.net.consequents.detach().numpy().reshape(self.net.n_rules, 3)
        return AnfisLaw(self.net.lo.numpy(), self.net.hi.numpy(), (prem[0], prem[1]), theta, self.s_max)

    def act(self, obs: np.ndarray) -> np.ndarray:
        if obs.shape[1] < OBS_V1.size:
            raise ValueError(f"anfis-v1 needs the v1 observation ({OBS_V1.size} fields), got {obs.shape[1]}")
        return np.clip(self.net.predict(shape_inputs(obs)) / self.s_max, -1.0, 1.0)[:, None]


def available(folder: Path = MODELS) -> list[Policy]:
    """The ANFIS policies whose model files exist in ``folder``."""
    out: list[Policy] = []
    if all((folder / f"net{j}.json").exists() for j in (1, 2, 3)):
        out.append(ANFISPolicy.from_folder(folder))
    if (folder / "miso.json").exists():
        out.append(MISOPolicy.from_folder(folder))
    return out
