"""Bad input is refused with a ValueError naming it, before any state changes: the SB3
adapter's actions, reset options and seeds of both envs, a damaged task table, the
controllers' self-motion."""

from __future__ import annotations

import shutil
import zipfile

import gymnasium as gym
import numpy as np
import pytest

import redundant_env  # noqa: F401
from redundant_env.control.computed_torque import ComputedTorqueController
from redundant_env.tasks import suite_table

BAD_ACTIONS = [
    np.full((4, 1), 0.5 + 0.5j),  # the imaginary part would be dropped by a float cast
    np.ones((4, 1), dtype=bool),
    np.full((4, 1), "0.5"),  # a numeric string would be parsed by a float cast
    np.full((4, 1), np.nan),
    np.zeros((4, 2)),
    np.zeros(3),
]


@pytest.mark.parametrize("actions", BAD_ACTIONS, ids=lambda a: f"{a.dtype}{a.shape}")
def test_the_sb3_adapter_refuses_what_the_env_refuses(actions):
    pytest.importorskip("stable_baselines3")
    from baselines.training.sb3_vec import NativeVecEnv

    venv = gym.make_vec("RedundantPuma-v1", num_envs=4)
    venv.reset(seed=0)
    with pytest.raises(ValueError) as env_error:
        venv.step(actions)
    env = NativeVecEnv("RedundantPuma-v1", num_envs=4)
    env.reset()
    with pytest.raises(ValueError) as adapter_error:
        env.step(actions)
    assert str(adapter_error.value) == str(env_error.value)


def test_the_sb3_adapter_keeps_float64_actions_finite():
    """``1e300`` is a finite action that the env clips to 1; a float32 cast made it ``inf``."""
    pytest.importorskip("stable_baselines3")
    from baselines.training.sb3_vec import NativeVecEnv

    env = NativeVecEnv("RedundantPuma-v1", num_envs=2)
    env.seed(0)
    env.reset()
    obs, *_ = env.step(np.full((2, 1), 1e300))
    ref = NativeVecEnv("RedundantPuma-v1", num_envs=2)
    ref.seed(0)
    ref.reset()
    ref_obs, *_ = ref.step(np.ones((2, 1), np.float32))
    np.testing.assert_array_equal(obs, ref_obs)


def _vector_env():
    venv = gym.make_vec("RedundantPuma-v1", num_envs=4)
    venv.reset(seed=0, options={"task_seeds": [0, 1, 2, 3]})
    for _ in range(30):
        venv.step(np.zeros((4, 1), np.float32))
    return venv


def test_a_refused_vector_reset_changes_nothing():
    """Every argument is checked before any arm restarts: after refused resets the env goes on
    exactly as its twin that saw none (observations, counters, random streams)."""
    venv, twin = _vector_env(), _vector_env()
    bad_options = [
        {"task_seeds": [20, 21, -1, 23]},  # one bad seed: arms 0-1 were restarted, 2-3 left
        {"task_seeds": [20, 21]},
        {"task_seeds": 20},
        {"task_seeds": (s for s in range(4))},
        {"task_seeds": [20, 21, 22, 2.5]},
        {"task_seeds": [20, 21, 22, True]},
        {"task_seed": [20, 21, 22, 23]},
        "task_seeds",
    ]
    for options in bad_options:
        with pytest.raises(ValueError, match=r"task_seed|options"):
            venv.reset(seed=5, options=options)
    for seed in (-1, [1, 2], 1.5, "0", [0, 1, 2, -3]):
        with pytest.raises(ValueError, match="seed"):
            venv.reset(seed=seed)
    rng = np.random.default_rng(0)
    for _ in range(1200):  # to the episodes' ends and through their autoresets
        a = rng.uniform(-0.2, 0.2, (4, 1)).astype(np.float32)
        got, want = venv.step(a), twin.step(a)
        for x, y in zip(got[:4], want[:4], strict=True):
            np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(venv.unwrapped.steps, twin.unwrapped.steps)
    _, info = venv.reset(seed=0, options={"task_seeds": np.array([20, 21, 22, 23])})  # an array is fine
    assert info["task_seed"].tolist() == [20, 21, 22, 23]


@pytest.mark.parametrize(
    "env_id,options,match",
    [
        ("RedundantPuma-v1", {"task_seeds": [1, 2]}, "task_seeds"),  # the vector env's key
        ("RedundantPuma-v1", {"task_seed": 1, "perturbed": True}, "perturbed"),
        ("RedundantPuma-v1", {"task_seed": iter([1])}, "task_seed"),
        ("RedundantPuma-v1", {"task_seed": 1.0}, "task_seed"),
        ("RedundantPuma-v1", ["task_seed"], "options"),
        ("RedundantPuma-v0", {"task_seed": 1}, "task_seed"),
        ("RedundantPuma-v0", {"radius": 0.2}, "radius"),
    ],
)
def test_the_single_env_refuses_unknown_options(env_id, options, match):
    env = gym.make(env_id)
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)
    env.reset(seed=0, options={})  # an empty dict is what SB3's DummyVecEnv passes


@pytest.mark.parametrize("damage", ["truncated", "garbage", "missing key", "object array", "wrong shape"])
def test_a_damaged_task_table_is_one_clear_error(tmp_path, monkeypatch, damage):
    table = tmp_path / "v1_tasks.npz"
    shutil.copyfile(suite_table.TABLE_PATH, table)
    if damage == "truncated":
        table.write_bytes(table.read_bytes()[: table.stat().st_size // 2])
    elif damage == "garbage":
        table.write_bytes(b"not a zip file at all")
    else:
        with np.load(suite_table.TABLE_PATH) as z:
            arrays = {k: z[k] for k in z.files}
        if damage == "missing key":
            del arrays["model"]
        elif damage == "object array":
            arrays["rows"] = np.array([object()] * 3)
        else:
            arrays["rows"] = arrays["rows"][:, :5]
        np.savez(table, **arrays)
        assert zipfile.is_zipfile(table)
    monkeypatch.setattr(suite_table, "TABLE_PATH", table)
    suite_table.load_table.cache_clear()
    suite_table._table_task.cache_clear()
    try:
        env = gym.make("RedundantPuma-v1")
        with pytest.raises(ValueError, match=r"damaged.*python -m redundant_env\.tasks\.suite_table --build"):
            env.reset(seed=0, options={"task_seed": 1})
    finally:
        suite_table.load_table.cache_clear()
        suite_table._table_task.cache_clear()


def test_the_controller_refuses_a_self_motion_that_overflows():
    from redundant_env.control.adaptive import AdaptiveController

    q, qd = np.array([0.59, 0.66, 3.2]), np.zeros(3)
    x = np.array([0.7, 0.1])
    for ctrl in (ComputedTorqueController(), AdaptiveController()):
        for s in (1e308, -1e7, np.inf, 1j):
            with pytest.raises(ValueError, match="self_motion"):
                ctrl.command(q, qd, x, np.zeros(2), np.zeros(2), self_motion=s)
        out = ctrl.command(q, qd, x, np.zeros(2), np.zeros(2), self_motion=100.0)
        assert np.all(np.isfinite(out.tau_cmd))
    nan_state = np.full_like(ComputedTorqueController().initial_state(), np.nan)
    with pytest.raises(ValueError, match="cstate"):
        ctrl = ComputedTorqueController(integral_gain=10.0)
        ctrl.command(q, qd, x, np.zeros(2), np.zeros(2), cstate=nan_state)
