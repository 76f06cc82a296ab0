"""The v1 benchmark: settings from the train-split sweep, row statistics."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from baselines.policies import ConstantPolicy, MultiCriterionPolicy, NoAvoidancePolicy
from baselines.scoring.benchmark import GRIDS, SETTINGS, TEST_SETS, V1_ID, rollout, summarize_row
from redundant_env.tasks.suite import SPLITS

ROOT = Path(__file__).resolve().parents[1]


def test_settings_are_the_best_of_the_committed_train_sweep():
    sweep = json.loads((ROOT / "leaderboards" / f"{V1_ID}-sweep.json").read_text())
    assert sweep["split"] == "train"
    lo, hi = SPLITS["train"]
    assert lo <= sweep["task_seeds"][0] <= sweep["task_seeds"][1] < hi
    for name, kw in SETTINGS.items():
        assert sweep["rows"][name]["best"] == kw, name
        assert kw in GRIDS[name]


def test_test_sets_are_disjoint_and_in_the_test_split():
    a, b = set(TEST_SETS["A"]), set(TEST_SETS["B"])
    lo, hi = SPLITS["test"]
    assert not a & b and all(lo <= s < hi for s in a | b) and len(a) >= 30 and len(b) >= 30


def test_rollout_and_row_statistics():
    seeds = list(range(SPLITS["train"][0], SPLITS["train"][0] + 4))
    good = rollout(MultiCriterionPolicy(150.0, 1.0), seeds, split="train")
    bad = rollout(NoAvoidancePolicy(), seeds, split="train")
    assert all(e["success"] and e["steps"] == 1200 for e in good)
    assert all(e["terminated"] for e in bad)
    row = summarize_row(good, bad)
    assert row["prob_improvement"] == 1.0 and row["success"] == 1.0
    assert row["return_ci"][0] <= row["return_iqm"] <= row["return_ci"][1]
    assert summarize_row(bad, bad)["prob_improvement"] == pytest.approx(0.5)


def test_multi_criterion_with_k_zero_is_the_analytic_gradient():
    from baselines.policies import AnalyticGradientPolicy
    from redundant_env.layout import OBS_V1

    obs = np.random.default_rng(0).uniform(-1, 1, (16, OBS_V1.size)).astype(np.float32)
    np.testing.assert_allclose(
        MultiCriterionPolicy(75.0, 0.0).act(obs), AnalyticGradientPolicy(75.0).act(obs), rtol=1e-6
    )
    with pytest.raises(ValueError, match="v1 observation"):
        MultiCriterionPolicy().act(obs[:, :21])
    with pytest.raises(ValueError, match="k"):
        MultiCriterionPolicy(k=-1.0)
    assert ConstantPolicy(0.03).act(obs).shape == (16, 1)


def test_other_controllers_have_no_dls_row_and_keep_its_own_under_pinv():
    from baselines.scoring.benchmark import classical_rows

    assert "damped-least-squares" in {p.name for p in classical_rows()}
    assert "damped-least-squares" not in {p.name for p in classical_rows("adaptive")}
    dls = next(p for p in classical_rows() if p.name == "damped-least-squares")
    seeds = [SPLITS["train"][0], SPLITS["train"][0] + 1]
    # its action is 0: only its own controller (DLS) tells it from no-avoidance
    a, b = rollout(dls, seeds, split="train"), rollout(NoAvoidancePolicy(), seeds, split="train")
    assert [e["return"] for e in a] != [e["return"] for e in b]


def test_committed_perturbed_table_under_adaptive_control_ranks_as_the_nominal_one():
    def ranked(name):
        data = json.loads((ROOT / "leaderboards" / name).read_text())
        # the classical and ANFIS feedback rows (the agents, trained on nominal plants, are not
        # the claim; the privileged rows are ranked apart; the rows with a law of their own do
        # not run under the adaptive law)
        rows = {
            n: r
            for n, r in data["rows"].items()
            if n not in ("damped-least-squares", "j-parse")
            and n not in data.get("agents", {})
            and r.get("information", "feedback") == "feedback"
        }
        return sorted(rows, key=lambda n: -rows[n]["return_iqm"]), rows

    nominal, _ = ranked(f"{V1_ID}.json")
    pinv, _ = ranked(f"{V1_ID}-perturbed.json")
    adaptive, rows = ranked(f"{V1_ID}-perturbed-adaptive.json")
    assert pinv[0] == "no-avoidance"  # the problem: tracking error decides the perturbed table
    assert adaptive == nominal and "manipulability-qp" in nominal
    assert rows["analytic-gradient"]["rms_error_mm"] < 0.1


def test_v1_agent_rows_and_curves(tmp_path):
    """An agent trained on v1 (train split) and shipped: its folder becomes a leaderboard row
    with its seeds as strata, and its history a learning curve."""
    from baselines.scoring.benchmark import agent_rows, rollout_agents, summarize_row
    from baselines.scoring.curves import plot_v1_learning_curves, v1_learning_curves
    from baselines.training.train import ship, train

    agents = tmp_path / "v1"
    for seed in (0, 1):
        cfg = train("td3", 200, seed, 1, tmp_path / f"run{seed}", eval_freq=100, progress=False,
                    env_id="RedundantPuma-v1")  # fmt: skip
        assert cfg["split"] == "train" and cfg["eval_task_seeds"][:2] == [0, 1]
        ship(tmp_path / f"run{seed}", agents)
    rows = agent_rows(agents)
    assert list(rows) == ["td3"] and [s for s, _ in rows["td3"]] == [0, 1]
    eps = rollout_agents(rows["td3"], [1000000, 1000001])
    assert [(e["train_seed"], e["task_seed"]) for e in eps] == [
        (0, 1000000),
        (0, 1000001),
        (1, 1000000),
        (1, 1000001),
    ]
    row = summarize_row(eps, eps)
    assert row["episodes"] == 4 and row["prob_improvement"] == 0.5
    data = v1_learning_curves(agents)
    (pts,) = [c["points"] for c in data["curves"].values()]
    assert [p["timesteps"] for p in pts] == [100, 200] and len(pts[0]["seeds"]) == 2
    assert pts[0]["ci"][0] <= pts[0]["iqm"] <= pts[0]["ci"][1]
    assert set(data["lines"]) >= {"analytic-gradient", "multi-criterion"}
    plot_v1_learning_curves(data, "test")


def test_committed_v1_leaderboard_best_agent_beats_the_paper_method():
    """The claim of the README: the best agent row lies above analytic-gradient on the test split
    with disjoint 95 % CIs, and both seed sets agree; every agent row has 5 seeds × 60 tasks."""
    data = json.loads((ROOT / "leaderboards" / f"{V1_ID}.json").read_text())
    agents = data["agents"]
    assert {"ppo", "sac", "td3", "ppo-robust"} <= set(agents) and all(len(s) >= 5 for s in agents.values())
    rows = data["rows"]
    for algo, seeds in agents.items():
        assert rows[algo]["episodes"] == 60 * len(seeds)
    best = max(agents, key=lambda a: rows[a]["return_iqm"])
    assert rows[best]["return_ci"][0] > rows["analytic-gradient"]["return_ci"][1]
    assert rows[best]["prob_improvement"] > 0.5
    for s in data["sets"].values():
        assert s["rows"][best]["return_iqm"] > s["rows"]["analytic-gradient"]["return_iqm"]
    # the README's claims, with the CIs that resample seeds and tasks
    claims = {(c["row"], c["against"]): c for c in data["claims"]}
    assert claims[("ppo", "analytic-gradient")]["iqm_diff_ci"][0] > 0.0  # above the paper's method
    lo, hi = claims[("ppo", "multi-criterion")]["iqm_diff_ci"]
    assert lo < 0.0 < hi  # not shown above the multi-criterion law
    plo, phi = claims[("ppo", "multi-criterion")]["prob_improvement_ci"]
    assert plo < 0.5 < phi
    assert claims[("sac", "multi-criterion")]["iqm_diff_ci"][1] < 0.0
    assert sorted(rows["ppo"]["seed_iqms"]) == [str(s) for s in agents["ppo"]]


def test_committed_v1_robust_agents_keep_their_lead_under_noise():
    """The README's claims of the robust agents: under encoder-level velocity noise PPO's robust
    row keeps its nominal return (within 10 of it, where v1's PPO lost more than 400) and its
    worst seed stays above the analytic gradient's CI, nominal and under noise."""
    data = json.loads((ROOT / "leaderboards" / f"{V1_ID}.json").read_text())
    nominal, noisy = data["rows"], data["variants"]["noise-qd"]["rows"]
    ag = "analytic-gradient"
    for rows in (nominal, noisy):
        assert min(rows["ppo-robust"]["seed_iqms"].values()) > rows[ag]["return_ci"][1]
    assert abs(nominal["ppo-robust"]["return_iqm"] - noisy["ppo-robust"]["return_iqm"]) < 10.0
    assert nominal["ppo"]["return_iqm"] - noisy["ppo"]["return_iqm"] > 400.0
    claims = {(c["row"], c["against"]): c for c in data["claims"]}
    assert claims[("ppo-robust", ag)]["iqm_diff_ci"][0] > 0.0


# ------------------------------------------------------------------ faults stay in their rows
def _planted(tmp_path: Path) -> Path:
    """A copy of the shipped v1 agents with one truncated and one NaN-weight agent."""
    import shutil

    from safetensors.torch import load_file, save_file

    agents = tmp_path / "agents"
    shutil.copytree(ROOT / "leaderboards" / "agents" / "v1", agents)
    w = agents / "ppo-seed2" / "policy.safetensors"
    w.write_bytes(w.read_bytes()[: w.stat().st_size // 2])
    w = agents / "sac-seed3" / "policy.safetensors"
    tensors = load_file(str(w))
    tensors["actor.mu.weight"][0, 0] = float("nan")
    save_file(tensors, str(w))
    return agents


def test_one_bad_agent_fails_only_its_row(tmp_path, monkeypatch):
    """A truncated agent and a NaN-weight agent fail their rows with the reason; a policy that
    raises mid-episode fails its row; a damaged v1 ANFIS too; every other row is written."""
    from baselines.policies import CallablePolicy
    from baselines.scoring import benchmark, v1_scoring

    def explode(obs):
        raise RuntimeError("boom")

    rows = v1_scoring.classical_rows
    monkeypatch.setattr(
        v1_scoring, "classical_rows", lambda c="pinv": [*rows(c)[:3], CallablePolicy(explode, "exploding")]
    )
    models = tmp_path / "models"
    models.mkdir()
    (models / "v1.json").write_text('{"format": "redundant-puma/anfis/v1", "n_inputs": 2')
    out = tmp_path / "out"
    rows_ = ["no-avoidance", "analytic-gradient", "exploding", "anfis-v1", "ppo", "sac"]
    res = benchmark.evaluate(
        out, agents=_planted(tmp_path), models=models, figures=False, progress=False, rows=rows_
    )
    assert set(res["failed"]) == {"exploding", "anfis-v1", "ppo", "sac"}
    assert "truncated" in res["failed"]["ppo"] and "ppo-seed2" in res["failed"]["ppo"]
    assert "non-finite" in res["failed"]["sac"] and "sac-seed3" in res["failed"]["sac"]
    assert "boom" in res["failed"]["exploding"] and "v1.json" in res["failed"]["anfis-v1"]
    written = json.loads((out / f"{V1_ID}.json").read_text())
    assert set(written["rows"]) == {"no-avoidance", "analytic-gradient"}
    assert set(written["failed"]) == set(res["failed"])
    md = (out / f"{V1_ID}.md").read_text()
    assert "Failed rows" in md and "`ppo`: ValueError" in md and "| analytic-gradient |" in md


def test_the_evaluator_cli_honours_or_refuses_each_flag_on_v1(tmp_path):
    from baselines import evaluate as ev

    out = tmp_path / "out"
    args = ["--out", str(out), "--no-progress", "--no-figures", "--variants", "none"]  # v1: the default
    assert ev.main([*args, "--policies", "constant-drift", "no-avoidance"]) == 0
    written = json.loads((out / f"{V1_ID}.json").read_text())
    assert set(written["rows"]) == {"constant-drift", "no-avoidance"}
    assert written["command"] == (
        "python -m baselines.scoring.benchmark evaluate --policies constant-drift no-avoidance --no-figures"
    )
    assert not (out / "figures").exists()
    for bad in (["--episodes", "3"], ["--task", "random"], ["--policies", "nonexistent"]):
        with pytest.raises(SystemExit):
            ev.main([*args, *bad])
    assert ev.main([*args, "--agents", str(tmp_path / "none"), "--policies", "no-avoidance"]) == 0


def _keys(obj) -> set[str]:
    if isinstance(obj, dict):
        return set(obj) | {k for v in obj.values() for k in _keys(v)}
    if isinstance(obj, list):
        return {k for v in obj for k in _keys(v)}
    return set()


#: What depends on the machine or the moment: never in a committed file.
MACHINE_KEYS = {"commit", "git_commit", "created", "versions", "wall_seconds", "classical_seconds",
                "policy_us", "policy_us_per_step"}  # fmt: skip


def test_a_written_table_holds_nothing_that_depends_on_the_machine(tmp_path):
    """The committed files are a pure function of the code and the seeds: no commit, date,
    versions or timings (those go to ``<stem>.run.json``, which git ignores)."""
    import re

    from baselines.scoring import benchmark

    benchmark.evaluate(tmp_path, rows=["constant-drift"], figures=False, progress=False)
    assert not _keys(json.loads((tmp_path / f"{V1_ID}.json").read_text())) & MACHINE_KEYS
    md = (tmp_path / f"{V1_ID}.md").read_text()
    assert not re.search(r"[0-9a-f]{40}|\d{4}-\d\d-\d\dT|\d+(\.\d+)? s\b", md)
    run = json.loads((tmp_path / f"{V1_ID}.run.json").read_text())
    assert {"git_commit", "created", "versions", "wall_seconds", "policy_us_per_step"} <= set(run)


def test_the_v1_evaluator_shows_progress_and_runs_torch_on_one_thread(tmp_path, capsys):
    """It ran 27 minutes silent on a busy machine, its torch models on every core."""
    import torch

    from baselines.scoring import benchmark

    torch.set_num_threads(2)
    benchmark.evaluate(tmp_path, rows=["constant-drift", "anfis-v1"], figures=False)
    err = capsys.readouterr().err
    assert "rows 2/2" in err and "episodes/s" in err and "s left" in err and "anfis-v1 done" in err
    assert torch.get_num_threads() == 1
    benchmark.evaluate(tmp_path, rows=["constant-drift"], figures=False, progress=False)
    assert capsys.readouterr().err == ""


def test_the_bootstrap_counts_the_training_seeds():
    """Two seeds 100 apart on every task: resampling whole runs puts the seeds' spread into the
    CI; one run's CI is the task bootstrap alone; known answers for ``compare``."""
    from baselines.scoring.stats import compare, iqm_interval, score_matrix

    tasks = np.linspace(0.0, 10.0, 30)
    two = np.stack([tasks + 950.0, tasks + 1050.0])
    point, lo, hi = iqm_interval(two)
    assert point == pytest.approx(1005.0, abs=1.0) and hi - lo > 80.0  # the seeds' spread counts
    _, lo1, hi1 = iqm_interval(two[:1])
    assert hi1 - lo1 < 10.0  # one run: only the tasks vary
    assert iqm_interval(np.full((3, 5), 2.0)) == (2.0, 2.0, 2.0)
    c = compare(two[:1] + 10.0, two[:1])
    assert c["iqm_diff"] == pytest.approx(10.0) and c["iqm_diff_ci"] == pytest.approx([10.0, 10.0])
    assert c["prob_improvement"] == 1.0 and c["prob_improvement_ci"] == [1.0, 1.0]
    same = compare(two, two)
    assert same["prob_improvement"] == pytest.approx(0.5) and same["iqm_diff"] == 0.0
    assert same["iqm_diff_ci"][0] < 0.0 < same["iqm_diff_ci"][1]
    eps = [{"task_seed": t, "train_seed": s, "return": float(t + s)} for s in (0, 1) for t in range(3)]
    assert score_matrix(eps).tolist() == [[0.0, 1.0, 2.0], [1.0, 2.0, 3.0]]
    with pytest.raises(ValueError, match="every run must play every task"):
        score_matrix(eps[:-1])


@pytest.mark.parametrize("variant", ["noise-qd"])  # where the agents fall
def test_the_committed_noisy_variants_rerun_to_the_same_values(variant):
    """The robustness columns: a classical row and one agent seed under a sensing-noise variant,
    rerun on task set A (as the table runs it: a torch net's batch of 30 rounds as it did), give
    the committed episodes."""
    from baselines.scoring.spec import V1_BENCHMARK
    from baselines.scoring.v1_scoring import SETTINGS, make_row, rollout, v1_rows

    data = json.loads((ROOT / "leaderboards" / f"{V1_ID}.json").read_text())
    committed = data["variants"][variant]["episodes"]
    kwargs = V1_BENCHMARK.variant(variant).env_kwargs
    seeds = list(V1_BENCHMARK.task_sets["A"])
    (seed0, ppo0), *_ = v1_rows()["ppo"]()
    mc = make_row("multi-criterion", SETTINGS["multi-criterion"])
    for name, policy, tag in (("multi-criterion", mc, None), ("ppo", ppo0, seed0)):
        want = [e for e in committed[name] if e.get("train_seed") == tag][: len(seeds)]
        got = rollout(policy, seeds, **kwargs)
        for w, g in zip(want, got, strict=True):
            assert w["task_seed"] == g["task_seed"]
            for k, v in g.items():
                assert w[k] == (pytest.approx(v, rel=1e-9) if isinstance(v, float) else v), (name, k)
