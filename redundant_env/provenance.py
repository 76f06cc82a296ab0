"""Where a result came from: the package versions and the git commit of the checkout.

Every artefact the project writes (leaderboards, sweeps, training runs) records both, so a number
can be traced back to the code and the libraries that produced it.
"""

from __future__ import annotations

import importlib.metadata as md
import platform
import subprocess
from pathlib import Path

__all__ = ["PACKAGES", "git_commit", "versions"]

#: The distributions whose versions a result records.
PACKAGES = ("numpy", "scipy", "gymnasium", "numba", "torch", "stable-baselines3", "redundant-puma")


def versions() -> dict[str, str]:
    """Python's and each of :data:`PACKAGES`' version (``"not installed"`` where absent)."""
    out = {"python": platform.python_version()}
    for pkg in PACKAGES:
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def git_commit() -> str:
    """HEAD of the checkout this package runs from, marked ``+uncommitted`` when files outside
    ``leaderboards/`` differ from it; ``"unknown"`` outside a git checkout (an installed wheel)."""
    try:
        root = Path(__file__).resolve().parent.parent
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", ".", ":!leaderboards"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        return head + (" +uncommitted" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
