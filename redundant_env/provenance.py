"""Where a result came from: the package versions and the git commit of the checkout.

A committed artefact (a leaderboard, a sweep, a figure) is a pure function of the code and the
seeds: rerunning its command on any machine rewrites it byte for byte, so ``git status`` stays
clean and anyone can verify it. What a run knows beyond that — its commit, its date, the package
versions it ran with, its wall times and the policies' time per call — goes to the run's record
(:func:`run_record`), written beside the artefact as ``<stem>.run.json`` (:data:`RUN_SUFFIX`),
which git ignores. Training runs, whose results are not reproducible bit for bit, record both in
their own ``config.json``.
"""

from __future__ import annotations

import importlib.metadata as md
import platform
import subprocess
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

__all__ = ["PACKAGES", "RUN_SUFFIX", "git_commit", "run_record", "versions"]

#: The suffix of a run's record beside its artefact ``<stem>`` (ignored by git).
RUN_SUFFIX = ".run.json"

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


def run_record(command: str, **extra: Any) -> dict[str, Any]:
    """The machine-dependent record of a run of ``command``: the commit, the date (UTC), the
    package versions and ``extra`` (wall times, policy times), for ``<stem>.run.json``."""
    return {
        "command": command,
        "git_commit": git_commit(),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "versions": versions(),
        **extra,
    }
