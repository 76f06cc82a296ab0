"""The import contracts (``[tool.importlinter]`` in pyproject.toml) hold, and catch a back-edge."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = shutil.which("lint-imports")
pytestmark = pytest.mark.skipif(LINT is None, reason="import-linter not installed (pip install -e '.[test]')")


def _lint(root: Path) -> subprocess.CompletedProcess[str]:
    env = {"PYTHONPATH": str(root), "PATH": str(Path(sys.executable).parent)}
    return subprocess.run(
        [str(LINT), "--config", str(root / "pyproject.toml"), "--no-cache"],
        cwd=root,
        capture_output=True,
        text=True,
        env=env,
    )


def _copy(tmp_path: Path) -> Path:
    for name in ("redundant_env", "baselines", "anfis"):
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__", "models"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def test_the_contracts_hold():
    r = _lint(ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 broken" in r.stdout


@pytest.mark.parametrize(
    ("module", "line", "contract"),
    [
        ("anfis/policy.py", "import baselines.policies", "Consumers above the core"),
        ("redundant_env/robot/kinematics.py", "from .. import engine", "The core's sub-packages"),
        ("redundant_env/robot/params.py", "from . import dynamics", "robot:"),
        ("redundant_env/control/computed_torque.py", "from . import adaptive", "control:"),
        ("redundant_env/tasks/circle.py", "from . import suite", "tasks:"),
        ("redundant_env/envs/episode.py", "from . import env", "envs:"),
        ("baselines/scoring/metrics.py", "from redundant_env.engine import _compiled", "Private modules"),
        ("baselines/scoring/metrics.py", "from . import rows", "No import cycles"),
        ("baselines/policies.py", "from . import scoring", "baselines in layers"),
        ("baselines/agents/store.py", "from ..training import train", "baselines in layers"),
    ],
)
def test_a_back_edge_breaks_the_build(tmp_path, module, line, contract):
    root = _copy(tmp_path)
    path = root / module
    text = path.read_text()
    head, sep, rest = text.partition("\nfrom __future__ import annotations\n")
    path.write_text(head + sep + line + "  # noqa\n" + rest)
    r = _lint(root)
    assert r.returncode != 0
    broken = [ln for ln in r.stdout.splitlines() if ln.rstrip().endswith(" BROKEN")]
    assert any(ln.startswith(contract) for ln in broken), r.stdout
