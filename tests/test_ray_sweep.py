"""``baselines.training.ray_sweep``: a local Ray sweep gathers its trials, skips them when rerun, records
and retries failures, and refuses to overwrite another trial's folder."""

from __future__ import annotations

import json
import time

import pytest

pytest.importorskip("ray", reason='the Ray sweep needs the tune extra: pip install "redundant-puma[tune]"')

from baselines.agents import CONFIG_FILE, HISTORY_FILE, POLICY_FILE, load_policy
from baselines.training.ray_sweep import SPACES, _parse_grid, plan, run_trials, split_setting, trial_key
from baselines.training.settings import HYPERPARAMS_V1


@pytest.fixture(scope="module")
def ray_local():
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_two_trial_sweep_gathers_and_skips(tmp_path, ray_local):
    out, runs = tmp_path / "agents", tmp_path / "runs"
    trials = plan(["sac"], [0, 1], {"sac": 300}, eval_freq={"sac": 300})
    assert [t["folder"] for t in trials] == ["sac-seed0", "sac-seed1"]
    t0 = time.perf_counter()
    rec = run_trials(trials, out, runs, retries=0)
    seconds = time.perf_counter() - t0
    assert seconds < 60, f"the 2-trial sweep took {seconds:.0f} s"
    for t in trials:
        folder = out / t["folder"]
        assert sorted(p.name for p in folder.iterdir()) == sorted([CONFIG_FILE, HISTORY_FILE, POLICY_FILE])
        cfg = json.loads((folder / CONFIG_FILE).read_text())
        assert cfg["env_id"] == "RedundantPuma-v1" and cfg["split"] == "train"
        assert cfg["seed"] == t["seed"] and cfg["timesteps"] == 300 and cfg["trial"] == trial_key(t)
        assert cfg["hyperparams"] == HYPERPARAMS_V1["sac"]
        hist = json.loads((folder / HISTORY_FILE).read_text())
        assert [h["timesteps"] for h in hist] == [300] and "return_mean" in hist[0]
        policy, _ = load_policy(folder, out)  # the safe format: weights + settings, no pickle
        assert policy.observation_space.shape == (24,)
        assert rec["trials"][t["folder"]]["status"] == "finished"
    # the gathered folders have the umask's mode (mkdtemp made them 0700: unreadable to others)
    import os

    umask = os.umask(0)
    os.umask(umask)
    assert all((out / t["folder"]).stat().st_mode & 0o777 == 0o777 & ~umask for t in trials)
    # different seeds: different agents
    w = [(out / t["folder"] / POLICY_FILE).read_bytes() for t in trials]
    assert w[0] != w[1]
    # rerun: nothing to train, no Ray call, the record of the run that made them kept
    before = [(out / t["folder"] / CONFIG_FILE).stat().st_mtime_ns for t in trials]
    rec2 = run_trials(trials, out, runs, retries=0)
    assert [(out / t["folder"] / CONFIG_FILE).stat().st_mtime_ns for t in trials] == before
    assert all(rec2["trials"][t["folder"]]["status"] == "finished" for t in trials)
    # another trial aimed at a finished folder is refused, before anything runs
    other = plan(["sac"], [0], {"sac": 400}, eval_freq={"sac": 400})
    with pytest.raises(ValueError, match="holds another trial"):
        run_trials(other, out, runs, retries=0)


def test_failed_trial_is_recorded_and_rerun(tmp_path, ray_local):
    out, runs = tmp_path / "agents", tmp_path / "runs"
    bad = plan(["sac"], [0], {"sac": 100}, grid=[{"learning_rate": -1.0}], eval_freq={"sac": 100})
    bad[0]["hyperparams"]["no_such_argument"] = 1  # SB3's constructor raises TypeError
    rec = run_trials(bad, out, runs, retries=0)
    (entry,) = rec["trials"].values()
    assert entry["status"] == "failed" and "no_such_argument" in entry["error"]
    assert not (out / bad[0]["folder"]).exists()
    rec = run_trials(bad, out, runs, retries=0)  # not skipped: tried again
    assert next(iter(rec["trials"].values()))["status"] == "failed"


def test_plan_grid_and_settings():
    grid = _parse_grid(["learning_rate=1e-4,3e-4", "num_envs=1,4"])
    assert len(grid) == 4 and grid[0] == {"learning_rate": 1e-4, "num_envs": 1}
    trials = plan(["sac", "td3"], [0, 1, 2], {"sac": 10, "td3": 10}, grid=grid)
    assert len(trials) == 2 * 4 * 3
    assert len({t["folder"] for t in trials}) == len(trials)
    assert len({trial_key(t) for t in trials}) == len(trials)
    kw, k = split_setting({"net_arch": [128, 128], "num_envs": 32, "n_steps": 128}, "ppo")
    assert kw == {"n_steps": 128, "policy_kwargs": {"net_arch": [128, 128]}} and k == 32
    with pytest.raises(ValueError, match="--grid"):
        _parse_grid(["learning_rate"])
    with pytest.raises(ValueError, match="algo"):
        plan(["dqn"], [0], {"dqn": 10})
    assert set(SPACES) == set(HYPERPARAMS_V1)
    (sac,) = plan(["sac"], [0], {"sac": 10}, recipe_name="robust")
    assert sac["num_envs"] == 4  # SAC's one arm is four under a recipe with a perturbed quarter
    with pytest.raises(ValueError, match="num_envs must be >= 4"):
        plan(["sac"], [0], {"sac": 10}, grid=[{"num_envs": 1}], recipe_name="robust")
    from baselines.training.ray_search import _check_search

    with pytest.raises(ValueError, match=r"sac space samples num_envs \[1\]"):
        _check_search("sac", 1, 1, "optuna", "asha", min_envs=4)  # a robust SAC search
    _check_search("ppo", 1, 1, "optuna", "asha", min_envs=4)


def test_a_retried_trial_resumes_from_its_own_checkpoint(tmp_path):
    """A retry on the node of the first attempt continues its run (its own run folder, by trial
    key); a trial with other settings aimed at the same output folder starts afresh."""
    from baselines.training.ray_sweep import _train_trial
    from baselines.training.train import train

    runs = tmp_path / "runs"
    (trial,) = plan(["sac"], [0], {"sac": 300}, eval_freq={"sac": 150})
    first = runs / f"{trial['folder']}.{trial_key(trial)}"
    # the attempt that died after its checkpoint at 150 steps (evaluated at 100)
    train("sac", 150, 0, 1, first, 100, progress=False, env_id="RedundantPuma-v1")
    files = _train_trial(dict(trial), str(runs), "test")
    assert [h["timesteps"] for h in json.loads(files[HISTORY_FILE])] == [
        100,
        250,
    ]  # resumed (fresh: 150, 300)
    assert json.loads(files[CONFIG_FILE])["timesteps"] == 300
    (other,) = plan(["sac"], [0], {"sac": 200}, eval_freq={"sac": 100})
    files = _train_trial(dict(other), str(runs), "test")
    assert [h["timesteps"] for h in json.loads(files[HISTORY_FILE])] == [100, 200]  # its own, fresh


def test_a_ray_task_with_one_cpu_runs_serial_kernels(ray_local):
    """Ray gives a task of ``num_cpus=1`` ``OMP_NUM_THREADS=1``; the engine's thread cap reads it."""
    from redundant_env.engine.threads import thread_cap

    @ray_local.remote(num_cpus=1)
    def cap() -> int:
        return thread_cap()

    assert ray_local.get(cap.remote()) == 1


def test_the_leaderboard_scored_on_ray_is_the_same(tmp_path, ray_local):
    """``benchmark evaluate --address``: the jobs on Ray workers write the same table and result
    files as on one machine (a controller row of its own among them, a variant column too)."""
    from baselines.scoring import benchmark

    kw = {"rows": ["no-avoidance", "analytic-gradient", "damped-least-squares"], "figures": False}
    benchmark.evaluate(tmp_path / "here", progress=False, variants=["noise-q"], **kw)
    benchmark.evaluate(tmp_path / "ray", progress=False, variants=["noise-q"], address="local", **kw)
    files = sorted(p.relative_to(tmp_path / "here") for p in (tmp_path / "here").rglob("*.json"))
    assert len([f for f in files if f.parts[0] == "results"]) == 6
    for f in files:
        if not f.name.endswith(".run.json"):
            assert (tmp_path / "ray" / f).read_bytes() == (tmp_path / "here" / f).read_bytes(), f


def test_a_trial_of_the_jax_trainer_has_its_own_key_and_trains_on_ray(tmp_path, ray_local):
    """``--trainer jax``: a PPO trial of its own (another key than SB3's, an sb3 trial's key as
    before), gathered as any trial; other algorithms are refused before anything runs."""
    pytest.importorskip("jax")
    sb3 = plan(["ppo"], [0], {"ppo": 1024})[0]
    jax_trial = plan(["ppo"], [0], {"ppo": 2048}, eval_freq={"ppo": 1024}, trainer="jax")[0]
    assert "trainer" not in {k for k, v in sb3.items() if v != "sb3"} and jax_trial["trainer"] == "jax"
    assert trial_key(sb3) == trial_key({k: v for k, v in sb3.items() if k != "trainer"})  # old keys hold
    assert trial_key(jax_trial) != trial_key(sb3)
    with pytest.raises(ValueError, match="jax trainer"):
        plan(["td3"], [0], {"td3": 300}, trainer="jax")
    out = tmp_path / "agents"
    rec = run_trials([jax_trial], out, tmp_path / "runs", retries=0)
    assert rec["trials"]["ppo-seed0"]["status"] == "finished"
    cfg = json.loads((out / "ppo-seed0" / CONFIG_FILE).read_text())
    assert cfg["trainer"] == "jax" and cfg["timesteps"] == 2048 and cfg["trial"] == trial_key(jax_trial)
    load_policy(out / "ppo-seed0", out)
