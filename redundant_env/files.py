"""Atomic file output: a file, or a group of files that must change together.

One file (:func:`atomic_path`, :func:`atomic_write_text`, :func:`atomic_savefig`): written to a
temporary file in the target's folder, then renamed onto it, so a crash never leaves it
half-written; the target keeps its old content until :func:`os.replace` swaps the new one in.

A group (:func:`atomic_write_group`: a leaderboard's ``.md``, its ``.json`` and its figures):
every new file is written to a temporary file first; then a *commit record* listing the
renames is written (atomically) and only then are the files renamed, one after the other, and
the record removed. A process killed before the record exists leaves the old group untouched; a
process killed after it leaves a record that :func:`recover` (run by the next group write and
by :func:`read_consistent`) completes, so the group is never seen half old, half new through
this module.

Temporary files are named ``.<target>.<pid>-<random>.tmp`` (ignored by git). :func:`recover`
also deletes the ones whose writing process is gone (left by a SIGKILL), and only those, so
a concurrent writer's files are never touched.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import tempfile
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

__all__ = [
    "FAULT_HOOK",
    "atomic_path",
    "atomic_savefig",
    "atomic_write_group",
    "atomic_write_text",
    "figure_png",
    "folder_mode",
    "read_consistent",
    "read_json",
    "recover",
]

#: Fault-injection points for tests: each callable is called with ``("written", target)`` after
#: a group's temporary file is written and ``("renamed", target)`` after each rename of a
#: commit. Empty in production.
FAULT_HOOK: list[Callable[[str, Path], None]] = []

_TMP = re.compile(r"^\.(?P<target>.+)\.(?P<pid>[0-9]+)-[A-Za-z0-9_]+\.tmp$")
_RECORD_SUFFIX = ".commit.json"


def _tmp_for(target: Path) -> Path:
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.{os.getpid()}-", suffix=".tmp")
    os.close(fd)
    return Path(tmp)


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _mode() -> int:
    return 0o666 & ~_umask()  # mkstemp creates 0600; give the file the usual mode


def folder_mode() -> int:
    """The mode a new folder gets under the process's umask (``mkdtemp`` makes 0700 instead)."""
    return 0o777 & ~_umask()


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system syncs folders
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it onto ``path``."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp_for(target)
    try:
        yield tmp
        os.chmod(tmp, _mode())
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def figure_png(fig, dpi: int = 90) -> bytes:
    """A matplotlib figure as PNG bytes, without the ``Software`` tag that names matplotlib's
    version (the bytes depend on the figure alone); the figure is closed (even on failure)."""
    import matplotlib.pyplot as plt

    try:
        buf = io.BytesIO()
        fig.savefig(buf, dpi=dpi, format="png", metadata={"Software": None})
        return buf.getvalue()
    finally:
        plt.close(fig)


def atomic_savefig(fig, path: str | os.PathLike, dpi: int = 90) -> None:
    """Save a matplotlib figure as PNG atomically, then close it (even on failure)."""
    data = figure_png(fig, dpi)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def _record_path(root: Path, name: str) -> Path:
    return root / f".{name}{_RECORD_SUFFIX}"


def atomic_write_group(root: str | os.PathLike, name: str, files: Mapping[str, bytes | str]) -> None:
    """Replace the ``files`` (paths relative to ``root`` -> content) together.

    ``name`` names the group's commit record (``root/.<name>.commit.json``). Readers that go
    through :func:`read_consistent` (or run after any later group write) see the whole old group
    or the whole new one, whatever point a crash or a kill interrupted this at.
    """
    root = Path(os.path.abspath(root))
    root.mkdir(parents=True, exist_ok=True)
    recover(root)
    renames: list[tuple[Path, Path]] = []
    try:
        for rel, content in files.items():
            target = root / rel
            if root.resolve() not in target.resolve().parents:
                raise ValueError(f"group file {rel!r} is not inside {root}")
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = _tmp_for(target)
            renames.append((tmp, target))
            data = content.encode("utf-8") if isinstance(content, str) else content
            with open(tmp, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.chmod(tmp, _mode())
            for hook in FAULT_HOOK:
                hook("written", target)
        record = {
            "pid": os.getpid(),
            "renames": [[str(t.relative_to(root)), str(d.relative_to(root))] for t, d in renames],
        }
        atomic_write_text(_record_path(root, name), json.dumps(record, indent=1) + "\n")
        _fsync_dir(root)
    except BaseException:
        for tmp, _ in renames:
            tmp.unlink(missing_ok=True)
        raise
    # committed: from here on the new group wins, now or at the next recovery
    _apply(root, _record_path(root, name), renames)


def _apply(root: Path, record: Path, renames: list[tuple[Path, Path]]) -> None:
    for tmp, target in renames:
        with contextlib.suppress(FileNotFoundError):  # renamed already (by an earlier recovery)
            os.replace(tmp, target)
        for hook in FAULT_HOOK:
            hook("renamed", target)
    for folder in {t.parent for _, t in renames}:
        _fsync_dir(folder)
    record.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def recover(root: str | os.PathLike) -> list[str]:
    """Complete the group commits a crash interrupted under ``root``, and delete the temporary
    files of processes that are gone; returns what it did (one line each)."""
    root = Path(os.path.abspath(root))
    done: list[str] = []
    if not root.is_dir():
        return done
    for record in sorted(root.glob(f".*{_RECORD_SUFFIX}")):
        try:
            data = json.loads(record.read_text(encoding="utf-8"))
            pid = int(data["pid"])
            renames = [(root / t, root / d) for t, d in data["renames"]]
        except (OSError, ValueError, KeyError, TypeError):
            done.append(f"unreadable commit record {record.name} removed")
            record.unlink(missing_ok=True)
            continue
        if pid != os.getpid() and _alive(pid):
            continue  # its writer is still at work
        _apply(root, record, renames)
        done.append(f"completed the interrupted write {record.name}")
    for tmp in root.rglob(".*.tmp"):
        m = _TMP.match(tmp.name)
        if m and not _alive(int(m["pid"])):
            tmp.unlink(missing_ok=True)
            done.append(f"removed the stale temporary file {tmp.relative_to(root)}")
    return done


def read_consistent(path: str | os.PathLike, root: str | os.PathLike | None = None) -> str:
    """Read a file of a group after completing any interrupted commit under ``root`` (default:
    the file's folder)."""
    path = Path(path)
    recover(path.parent if root is None else root)
    return path.read_text(encoding="utf-8")


def _finite_float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise ValueError(f"number {text[:40]!r} is out of range")
    return v


def _no_constant(text: str) -> float:
    raise ValueError(f"{text} is not a finite number")


def read_json(path: str | os.PathLike, max_bytes: int) -> object:
    """Parse an untrusted JSON file: at most ``max_bytes``, numbers finite (no ``NaN``,
    ``Infinity`` or ``1e400``); :class:`ValueError` naming the file for anything else, deep
    nesting included."""
    path = Path(path)
    with open(path, "rb") as f:
        raw = f.read(max_bytes + 1)
    if len(raw) > max_bytes:
        raise ValueError(f"{path}: larger than {max_bytes} bytes")
    try:
        return json.loads(raw.decode("utf-8"), parse_float=_finite_float, parse_constant=_no_constant)
    except (UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"{path}: not valid JSON of finite numbers ({exc})") from exc
    except RecursionError as exc:
        raise ValueError(f"{path}: JSON nested too deeply") from exc
