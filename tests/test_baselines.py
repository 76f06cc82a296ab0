"""Baselines: policies, metrics and their aggregation, the evaluator and the committed results."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from baselines import evaluate as ev
from baselines.policies import (
    ANALYTIC_ALPHA,
    CONSTANT_DRIFT,
    DLS_LAMBDA_MAX,
    DLS_THRESHOLD,
    AnalyticGradientPolicy,
    CallablePolicy,
    DampedLeastSquaresPolicy,
    NoAvoidancePolicy,
    RandomPolicy,
    SB3Policy,
)
from baselines.scoring import leaderboard
from baselines.scoring.metrics import bootstrap_iqm, episode_metrics, iqm
from redundant_env.control.self_motion import gradient_self_motion
from redundant_env.envs.config import EnvConfig
from redundant_env.layout import METRICS
from redundant_env.robot.kinematics import kinematic_state

ROOT = Path(__file__).resolve().parent.parent


def _totals(rows):
    """Episode totals from per-call ``(n, tau, peak, e_abs, e_sq, e_max, h_min)`` (means in)."""
    m = np.zeros(METRICS.size)
    m[METRICS.h_min] = np.inf
    for n, tau, peak, e_abs, e_sq, e_max, h_min in rows:
        m[METRICS.abs_tau] += n * np.array(tau)
        m[METRICS.tau_cmd_peak] = np.maximum(m[METRICS.tau_cmd_peak], peak)
        m[METRICS.abs_e] += n * np.array(e_abs)
        m[METRICS.e_sq] += n * e_sq
        m[METRICS.e_max] = max(m[METRICS.e_max], e_max)
        m[METRICS.h_min] = min(m[METRICS.h_min], h_min)
        m[METRICS.saturated_steps] += 1
        m[METRICS.steps] += n
    return m


def test_episode_metrics_on_a_hand_made_record():
    totals = _totals(
        [
            (10, [10.0, 2.0, 0.5], [20.0, 5.0, 1.0], [1e-3, 2e-3], 4e-6, 3e-3, 0.05),
            (5, [40.0, 8.0, 2.0], [500.0, 9.0, 3.0], [4e-3, 8e-3], 1e-5, 6e-3, 0.02),
        ]
    )
    m = episode_metrics(totals, -48.0, 2, True, "torque", 0.015, h_max=0.2, policy_seconds=4e-6)
    assert m["return"] == -48.0
    # control-step weighted means: (10·10 + 5·40) / 15 = 20
    assert m["mean_abs_tau_1"] == pytest.approx(20.0)
    assert m["mean_abs_tau_2"] == pytest.approx(4.0)
    assert m["mean_abs_tau_3"] == pytest.approx(1.0)
    assert m["peak_abs_tau_cmd"] == 500.0
    assert m["mean_abs_ex_mm"] == pytest.approx(2.0)
    assert m["mean_abs_ez_mm"] == pytest.approx(4.0)
    assert m["rms_error_mm"] == pytest.approx(np.sqrt((10 * 4e-6 + 5 * 1e-5) / 15) * 1e3)
    assert m["max_error_mm"] == pytest.approx(6.0)
    assert m["min_h_m2"] == 0.02 and m["min_h_frac"] == pytest.approx(0.1)
    assert m["success"] == 0.0 and m["termination"] == "torque" and m["steps"] == 2
    assert m["policy_us"] == pytest.approx(2.0)
    assert m["duration"] == 0.015 and m["saturated_steps"] == 2
    with pytest.raises(ValueError):
        episode_metrics(totals, 0.0, 0, False, "", 0.0, 0.2)
    with pytest.raises(ValueError, match="no control step"):
        episode_metrics(np.zeros(METRICS.size), 0.0, 1, False, "", 0.0, 0.2)


def test_iqm_and_bootstrap_on_known_data():
    assert iqm(np.arange(1.0, 9.0)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert bootstrap_iqm([[2.0] * 10]) == (2.0, 2.0, 2.0)
    point, lo, hi = bootstrap_iqm([np.arange(40.0)])
    assert point == pytest.approx(19.5) and lo < point < hi
    assert 12.0 < lo and hi < 27.0
    # stratified: each stratum is constant, so every replicate pools the same values
    assert bootstrap_iqm([[0.0] * 5, [10.0] * 5]) == (5.0, 5.0, 5.0)
    with pytest.raises(ValueError):
        bootstrap_iqm([[np.nan, 1.0]])


def test_aggregate_resamples_runs_within_episodes():
    from baselines.scoring.metrics import aggregate

    # three runs, each scoring the same in every episode: the interval comes from the runs
    eps = [{"seed": e, "stratum": str(r), "return": float(r)} for r in range(3) for e in range(10)]
    point, lo, hi = aggregate(eps, keys=["return"])["return"]
    assert point == pytest.approx(1.0) and lo < 1.0 < hi
    # one run: its episodes are resampled
    one = [{"seed": e, "stratum": "0", "return": float(e)} for e in range(10)]
    point, lo, hi = aggregate(one, keys=["return"])["return"]
    assert lo < point < hi


def test_aggregate_does_not_hide_failures():
    """One episode in ten terminates near the singularity: the IQM of the return cannot see it
    (it drops the worst quarter), so success and the worst-case columns must."""
    from baselines.scoring.metrics import aggregate

    eps = [
        {"seed": e, "return": 390.0, "success": 1.0, "min_h_frac": 0.3, "peak_abs_tau_cmd": 50.0}
        for e in range(9)
    ]
    eps.append({"seed": 9, "return": -20.0, "success": 0.0, "min_h_frac": 0.0004, "peak_abs_tau_cmd": 1400.0})
    a = aggregate(eps, keys=["return", "success", "min_h_frac", "min_h_frac_worst", "peak_abs_tau_cmd"])
    assert a["return"][0] == 390.0 and a["min_h_frac"][0] == pytest.approx(0.3)  # the IQM is blind
    point, lo, hi = a["success"]
    assert point == 0.9 and lo == pytest.approx(0.5958, abs=1e-4) and hi == pytest.approx(0.9821, abs=1e-4)
    assert a["min_h_frac_worst"] == (0.0004, 0.0004, 0.0004)
    assert a["peak_abs_tau_cmd"] == (1400.0, 1400.0, 1400.0)
    all_ok = aggregate(eps[:9], keys=["success"])["success"]
    assert all_ok[0] == 1.0 and all_ok[1] < 0.75 and all_ok[2] == 1.0  # 9/9 is not certainty


def test_policies_batch_and_single_agree():
    obs = np.random.default_rng(0).normal(size=(5, 21)).astype(np.float32)
    for p in (NoAvoidancePolicy(), AnalyticGradientPolicy(), DampedLeastSquaresPolicy()):
        batch = p(obs)
        assert batch.shape == (5, 1) and batch.dtype == np.float32
        np.testing.assert_array_equal(np.stack([p(o) for o in obs]), batch)
    r = RandomPolicy()
    r.reset(3)
    a = r(obs)
    r.reset(3)
    np.testing.assert_array_equal(a, r(obs))
    assert np.all(np.abs(a) <= 1)


def test_analytic_policy_is_the_paper_self_motion():
    env = gym.make("RedundantPuma-v0").unwrapped
    obs, _ = env.reset(seed=0)
    q, qd = env.state
    s = float(gradient_self_motion(kinematic_state(q, qd), ANALYTIC_ALPHA))
    assert AnalyticGradientPolicy()(obs)[0] == pytest.approx(np.clip(s / 8.0, -1, 1), rel=1e-5)
    with pytest.raises(ValueError, match="alpha"):
        AnalyticGradientPolicy(-1.0)


def test_sb3_adapter():
    class Fake:
        def predict(self, obs, deterministic=True):
            assert deterministic
            return np.full((len(obs), 1), 0.5), None

    p = SB3Policy(Fake(), "fake")
    assert p(np.zeros(21, np.float32)).tolist() == [0.5]


def test_parameters_come_from_the_committed_sweep():
    best = json.loads((ROOT / "leaderboards" / "sweeps.json").read_text())["best"]
    assert ANALYTIC_ALPHA == best["alpha"]
    assert (DLS_LAMBDA_MAX, DLS_THRESHOLD) == (best["lambda_max"], best["threshold"])
    assert CONSTANT_DRIFT == best["constant"]
    cfg = EnvConfig()
    assert (cfg.dls_lambda_max, cfg.dls_threshold) == (DLS_LAMBDA_MAX, DLS_THRESHOLD)


def test_evaluator_smoke_with_failing_policies(tmp_path):
    def boom(obs):
        raise RuntimeError("broken policy")

    entries = [
        ev.Entry.single(NoAvoidancePolicy()),
        ev.Entry.single(AnalyticGradientPolicy()),
        ev.Entry.single(CallablePolicy(boom, "raises")),
        ev.Entry.single(CallablePolicy(lambda o: np.full((len(o), 1), np.nan), "nan")),
    ]
    res = ev.evaluate(
        entries,
        episodes=2,
        out=tmp_path,
        progress=False,
        command="test",
        env_kwargs={"max_episode_steps": 20},
    )
    pol = res["policies"]
    assert pol["raises"]["status"] == "failed" and "broken policy" in pol["raises"]["reason"]
    assert pol["nan"]["status"] == "failed" and "finite" in pol["nan"]["reason"]
    assert pol["analytic-gradient"]["status"] == "ok" and len(pol["analytic-gradient"]["episodes"]) == 2
    md = (tmp_path / "RedundantPuma-v0.md").read_text()
    assert "| 1 | analytic-gradient |" in md and "failed: RuntimeError: broken policy" in md
    data = json.loads((tmp_path / "RedundantPuma-v0.json").read_text())
    assert data["episodes"] == 2 and data["policies"]["no-avoidance"]["episodes"][0]["steps"] == 20
    for name in ("no-avoidance", "analytic-gradient", "comparison"):
        assert (tmp_path / "figures" / "default" / f"{name}.png").stat().st_size > 10_000
    assert not [p for p in tmp_path.rglob("*") if p.name.startswith(".")]  # no temporary files left
    # what depends on the machine is in the run's record only (git ignores it)
    text = (tmp_path / "RedundantPuma-v0.json").read_text() + md
    for word in ('"git_commit"', '"created"', '"versions"', "policy_us", "policy time per call (µs)"):
        assert word not in text, word
    run = json.loads((tmp_path / "RedundantPuma-v0.run.json").read_text())
    assert {"git_commit", "created", "versions", "wall_seconds"} <= set(run)
    assert set(run["policy_us"]) == {"no-avoidance", "analytic-gradient"}
    png = (tmp_path / "figures" / "default" / "comparison.png").read_bytes()
    assert b"Software" not in png and b"atplotlib" not in png  # no version-dependent tag


def test_a_crash_while_writing_keeps_the_old_leaderboard(tmp_path, monkeypatch):
    (tmp_path / "RedundantPuma-v0.md").write_text("old table\n")
    res = ev.evaluate(
        [ev.Entry.single(NoAvoidancePolicy())],
        episodes=1,
        out=None,
        figures=False,
        progress=False,
        env_kwargs={"max_episode_steps": 5},
    )

    def crash(results):
        raise OSError("disk full")

    monkeypatch.setattr(leaderboard, "render_markdown", crash)
    with pytest.raises(OSError):
        ev.write_leaderboard(res, tmp_path)
    assert (tmp_path / "RedundantPuma-v0.md").read_text() == "old table\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["RedundantPuma-v0.md"]  # no new .json beside it


def _small_results(episodes=1):
    return ev.evaluate(
        [ev.Entry.single(NoAvoidancePolicy())],
        episodes=episodes,
        out=None,
        figures=False,
        progress=False,
        env_kwargs={"max_episode_steps": 5},
    )


def test_a_crash_between_the_md_and_json_renames_is_completed(tmp_path, monkeypatch):
    """Fault injection between the two renames: the pair on disk is mixed for a moment, and the
    next reader (or writer) completes the commit, so it is read as the new pair."""
    from redundant_env import files as _io

    old, new = _small_results(1), _small_results(2)  # the tables differ in their header
    monkeypatch.chdir(tmp_path.parent)
    ev.write_leaderboard(old, Path(tmp_path.name))  # a relative folder, as the CLI's default

    def crash(event, target):
        if event == "renamed":
            raise KeyboardInterrupt("killed between the renames")

    monkeypatch.setattr(_io, "FAULT_HOOK", [crash])
    with pytest.raises(KeyboardInterrupt):
        ev.write_leaderboard(new, tmp_path)
    monkeypatch.setattr(_io, "FAULT_HOOK", [])
    js, md = tmp_path / "RedundantPuma-v0.json", tmp_path / "RedundantPuma-v0.md"
    assert json.loads(js.read_text())["episodes"] == 2  # the .json is new ...
    assert md.read_text() == ev.render_markdown(old) != ev.render_markdown(new)  # ... the .md old
    got = ev.read_leaderboard(js)
    assert got["episodes"] == 2 and md.read_text() == ev.render_markdown(got)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["RedundantPuma-v0.json", "RedundantPuma-v0.md"]


def test_evaluator_under_another_controller_names_it_and_skips_the_dls_row(tmp_path):
    from baselines.policies import DampedLeastSquaresPolicy

    entries = [ev.Entry.single(AnalyticGradientPolicy()), ev.Entry.single(DampedLeastSquaresPolicy())]
    res = ev.evaluate(
        entries, episodes=1, task="random-mismatch", out=tmp_path, figures=False, progress=False,
        command="test", env_kwargs={"max_episode_steps": 30}, controller="adaptive",
    )  # fmt: skip
    assert res["controller"] == "adaptive" and res["env_kwargs"]["controller"] == "adaptive"
    dls = res["policies"]["damped-least-squares"]
    assert dls["status"] == "failed" and "its own controller" in dls["reason"]
    md = (tmp_path / "RedundantPuma-v0-random-mismatch-adaptive.md").read_text()
    assert "controller `adaptive`" in md and "Slotine" in md
    with pytest.raises(ValueError, match="controller"):
        ev.evaluate(entries, episodes=1, out=None, progress=False, controller="no-such-law")


def test_committed_mismatch_leaderboards_rank_as_the_nominal_one_under_adaptive_control():
    """Under computed torque the mismatch table is upside down (no-avoidance first, every row
    ~1.4 mm); under the adaptive law it ranks as the nominal plants' table does and tracks to
    below 0.1 mm with the paper's analytic gradient."""

    def order(name):
        pol = json.loads((ROOT / "leaderboards" / name).read_text())["policies"]
        ok = {n: r for n, r in pol.items() if r["status"] == "ok" and n != "damped-least-squares"}
        return sorted(ok, key=lambda n: -ok[n]["aggregate"]["return"][0]), ok

    pinv, _ = order("RedundantPuma-v0-random-mismatch.json")
    nominal, _ = order("RedundantPuma-v0-random.json")
    adaptive, ada = order("RedundantPuma-v0-random-mismatch-adaptive.json")
    assert pinv[0] == "no-avoidance" and adaptive.index("no-avoidance") > 2
    assert adaptive[-2:] == nominal[-2:] == ["no-avoidance", "random"]
    assert set(adaptive[:2]) == set(nominal[:2])  # the top two tie on both (v0's constant-drift tie)
    assert adaptive[2:] == nominal[2:]
    assert ada["analytic-gradient"]["aggregate"]["rms_error_mm"][0] < 0.1


def test_cli_rejects_unknown_policy(capsys):
    with pytest.raises(SystemExit):
        ev.main(["--env", "v0", "--policies", "telepathy", "--no-progress"])
    with pytest.raises(SystemExit):  # the variants are v1's robustness columns
        ev.main(["--env", "v0", "--variants", "all", "--no-progress"])


def test_committed_leaderboard_shows_the_paper_contrast():
    data = json.loads((ROOT / "leaderboards" / "RedundantPuma-v0.json").read_text())
    pol = data["policies"]
    assert {"no-avoidance", "analytic-gradient", "damped-least-squares", "random"} <= set(pol)
    assert data["episodes"] >= 10
    none, grad = pol["no-avoidance"]["aggregate"], pol["analytic-gradient"]["aggregate"]
    assert none["min_h_frac"][0] < 0.02 and none["success"][0] == 0.0
    assert none["peak_abs_tau_cmd"][0] > 5 * 186.4 * 0.99  # the termination bound
    assert grad["min_h_frac"][0] > 0.25 and grad["rms_error_mm"][0] < 1.0 and grad["success"][0] == 1.0
    assert grad["return"][0] > pol["random"]["aggregate"]["return"][0]


def test_readme_tables_match_the_leaderboards(tmp_path):
    """The README and the documentation's pages embed the generated tables verbatim
    (``python -m baselines.scoring.readme_tables``)."""
    from baselines.scoring.readme_tables import pages, update

    counts = {}
    for page in pages(ROOT):
        copy = tmp_path / page.relative_to(ROOT)
        copy.parent.mkdir(parents=True, exist_ok=True)
        copy.write_text(page.read_text())
        counts[copy.relative_to(tmp_path).as_posix()] = update(copy, ROOT / "leaderboards")
        assert copy.read_text() == page.read_text(), page
    assert counts["README.md"] == 2 and counts["docs/benchmark.md"] == 14
    assert sum(counts.values()) == 30


_KILL = """
import os, sys
from pathlib import Path
from redundant_env import files as _io

root, when = Path(sys.argv[1]), sys.argv[2]

def kill(event, target):
    if event == when:
        os._exit(137)  # as SIGKILL: no cleanup, no finally

_io.FAULT_HOOK.append(kill)
_io.atomic_write_group(root, "board", {"board.json": "new json", "board.md": "new md"})
"""


@pytest.mark.parametrize("when,expect", [("written", "old"), ("renamed", "new")])
def test_a_kill_leaves_the_old_pair_or_a_pair_that_recovers_as_new(tmp_path, when, expect):
    """A process killed (no cleanup) while writing a group: before its commit record exists,
    the old pair stands and the temporary files are swept; after, recovery completes it."""
    import subprocess
    import sys

    from redundant_env import files as _io

    (tmp_path / "board.json").write_text("old json")
    (tmp_path / "board.md").write_text("old md")
    r = subprocess.run([sys.executable, "-c", _KILL, str(tmp_path), when], cwd=ROOT, timeout=60)
    assert r.returncode == 137
    left = sorted(p.name for p in tmp_path.iterdir())
    assert len(left) > 2  # the kill left temporary files (and, after the commit, its record)
    assert _io.read_consistent(tmp_path / "board.md") == f"{expect} md"
    assert (tmp_path / "board.json").read_text() == f"{expect} json"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["board.json", "board.md"]


def test_recovery_leaves_a_live_writers_temporary_files(tmp_path):
    import subprocess
    import sys

    from redundant_env import files as _io

    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        mine = tmp_path / f".board.md.{sleeper.pid}-abc123.tmp"
        mine.write_text("being written")
        dead = tmp_path / ".board.md.999999999-abc123.tmp"
        dead.write_text("left by a kill")
        _io.recover(tmp_path)
        assert mine.exists() and not dead.exists()
    finally:
        sleeper.kill()
        sleeper.wait()
