"""Trust and faults: no code runs from an agent folder, a bad artefact fails only its own row."""

from __future__ import annotations

import base64
import json
import os
import pickle
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from baselines import agents as ag
from baselines import evaluate as ev
from baselines.agents import format as ag_format

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "leaderboards" / "agents" / "sac-seed0"


class _Payload:
    """Unpickling this writes ``marker``: what an attacker's pickle would do, harmlessly."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').write('pwned')",))


def _malicious_zip(path: Path, marker: Path) -> None:
    """A real SB3 SAC zip whose ``data`` carries the payload where SB3 unpickles a space."""
    from stable_baselines3 import SAC

    model = SAC("MlpPolicy", gym.make("RedundantPuma-v0"), policy_kwargs={"net_arch": [8]}, device="cpu")
    model.save(path)
    with zipfile.ZipFile(path) as z:
        files = {n: z.read(n) for n in z.namelist()}
    data = json.loads(files["data"])
    data["observation_space"][":serialized:"] = base64.b64encode(pickle.dumps(_Payload(marker))).decode()
    files["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(path, "w") as z:
        for n, b in files.items():
            z.writestr(n, b)


@pytest.fixture(scope="module")
def malicious(tmp_path_factory):
    """An agents folder with one hostile agent: a pickle bomb in every file a loader might open."""
    root = tmp_path_factory.mktemp("hostile")
    marker = root / "marker"
    agents = root / "agents"
    d = agents / "sac-seed0"
    d.mkdir(parents=True)
    shutil.copyfile(SHIPPED / "config.json", d / "config.json")
    _malicious_zip(d / "model.zip", marker)
    (d / "policy.safetensors").write_bytes(pickle.dumps(_Payload(marker)))  # a pickle, not safetensors
    for name in ("replay_buffer.pkl", "policy.pth", "model.pkl"):
        (d / name).write_bytes(pickle.dumps(_Payload(marker)))
    return agents, marker


def test_the_payload_is_live(tmp_path):
    """Negative control: the SB3 zip loader does run the payload, so the tests below can fail."""
    from stable_baselines3 import SAC

    marker = tmp_path / "control"
    _malicious_zip(tmp_path / "m.zip", marker)
    try:
        SAC.load(tmp_path / "m.zip", device="cpu")
    except Exception:
        pass  # the payload returns None where a space belongs; it has run by then
    assert marker.read_text() == "pwned"
    pickle.loads(pickle.dumps(_Payload(tmp_path / "plain")))  # the files' plain pickles, likewise
    assert (tmp_path / "plain").read_text() == "pwned"


def _evaluate_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "baselines.evaluate", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_evaluator_never_runs_code_from_an_agent_folder(malicious, tmp_path):
    agents, marker = malicious
    r = _evaluate_cli("--help", "--agents", str(agents), cwd=tmp_path)
    assert r.returncode == 0 and "--agents" in r.stdout
    assert not marker.exists()
    out = tmp_path / "out"
    r = _evaluate_cli(
        "--env",
        "v0",
        "--agents",
        str(agents),
        "--episodes",
        "1",
        "--no-figures",
        "--no-progress",
        "--out",
        str(out),
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert not marker.exists()
    rows = json.loads((out / "RedundantPuma-v0.json").read_text())["policies"]
    assert rows["sac"]["status"] == "failed" and "safetensors" in rows["sac"]["reason"]
    assert all(
        rows[n]["status"] == "ok" for n in ("no-avoidance", "analytic-gradient", "anfis", "anfis-miso")
    )


def test_the_hostile_weights_are_refused_by_the_loader(malicious):
    agents, marker = malicious
    with pytest.raises(ValueError, match="safetensors"):
        ag.load_policy(agents / "sac-seed0", agents)
    assert not marker.exists()


@pytest.mark.parametrize(
    "mutate,match",
    [
        (lambda c: c.update(algo="evil"), "algo"),
        (lambda c: c.update(seed="0"), "seed"),
        (lambda c: c.update(env_id="os:system"), "env_id"),
        (lambda c: c.update(env_kwargs={"radius": 5.0}), "env_kwargs"),
        (lambda c: c.update(env_kwargs={"entry_point": "os:system"}), "env_kwargs"),
        (lambda c: c["policy"]["kwargs"].update(activation_fn="os.system"), "activation_fn"),
        (lambda c: c["policy"]["kwargs"].update(optimizer_class="Adam"), "optimizer_class"),
        (lambda c: c["policy"]["kwargs"].update(net_arch=[32, 32]), "do not match the network"),
        (lambda c: c["policy"].update({"class": "ActorCriticPolicy"}), "policy.class"),
    ],
)
def test_tampered_agent_configs_are_refused(tmp_path, mutate, match):
    agents = tmp_path / "agents"
    d = agents / "sac-seed0"
    shutil.copytree(SHIPPED, d)
    cfg = json.loads((d / "config.json").read_text())
    mutate(cfg)
    (d / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match=match):
        ag.load_policy(d, agents)


def test_agent_files_of_the_wrong_size_or_kind(tmp_path):
    agents = tmp_path / "agents"
    d = agents / "sac-seed0"
    shutil.copytree(SHIPPED, d)
    weights = (d / "policy.safetensors").read_bytes()
    (d / "policy.safetensors").write_bytes(weights[: len(weights) // 2])
    with pytest.raises(ValueError, match="safetensors"):
        ag.load_policy(d, agents)
    (d / "policy.safetensors").unlink()
    with pytest.raises(FileNotFoundError, match=r"policy\.safetensors"):
        ag.load_policy(d, agents)
    (d / "config.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ValueError, match=r"config\.json"):
        ag.read_json(d / "config.json")


def _entries(tmp_path, mutate_models=None):
    models = tmp_path / "models"
    shutil.copytree(ROOT / "anfis" / "models", models)
    if mutate_models:
        mutate_models(models)
    agents = tmp_path / "agents"
    shutil.copytree(SHIPPED, agents / "sac-seed0")
    return ev.available_entries(agents, models)


@pytest.mark.parametrize(
    "mutate,reason",
    [
        (
            lambda m: (m / "net2.json").write_text((m / "net2.json").read_text()[:200]),
            "net2.json: not valid JSON",
        ),
        (lambda m: (m / "net2.json").unlink(), "net2.json missing"),
    ],
    ids=["truncated", "missing"],
)
def test_a_corrupt_or_missing_artefact_fails_only_its_row(tmp_path, mutate, reason):
    entries = _entries(tmp_path, mutate)
    res = ev.evaluate(
        list(entries.values()),
        episodes=1,
        out=tmp_path / "out",
        figures=False,
        progress=False,
        env_kwargs={"max_episode_steps": 10},
    )
    rows = res["policies"]
    assert rows["anfis"]["status"] == "failed" and reason in rows["anfis"]["reason"]
    assert {n for n, r in rows.items() if r["status"] != "ok"} == {"anfis"}
    md = (tmp_path / "out" / "RedundantPuma-v0.md").read_text()
    assert "| — | anfis | failed: " in md and "| anfis-miso |" in md


def test_a_corrupt_net_does_not_stop_the_cli(tmp_path):
    models = tmp_path / "models"
    shutil.copytree(ROOT / "anfis" / "models", models)
    (models / "net2.json").write_text('{"format": ')
    out = tmp_path / "out"
    v0 = ["--env", "v0", "--policies", "no-avoidance", "--episodes", "1", "--no-figures"]
    for args in (["--help"], v0):
        r = _evaluate_cli(
            *args, "--anfis-models", str(models), "--no-progress", "--out", str(out), cwd=tmp_path
        )
        assert r.returncode == 0, r.stderr
    assert (
        json.loads((out / "RedundantPuma-v0.json").read_text())["policies"]["no-avoidance"]["status"] == "ok"
    )


def test_rows_load_only_when_asked_for(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(ag, "load_policy", lambda *a, **k: calls.append(a) or (_ for _ in ()).throw(OSError))
    entries = _entries(tmp_path)
    assert "sac" in entries and calls == []  # listing reads nothing
    ev.evaluate(
        [entries["no-avoidance"]], episodes=1, out=None, progress=False, env_kwargs={"max_episode_steps": 5}
    )
    assert calls == []


# ------------------------------------------------------------------ declared networks, weights
V1_SHIPPED = ROOT / "leaderboards" / "agents" / "v1"


@pytest.mark.parametrize(
    "mutate,match",
    [
        (lambda k: k.update(net_arch=[30000, 30000]), "net_arch"),  # about 18 GB if built
        (lambda k: k.update(n_critics=100000), "n_critics"),  # a minute and 2.3 GB if built
        (lambda k: k.update(net_arch=[-64, 64]), "net_arch"),
        (lambda k: k.update(net_arch={"pi": "x"}), "net_arch"),
        (lambda k: k.update(net_arch={"pi": [64, 64], "vf": [64]}), "net_arch"),  # SAC's second net is qf
        (lambda k: k.update(net_arch=[64] * 9), "net_arch"),
        (lambda k: k.update(use_sde=True), "use_sde"),
        (lambda k: k.update(log_std_init=1e300), "log_std_init"),
        (lambda k: k.update(dropout=0.5), "dropout"),
        (lambda k: k.update(features_extractor_kwargs={"features_dim": 10**9}), "features_extractor_kwargs"),
        (lambda k: k.update(net_arch=[64, 65]), "do not match the network"),  # fits the schema, not the file
        (lambda k: k.update(n_critics=3), "do not match the network"),
    ],
)
def test_a_declared_network_is_checked_before_anything_is_built(tmp_path, monkeypatch, mutate, match):
    import torch.nn

    built = []

    def no_layers(*args, **kwargs):
        built.append(args)
        raise AssertionError("a layer was built")

    monkeypatch.setattr(torch.nn.Linear, "__init__", no_layers)
    agents = tmp_path / "agents"
    d = agents / "sac-seed0"
    shutil.copytree(SHIPPED, d)
    cfg = json.loads((d / "config.json").read_text())
    mutate(cfg["policy"]["kwargs"])
    (d / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ValueError, match=match):
        ag.load_policy(d, agents)
    assert built == []


def _rewrite_weights(path: Path, edit) -> None:
    from safetensors.torch import load_file, save_file

    tensors = load_file(str(path))
    edit(tensors)
    save_file(tensors, str(path))


def test_non_finite_weights_are_refused_at_load(tmp_path):
    agents = tmp_path / "agents"
    d = agents / "ppo-seed0"
    shutil.copytree(V1_SHIPPED / "ppo-seed0", d)
    _rewrite_weights(d / "policy.safetensors", lambda t: t["action_net.weight"].__setitem__((0, 3), np.nan))
    with pytest.raises(ValueError, match=r"action_net\.weight.*non-finite"):
        ag.load_policy(d, agents)


def test_a_truncated_or_padded_weights_file_is_refused(tmp_path):
    agents = tmp_path / "agents"
    d = agents / "td3-seed0"
    shutil.copytree(V1_SHIPPED / "td3-seed0", d)
    w = d / "policy.safetensors"
    data = w.read_bytes()
    for damaged in (data[:-4], data + b"\0" * 8, data[:5]):
        w.write_bytes(damaged)
        with pytest.raises(ValueError, match=r"safetensors|truncated"):
            ag.load_policy(d, agents)


def test_a_folder_whose_name_and_config_disagree_is_refused(tmp_path):
    """``evil-seed0`` holding SAC weights was the row ``evil``; ``sac-seed7`` holding seed 0 too."""
    agents = tmp_path / "agents"
    for name in ("evil-seed0", "sac-seed7"):
        shutil.copytree(SHIPPED, agents / name)
        with pytest.raises(ValueError, match="folder's name"):
            ag.load_policy(agents / name, agents)


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
@pytest.mark.parametrize(
    "net_arch", [[64, 64], [7], [], {"pi": [5, 6], "qf": [4]}, {"pi": [3], "vf": [8, 2]}], ids=str
)
@pytest.mark.parametrize("n_critics", [1, 3])
def test_the_declared_shapes_are_those_sb3_builds(algo, net_arch, n_critics):
    from baselines.agents.shapes import check_settings, expected_shapes

    second = "vf" if algo == "ppo" else "qf"
    if isinstance(net_arch, dict) and second not in net_arch:
        return
    env = gym.make("RedundantPuma-v1")
    kwargs = {"net_arch": net_arch} | ({} if algo == "ppo" else {"n_critics": n_critics})
    check_settings(algo, kwargs)
    module, name = ag_format._POLICY_CLASSES[algo]
    policy = ag_format._import(module, name)(env.observation_space, env.action_space, lambda _: 0.0, **kwargs)
    built = {k: tuple(v.shape) for k, v in policy.state_dict().items()}
    assert built == expected_shapes(algo, kwargs, 24, 1)


def test_every_shipped_agent_declares_the_network_its_file_holds():
    from baselines.agents.shapes import expected_shapes, header_shapes

    for root, obs_dim in ((ROOT / "leaderboards" / "agents", 21), (V1_SHIPPED, 24)):
        for algo, runs in ag.discover(root).items():
            for _, folder in runs:
                cfg = json.loads((folder / "config.json").read_text())
                w = folder / "policy.safetensors"
                assert header_shapes(w, w.stat().st_size) == expected_shapes(
                    algo, cfg["policy"]["kwargs"], obs_dim, 1
                )


def test_import_zip_takes_the_env_from_the_model(tmp_path):
    """A v1 zip without a config beside it was tagged v0 (then ``agents check`` failed on 24 vs
    21 inputs); the env is the one whose observation space the model has, or ``--env``."""
    from stable_baselines3 import SAC

    zips = tmp_path / "zips"
    zips.mkdir()
    model = SAC("MlpPolicy", gym.make("RedundantPuma-v1"), policy_kwargs={"net_arch": [8]}, device="cpu")
    model.save(zips / "model.zip")
    agents = tmp_path / "agents"
    args = ["import-zip", str(zips / "model.zip"), "--out", str(agents), "--algo", "sac", "--seed", "4"]
    assert ag.main(args) == 0
    cfg = json.loads((agents / "sac-seed4" / "config.json").read_text())
    assert cfg["env_id"] == "RedundantPuma-v1"
    assert ag.main(["check", "--agents", str(agents)]) == 0
    with pytest.raises(ValueError, match="not those of RedundantPuma-v0"):
        ag.import_sb3_zip(zips / "model.zip", agents, "sac", 5, env_id="RedundantPuma-v0")
