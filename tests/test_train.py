"""SB3 training through the entry point: smoke run, ship, safe load, evaluate, resume and its faults."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from baselines import agents as ag
from baselines.policies import SB3Policy
from baselines.scoring.rows import run_episodes
from baselines.training import train as tr

ARGS = ["--algo", "sac", "--seed", "3", "--eval-freq", "200", "--no-progress"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    tr.main(
        [
            *ARGS,
            "--timesteps",
            "400",
            "--checkpoint-freq",
            "200",
            "--run-dir",
            str(d),
            "--ship",
            str(d / "agents"),
        ]
    )
    return d


def _copy(run, tmp_path):
    d = tmp_path / "run"
    shutil.copytree(run, d)
    return d


def _resume(d, *extra):
    return tr.main(
        [*ARGS, "--timesteps", "600", "--checkpoint-freq", "200", "--run-dir", str(d), "--resume", *extra]
    )


def test_smoke_train_ship_load_evaluate(run):
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["algo"] == "sac" and cfg["seed"] == 3 and cfg["timesteps"] == 400 and cfg["env_seeds"] == [3]
    assert "versions" in cfg and cfg["hyperparams"]["policy_kwargs"]["net_arch"] == [64, 64]
    assert cfg["policy"]["class"] == "SACPolicy" and cfg["policy"]["kwargs"]["activation_fn"] == "ReLU"
    hist = json.loads((run / "history.json").read_text())
    assert [h["timesteps"] for h in hist] == [200, 400]
    shipped = run / "agents" / "sac-seed3"
    assert {p.name for p in shipped.iterdir()} == {"policy.safetensors", "config.json", "history.json"}
    policy, cfg2 = ag.load_policy(shipped, run / "agents")
    m = run_episodes(SB3Policy(policy, "sac"), [0], max_episode_steps=30)[0][0]
    assert m["steps"] == 30 and cfg2["seed"] == 3
    assert [s for s, _ in ag.discover(run / "agents")["sac"]] == ["3"]


def test_shipped_weights_act_exactly_as_the_sb3_model(run):
    """The safe format rebuilds the policy bit for bit: same deterministic actions as the zip."""
    from stable_baselines3 import SAC

    model = SAC.load(run / "best_model.zip", device="cpu")  # our own training artefact
    policy, _ = ag.load_policy(run / "agents" / "sac-seed3", run / "agents")
    env = gym.make("RedundantPuma-v0", task="random")
    obs = np.stack(
        [env.reset(seed=i)[0] for i in range(20)] + [env.observation_space.sample() for _ in range(20)]
    )
    a1, _ = model.predict(obs, deterministic=True)
    a2, _ = policy.predict(obs, deterministic=True)
    np.testing.assert_array_equal(a1, a2)


def test_resume_continues_from_the_last_checkpoint(run, tmp_path):
    d = _copy(run, tmp_path)
    assert _resume(d) == 0
    cfg = json.loads((d / "config.json").read_text())
    assert cfg["timesteps"] == 600
    assert [h["timesteps"] for h in json.loads((d / "history.json").read_text())] == [200, 400, 600]
    first = json.loads((run / "config.json").read_text())["wall_time_s"]
    assert cfg["wall_time_s"] > first  # the whole run, not only the resumed part


def test_a_short_run_can_be_resumed(tmp_path):
    """A run shorter than the checkpoint period still leaves a checkpoint at its end."""
    d = tmp_path / "short"
    tr.main([*ARGS, "--timesteps", "300", "--run-dir", str(d)])  # checkpoint-freq 10 000
    assert tr.Checkpoints(d / "checkpoints").newest_first() == [300]
    assert tr.main([*ARGS, "--timesteps", "500", "--run-dir", str(d), "--resume"]) == 0
    assert json.loads((d / "config.json").read_text())["timesteps"] == 500


def test_resume_falls_back_from_a_truncated_checkpoint(run, tmp_path, capsys):
    d = _copy(run, tmp_path)
    ckpts = tr.Checkpoints(d / "checkpoints")
    assert ckpts.newest_first() == [400, 200]
    newest = ckpts.paths(400)[0]
    newest.write_bytes(newest.read_bytes()[:1000])  # a truncated zip
    assert _resume(d) == 0
    out = capsys.readouterr().out
    assert "ckpt_400_steps.zip is unreadable" in out and "resuming from ckpt_200_steps.zip" in out
    best = json.loads((d / "best.json").read_text())  # the best model belongs to the kept timeline
    hist = {h["timesteps"]: h["return"] for h in json.loads((d / "history.json").read_text())}
    assert hist[best["timesteps"]] == best["return"]
    cfg = json.loads((d / "config.json").read_text())
    assert cfg["timesteps"] == 600
    assert [h["timesteps"] for h in json.loads((d / "history.json").read_text())] == [200, 400, 600]


def test_resume_refuses_a_missing_replay_buffer_unless_accepted(run, tmp_path, capsys):
    d = _copy(run, tmp_path)
    tr.Checkpoints(d / "checkpoints").paths(400)[1].unlink()
    assert _resume(d) == 2
    err = capsys.readouterr().err
    assert "replay buffer" in err and "--allow-empty-buffer" in err
    assert json.loads((d / "config.json").read_text())["timesteps"] == 400  # nothing happened
    assert _resume(d, "--allow-empty-buffer") == 0
    assert "EMPTY replay buffer" in capsys.readouterr().out
    assert json.loads((d / "config.json").read_text())["timesteps"] == 600


def test_resume_without_checkpoint_fails(tmp_path):
    with pytest.raises(FileNotFoundError, match="checkpoint"):
        tr.train("sac", 100, run_dir=tmp_path, resume=True, progress=False)


def test_loading_refuses_foreign_paths_and_links(run, tmp_path):
    shipped = run / "agents" / "sac-seed3"
    with pytest.raises(ValueError, match="not a folder directly under"):
        ag.load_policy(shipped)  # not under leaderboards/agents
    agents = tmp_path / "agents"
    agents.mkdir()
    (agents / "sac-seed9").symlink_to(shipped, target_is_directory=True)
    with pytest.raises(ValueError, match="symbolic link"):
        ag.load_policy(agents / "sac-seed9", agents)
    with pytest.raises(ValueError, match="not a folder directly under"):
        ag.load_policy(agents / ".." / "run" / "agents" / "sac-seed3", agents)


def test_bad_arguments():
    with pytest.raises(ValueError, match="algo"):
        tr.train("dqn", 10, progress=False)
    with pytest.raises(SystemExit):
        tr.main(["--timesteps", "0"])


def test_a_run_shorter_than_the_evaluation_period_is_still_evaluated(tmp_path, capsys):
    """``--timesteps`` below the default ``eval_freq`` (2000): one evaluation at the end, a best
    model that was evaluated, and TensorBoard scalars written (not an empty event file)."""
    d = tmp_path / "short"
    tr.main(["--algo", "sac", "--seed", "3", "--timesteps", "300", "--run-dir", str(d), "--no-progress"])
    err = capsys.readouterr().err
    assert "evaluating once, at the end" in err and "no gradient step will run" in err
    assert [h["timesteps"] for h in json.loads((d / "history.json").read_text())] == [300]
    assert json.loads((d / "best.json").read_text())["return"] is not None
    (events,) = (d / "tb").rglob("events.out.tfevents.*")
    assert events.stat().st_size > 200


def test_an_agent_trains_on_v2_with_v1s_recipe_on_v2s_train_tasks(tmp_path):
    """``--env RedundantPuma-v2``: v1's settings, v2's train split and its own evaluation tasks
    (the observation of 42 fields, real sensing)."""
    from baselines.training.settings import HYPERPARAMS_V1, V2_EVAL_SEEDS
    from redundant_env.tasks.suite_v2 import SPLITS

    d = tmp_path / "v2"
    tr.main([
        "--env", "RedundantPuma-v2", "--algo", "ppo", "--seed", "1", "--timesteps", "256", "--num-envs", "2",
        "--eval-freq", "256", "--run-dir", str(d), "--no-progress",
    ])  # fmt: skip
    cfg = json.loads((d / "config.json").read_text())
    assert cfg["env_id"] == "RedundantPuma-v2" and cfg["hyperparams"] == HYPERPARAMS_V1["ppo"]
    lo, hi = SPLITS["train"]
    assert all(lo <= s < hi for s in V2_EVAL_SEEDS) and len(V2_EVAL_SEEDS) == 16
    (h,) = json.loads((d / "history.json").read_text())
    assert h["timesteps"] == 256 and np.isfinite(h["return"])


def test_shipped_v1_settings_are_the_committed_searches_best():
    import json

    from baselines.training.ray_sweep import SEARCHES, SPACES, tuned
    from baselines.training.settings import HYPERPARAMS_V1, V1_NUM_ENVS

    searched = sorted(p.stem for p in SEARCHES.glob("*.json"))
    assert "ppo" in searched
    for algo in searched:
        record = json.loads((SEARCHES / f"{algo}.json").read_text())
        assert record["split"] == "train" and record["best"] is not None
        assert record["space"] == {k: list(v) for k, v in SPACES[algo].items()}, f"{algo}: another space"
        hyper, num_envs = tuned(record)
        assert HYPERPARAMS_V1[algo] == hyper, f"{algo}: HYPERPARAMS_V1 is not the search's best"
        assert V1_NUM_ENVS[algo] == num_envs


def test_rerunning_the_agents_sweep_retrains_nothing_until_the_settings_change(monkeypatch):
    """The committed v1 agents are the trials of ``python -m baselines.training.ray_sweep run``: a rerun
    finds every one finished; with other shipped settings each folder is another trial."""
    import pytest

    from baselines.training import settings as train_mod
    from baselines.training.ray_sweep import V1_AGENTS, _finished, plan
    from baselines.training.settings import V1_TIMESTEPS

    trials = plan(["ppo", "sac", "td3"], [0, 1, 2, 3, 4], V1_TIMESTEPS)
    assert all(_finished(V1_AGENTS, t) for t in trials)
    monkeypatch.setitem(train_mod.HYPERPARAMS_V1, "sac", {**train_mod.HYPERPARAMS_V1["sac"], "gamma": 0.99})
    (sac0,) = plan(["sac"], [0], V1_TIMESTEPS)
    with pytest.raises(ValueError, match="holds another trial"):
        _finished(V1_AGENTS, sac0)


def test_checkpoints_keep_the_newest_two_and_clean_what_a_kill_left(tmp_path, capsys):
    """Each save prunes all but the newest two complete checkpoints (the newest, and the one
    resume falls back on); opening the folder removes a killed writer's temporary files."""
    import subprocess
    import sys

    class Model:
        replay_buffer = object()

        def __init__(self, steps):
            self.num_timesteps = steps

        def save(self, path):
            Path(path).write_bytes(b"zip")

        def save_replay_buffer(self, path):
            Path(path).write_bytes(b"buffer" * 1000)

    folder = tmp_path / "checkpoints"
    ckpts = tr.Checkpoints(folder)
    for steps in (100, 200, 300, 400):
        ckpts.save(Model(steps), 1.0)
    assert ckpts.newest_first() == [400, 300]
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        n for s in (300, 400) for n in (f"ckpt_{s}_steps.zip", f"ckpt_replay_buffer_{s}_steps.pkl",
                                        f"ckpt_{s}_steps.json")
    )  # fmt: skip
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True).stdout.strip()  # fmt: skip
    stale = folder / f".ckpt_replay_buffer_500_steps.pkl.{dead}-abc123.tmp"
    stale.write_bytes(b"x" * 1000)
    live = folder / f".ckpt_500_steps.zip.{os.getpid()}-def456.tmp"
    live.write_bytes(b"x")
    tr.Checkpoints(folder)
    assert not stale.exists() and live.exists()  # a live writer's file is left alone
    assert "stale temporary file" in capsys.readouterr().err
    with pytest.raises(ValueError, match="keep"):
        tr.Checkpoints(folder, keep=0)
    with pytest.raises(SystemExit):
        tr.main(["--help"])
    assert "the 2 newest are kept" in " ".join(capsys.readouterr().out.split())
