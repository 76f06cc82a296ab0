"""The documentation's tutorials (``docs/tutorials/*.py``) run as written, with shorter settings
where a script trains or films, in a temporary working directory."""

from __future__ import annotations

import importlib.util
import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TUTORIALS = ROOT / "docs" / "tutorials"

#: each script and the arguments the test gives it (the page shows its defaults)
RUNS = {
    "score_your_policy.py": [],
    "train_an_agent.py": ["--timesteps", "4096"],
    "record_a_video.py": ["--steps", "100"],
    "compare_tracking_laws.py": ["--tasks", "4"],
}


def test_every_tutorial_is_run_and_has_a_page():
    scripts = {p.name for p in TUTORIALS.glob("*.py")}
    assert scripts == set(RUNS)
    index = (TUTORIALS / "index.md").read_text()
    for name in RUNS:
        page = name.removesuffix(".py").replace("_", "-")
        assert page in index and "literalinclude} " + name in (TUTORIALS / f"{page}.md").read_text()


@pytest.mark.parametrize("name", sorted(RUNS))
def test_tutorial_runs(name, tmp_path, monkeypatch, capsys):
    if name == "record_a_video.py" and importlib.util.find_spec("moviepy") is None:
        pytest.skip("the video extra (moviepy) is not installed")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [name, *RUNS[name]])
    with pytest.raises(SystemExit) as done:
        runpy.run_path(str(TUTORIALS / name), run_name="__main__")
    assert done.value.code == 0
    out = capsys.readouterr().out
    made = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file()}
    if name == "score_your_policy.py":
        assert "| gentle-gradient |" in out and "tutorial-score/results/gentle-gradient.nominal.json" in made
    elif name == "train_an_agent.py":
        assert "| my-ppo |" in out and "tutorial-agent/agents/ppo-seed0/policy.safetensors" in made
    elif name == "record_a_video.py":
        assert "100 steps" in out and any(p.endswith(".mp4") for p in made)
    else:
        assert all(f"| {law} |" in out for law in ("pinv", "pid", "adaptive"))
