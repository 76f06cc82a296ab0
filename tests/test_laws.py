"""The tracking-law registry: a law is one class and one registry entry.

The PD law below is written here and nowhere else: registering it makes ``controller="pd"``
an env option with its own validated, documented options, and the env runs an episode with it
(on the numpy backend: the compiled engine has no loop for it)."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from redundant_env.control import laws
from redundant_env.control.base import ControlOutput, TrackingLaw, as_self_motion
from redundant_env.layout import CSTATE
from redundant_env.options import Interval, Option
from redundant_env.robot.dynamics import gravity_torque
from redundant_env.robot.kinematics import kinematic_state


@dataclass(frozen=True, kw_only=True)
class PDLaw(TrackingLaw):
    """Task-space PD with gravity compensation, no feed-forward: ``τ = Jᵀ (K e + D ė) + g(q)``
    plus the null-space servo ``τ_n = A n K_n (s − nᵀq̇)`` (``A`` left out: the rotor-free unit)."""

    name = "pd"
    summary = "task-space PD with gravity compensation, no feed-forward"
    options = {
        "pd_stiffness": Option(2e4, Interval(0.0, 1e6, lo_open=True), "N/m", "`pd`: task stiffness"),
        "pd_damping": Option(900.0, Interval(0.0, 1e5), "N·s/m", "`pd`: task damping"),
    }
    stiffness: float = 2e4
    damping: float = 900.0

    @classmethod
    def from_options(cls, model, values: Mapping[str, Any]) -> TrackingLaw:
        return cls(
            model=model,
            null_space_gain=values["null_space_gain"],
            stiffness=values["pd_stiffness"],
            damping=values["pd_damping"],
        )

    def command(self, q, qd, x_d, xd_d, xdd_d, self_motion=None, cstate=None, dt=1e-3) -> ControlOutput:
        st = kinematic_state(q, qd, self.model)
        f = self.stiffness * (np.asarray(x_d) - st.x) + self.damping * (np.asarray(xd_d) - st.xd)
        tau_cmd = np.einsum("...ji,...j->...i", st.J, f) + gravity_torque(q, self.model)
        if self_motion is not None:
            s = as_self_motion(self_motion)
            sigma = np.einsum("...i,...i->...", st.n, qd)
            tau_cmd = tau_cmd + st.n * (self.null_space_gain * (s - sigma))[..., None]
        cs = np.zeros((*np.shape(q)[:-1], CSTATE.size)) if cstate is None else np.asarray(cstate, dtype=float)
        return ControlOutput(self.clip(tau_cmd), tau_cmd, st, np.zeros_like(tau_cmd), cs)


@pytest.fixture
def pd_law() -> Iterator[type[TrackingLaw]]:
    laws.register(PDLaw)
    try:
        yield PDLaw
    finally:
        laws.unregister("pd")


def test_the_four_laws_are_registered_in_order():
    assert list(laws.LAWS)[:4] == ["pinv", "dls", "pid", "adaptive"]
    assert laws.get("pinv").name == "pinv"
    with pytest.raises(ValueError, match="controller must be one of"):
        laws.get("pd")


def test_a_new_law_is_one_class_and_one_registry_entry(pd_law):
    env = gym.make("RedundantPuma-v0", controller="pd", pd_stiffness=3e4)
    assert isinstance(env.unwrapped.controller, PDLaw) and env.unwrapped.controller.stiffness == 3e4
    assert env.unwrapped.config.pd_stiffness == 3e4 and env.unwrapped.config.pd_damping == 900.0
    obs, _ = env.reset(seed=0)
    done, steps, rewards, info = False, 0, 0.0, {}
    while not done:
        obs, r, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))
        rewards += r
        steps += 1
        done = term or trunc
    assert steps == 400 and not term, info["termination"]
    assert np.all(np.isfinite(obs)) and np.isfinite(rewards)
    assert info["e_max"] < 5e-3  # PD without feed-forward tracks to within millimetres
    env.close()


def test_a_new_law_s_options_are_validated_and_documented(pd_law):
    from redundant_env.envs.config import arguments_markdown

    with pytest.raises(ValueError, match="pd_stiffness"):
        gym.make("RedundantPuma-v0", controller="pd", pd_stiffness=-1.0)
    assert "| `pd_stiffness` | 20000 | (0, 1e+06] | N/m |" in arguments_markdown()
    with pytest.raises(ValueError, match="backend='numba' cannot run controller='pd'"):
        pytest.importorskip("numba")
        gym.make("RedundantPuma-v0", controller="pd", backend="numba")


def test_the_registry_refuses_a_clash():
    class Unnamed(TrackingLaw):
        pass

    with pytest.raises(ValueError, match="name"):
        laws.register(Unnamed)

    class Again(TrackingLaw):
        name = "pinv"

    with pytest.raises(ValueError, match="registered already"):
        laws.register(Again)
    assert laws.LAWS["pinv"] is laws.PseudoInverseLaw
