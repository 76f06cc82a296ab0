"""The package around the code: metadata, entry points, citation, the files a release needs."""

from __future__ import annotations

import importlib.metadata as md
from pathlib import Path

import pytest

import redundant_env

ROOT = Path(__file__).resolve().parent.parent
SCRIPTS = {
    "redundant-puma-evaluate": "baselines.evaluate:main",
    "redundant-puma-train": "baselines.training.train:main",
    "redundant-puma-sweep": "baselines.tuning.sweep:main",
    "redundant-puma-agents": "baselines.agents:main",
    "redundant-puma-demo": "redundant_env.demo:main",
    "redundant-puma-anfis-train": "anfis.train:main",
}


def _entry_points() -> dict[str, md.EntryPoint]:
    return {
        ep.name: ep for ep in md.distribution("redundant-puma").entry_points if ep.group == "console_scripts"
    }


def test_the_installed_version_is_the_code_s():
    assert md.version("redundant-puma") == redundant_env.__version__


def test_every_main_command_has_an_entry_point():
    assert {n: ep.value for n, ep in _entry_points().items()} == SCRIPTS


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_entry_points_run(name, capsys):
    main = _entry_points()[name].load()
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0 and "usage:" in capsys.readouterr().out


def test_release_files_exist():
    for name in ("LICENSE", "CITATION.cff", "CHANGELOG.md", "README.md"):
        assert (ROOT / name).stat().st_size > 100, name
    for pkg in ("redundant_env", "baselines", "anfis"):
        assert (ROOT / pkg / "py.typed").exists()
    assert "MIT License" in (ROOT / "LICENSE").read_text()
    assert f"## [{redundant_env.__version__}]" in (ROOT / "CHANGELOG.md").read_text()


def test_citation_file():
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert str(cff["version"]) == redundant_env.__version__ and cff["license"] == "MIT"
    assert cff["authors"] and cff["title"] and cff["message"]
    titles = [r["title"] for r in cff["references"]]
    assert "Control of redundant robot and singularities avoidance based anfis network" in titles
    assert all(r["authors"] and r["type"] for r in cff["references"])


def test_every_file_the_packages_cite_is_in_the_repository():
    """Docstrings cite files a reader can open: ``docs/…``, ``leaderboards/…``, ``README.md`` and
    the like exist in the repository (a note outside it, such as a design file, is not cited)."""
    import re

    pattern = re.compile(
        r"(?<![\w/.-])((?:docs|leaderboards|tests|benchmarks|redundant_env|baselines|anfis)/[\w./-]+"
        r"|[A-Z]+\.md)\b"
    )
    missing = []
    for pkg in ("redundant_env", "baselines", "anfis"):
        for f in sorted((ROOT / pkg).rglob("*.py")):
            for m in pattern.finditer(f.read_text(encoding="utf-8")):
                ref = m.group(1).rstrip(".")
                if ref != "baselines/leaderboards" and not (ROOT / ref).exists():  # the wheel's copy
                    missing.append(f"{f.relative_to(ROOT)}: {ref}")
    assert not missing, missing


def test_no_out_of_date_advice_for_a_maintained_version():
    """Gymnasium calls ``RedundantPuma-v1`` "out of date" because a v2 is registered; the versions
    are different tasks, so the package filters that one warning (and only that one: a user's
    filters and Gymnasium's other warnings stand). In a fresh interpreter, with warnings shown."""
    import subprocess
    import sys

    code = (
        "import warnings, gymnasium as gym, redundant_env\n"
        "gym.make('RedundantPuma-v1'); gym.make('RedundantPuma-v0')\n"
        "warnings.warn('still shown', DeprecationWarning)\n"
    )
    done = subprocess.run(
        [sys.executable, "-W", "default", "-c", code], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "out of date" not in done.stderr and "still shown" in done.stderr
