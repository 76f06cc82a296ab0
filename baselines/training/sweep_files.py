"""The files of a sweep's output folder: each finished trial's folder, written whole (a
temporary folder, then a rename), and the sweep's record ``sweep.json``
(:mod:`baselines.training.ray_sweep`)."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from redundant_env.files import atomic_write_text, folder_mode
from redundant_env.provenance import git_commit, versions

__all__ = ["merge_record", "write_folder"]


def write_folder(out: Path, folder: str, files: dict[str, str | bytes]) -> Path:
    """Write a trial's files into a temporary folder beside ``out/folder``, then rename it in."""
    dest = out / folder
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    os.chmod(tmp, folder_mode())  # mkdtemp makes 0700: other users of the machine could not read it
    try:
        for name, content in files.items():
            data = content.encode() if isinstance(content, str) else content
            (tmp / name).write_bytes(data)
        if dest.exists():
            shutil.rmtree(dest)
        os.replace(tmp, dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return dest


def merge_record(
    out: Path, status: dict[str, dict[str, Any]], seconds: float, command: str
) -> dict[str, Any]:
    path = out / "sweep.json"
    old: dict[str, Any] = {}
    if path.is_file():
        try:
            old = json.loads(path.read_text()).get("trials", {})
        except (OSError, json.JSONDecodeError):
            old = {}
    for folder, s in status.items():
        if s["status"].startswith("skipped") and folder in old and old[folder].get("trial") == s["trial"]:
            continue  # keep the record of the run that made it
        old[folder] = s
    record = {
        "command": command,
        "last_run_seconds": seconds,
        "trials": dict(sorted(old.items())),
        "commit": git_commit(),
        "versions": versions(),
    }
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(record, indent=1) + "\n")
    return record
