"""The shipped rl-zoo3 files: generated from the one table of settings, and SB3's own trainer
runs them."""

from __future__ import annotations

import ast
import importlib.util
import os
import subprocess
import sys

import pytest
import yaml

from baselines.training.settings import HYPERPARAMS, SETTINGS_BY_ENV
from baselines.training.zoo import ENV_IDS, ZOO_DIR, budget, render_yaml


@pytest.mark.parametrize("algo", sorted(HYPERPARAMS))
def test_the_shipped_files_are_the_settings_table(algo):
    path = ZOO_DIR / f"{algo}.yml"
    assert path.read_text() == render_yaml(algo), "run `python -m baselines.training.zoo --write`"
    data = yaml.safe_load(path.read_text())
    assert set(data) == set(ENV_IDS)
    for env_id, entry in data.items():
        kw = dict(entry)
        assert kw.pop("policy") == "MlpPolicy" and kw.pop("n_timesteps") == budget(env_id, algo)[0]
        assert kw.pop("n_envs", 1) == budget(env_id, algo)[1]
        pk = kw.pop("policy_kwargs", None)
        if pk is not None:  # rl-zoo3 evaluates the string; it must give the table's dict
            call = ast.parse(pk, mode="eval").body
            assert isinstance(call, ast.Call) and call.func.id == "dict"
            kw["policy_kwargs"] = {k.arg: ast.literal_eval(k.value) for k in call.keywords}
        assert kw == SETTINGS_BY_ENV[env_id][algo]


@pytest.mark.skipif(
    importlib.util.find_spec("rl_zoo3") is None, reason="rl-zoo3 not installed (the [zoo] extra)"
)
def test_rl_zoo3_trains_from_the_shipped_file(tmp_path, monkeypatch):
    from stable_baselines3 import SAC

    cmd = [
        sys.executable, "-m", "rl_zoo3.train", "--algo", "sac", "--env", "RedundantPuma-v1",
        "--gym-packages", "redundant_env", "--conf-file", str(ZOO_DIR / "sac.yml"), "-n", "300",
        "-f", str(tmp_path), "--eval-freq", "-1", "--seed", "0", "--device", "cpu", "--log-interval", "-1",
    ]  # fmt: skip
    env = {**os.environ, "PYTHONWARNINGS": "ignore::DeprecationWarning"}
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    zips = list((tmp_path / "sac").glob("RedundantPuma-v1_*/RedundantPuma-v1.zip"))
    assert len(zips) == 1
    model = SAC.load(zips[0], device="cpu")  # our own run's zip: loading it here is fine
    assert model.num_timesteps == 300 and model.policy.net_arch == [64, 64]
    # the README's next command, rl_zoo3.enjoy, on the same run (it needs `requests`: the extra has it)
    from rl_zoo3.enjoy import enjoy

    argv = [
        "enjoy", "--algo", "sac", "--env", "RedundantPuma-v1", "--gym-packages", "redundant_env", "-f",
        str(tmp_path), "--exp-id", "1", "-n", "50", "--no-render", "--deterministic", "--device", "cpu",
    ]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    enjoy()


def test_the_zoo_extra_installs_what_the_zoo_commands_import():
    """``rl_zoo3.enjoy`` imports ``requests``, which rl-zoo3 does not declare."""
    from importlib.metadata import requires

    zoo = {r.split(";")[0].strip() for r in requires("redundant-puma") or [] if 'extra == "zoo"' in r}
    assert any(r.startswith("requests") for r in zoo), zoo
    assert any(r.startswith("rl-zoo3") for r in zoo), zoo


def test_training_leaves_the_settings_table_alone(tmp_path):
    """SB3 writes ``use_sde`` into the ``policy_kwargs`` it is given: training must pass a copy."""
    import copy

    from baselines.training.train import train

    before = copy.deepcopy(HYPERPARAMS)
    train("sac", 64, seed=0, run_dir=tmp_path / "run", eval_freq=64, checkpoint_freq=10_000, progress=False)
    assert before == HYPERPARAMS
