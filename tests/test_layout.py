"""The named layouts and the light public module; the core without numba (and without Gymnasium)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from redundant_env import layout as L
from redundant_env.envs.config import EnvConfig
from redundant_env.envs.env import RedundantPumaEnv
from redundant_env.robot.kinematics import max_manipulability


def test_fields_are_indices_or_slices_that_tile_the_row():
    for lay in (L.PARAMS, L.CTRL, L.PATH, L.REWARD, L.METRICS, L.STEP, L.OBS):
        covered = np.zeros(lay.size, dtype=int)
        for name, f in lay:
            covered[f] += 1
            assert lay.start(name) == (f if isinstance(f, int) else f.start)
        assert np.all(covered == 1), lay.title
    assert L.OBS.size == RedundantPumaEnv().observation_space.shape[0] == 21
    assert L.OBS.h == 15 and L.OBS.n == slice(16, 19) and L.OBS.n_grad_h == 19


def test_a_layout_is_read_only_and_names_its_fields_in_errors():
    with pytest.raises(AttributeError, match="read-only"):
        L.OBS.h = 3
    with pytest.raises(AttributeError, match=r"no field 'hh'.*n_grad_h"):
        _ = L.OBS.hh
    with pytest.raises(ValueError):
        L.Layout("bad", [("a", 1), ("a", 2)])


def test_shared_values_have_one_source():
    assert max_manipulability()[0] == L.H_MAX
    c = EnvConfig()
    assert c.max_self_motion_speed == L.MAX_SELF_MOTION_SPEED
    assert (c.dls_lambda_max, c.dls_threshold) == (L.DLS_LAMBDA_MAX, L.DLS_THRESHOLD)
    from baselines import policies
    from redundant_env import demo

    assert policies.AnalyticGradientPolicy().alpha == demo.DEFAULT_ALPHA == L.ANALYTIC_ALPHA
    assert policies.DampedLeastSquaresPolicy().env_kwargs["dls_lambda_max"] == c.dls_lambda_max
    assert policies.S_MAX == c.max_self_motion_speed
    assert [L.REASONS[s] for s in L.Status] == [
        "",
        "torque",
        "tracking",
        "non-finite",
        "joint limit",
        "contact",
    ]


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=300
    )


def test_policies_import_without_gymnasium_or_numba():
    r = _run(
        """
        import sys
        sys.modules["gymnasium"] = None  # an import of either now raises ImportError
        sys.modules["numba"] = None
        import numpy as np
        from redundant_env.layout import H_MAX, OBS
        from baselines.policies import AnalyticGradientPolicy
        obs = np.zeros((2, OBS.size), np.float32)
        obs[:, OBS.n_grad_h] = 0.1
        a = AnalyticGradientPolicy()(obs).ravel()
        print(a[0] * 8.0 / (75.0 * H_MAX * 0.1), sys.modules["gymnasium"], sys.modules["numba"])
        """
    )
    assert r.returncode == 0, r.stderr
    ratio, gym_mod, numba_mod = r.stdout.split()
    assert float(ratio) == pytest.approx(1.0, rel=1e-6)  # a = α h_max (n·∇h / h_max) / s_max
    assert gym_mod == numba_mod == "None"  # neither was imported


def test_the_numpy_backend_runs_with_numba_absent():
    """Task construction, the recorder and the env, with numba unimportable."""
    r = _run(
        """
        import sys
        sys.modules["numba"] = None
        import gymnasium as gym
        import redundant_env
        from redundant_env import engine
        from redundant_env.simulate import simulate
        from redundant_env.tasks.circle import TaskConfig, make_task
        assert not engine.HAVE_NUMBA
        s = make_task(TaskConfig(radius=0.08))
        rec = simulate(s.task, s.q_start, s.qd_start, 0.05)
        env = gym.make("RedundantPuma-v0")
        obs, _ = env.reset(seed=0)
        obs, r, te, tr, info = env.step(env.action_space.sample())
        print(len(rec.t), env.unwrapped.config.backend, sys.modules["numba"] is not None)
        """
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["50", "auto", "False"]


def test_tuned_settings_are_the_committed_sweeps_best(tmp_path):
    """``redundant_env/data/tuned.json`` holds the ``best`` of both committed sweeps, and its
    reader refuses a damaged file; the writer replaces one section and keeps the other."""
    import json
    from pathlib import Path

    from redundant_env.tuned import TUNED, read_tuned, write_tuned

    boards = Path(__file__).resolve().parents[1] / "leaderboards"
    assert dict(TUNED["sweep"]) == json.loads((boards / "sweeps.json").read_text())["best"]
    assert dict(TUNED["control_sweep"]) == json.loads((boards / "control-sweep.json").read_text())["best"]
    path = tmp_path / "tuned.json"
    write_tuned("sweep", {"alpha": 1}, path)
    write_tuned("control_sweep", {"ki": 2.0}, path)
    assert read_tuned(path) == {"sweep": {"alpha": 1.0}, "control_sweep": {"ki": 2.0}}
    path.write_text('{"sweep": {"alpha": NaN}}')
    with pytest.raises(ValueError, match="finite numbers"):
        read_tuned(path)
