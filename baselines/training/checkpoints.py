"""Checkpoints of a training run, resumable after a crash or a kill.

A checkpoint is the model (``ckpt_<N>_steps.zip``), its replay buffer (off-policy algorithms)
and a record written last (``ckpt_<N>_steps.json``): a checkpoint without its record is
incomplete and ignored. :class:`Checkpoints` writes them (atomically) and loads the newest one
that reads; :class:`Clock` keeps a run's wall time across resumptions; :func:`forget_best_after`
drops a best model that belongs to a discarded timeline.
"""

from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path
from typing import Any

from redundant_env.files import atomic_path, atomic_write_text, recover

from ..agents import POLICY_FILE

__all__ = ["BEST_RECORD", "KEEP", "Checkpoints", "Clock", "forget_best_after"]


class Clock:
    """Wall time of a run across resumptions: ``offset`` seconds done before this process."""

    def __init__(self, offset: float = 0.0) -> None:
        self.offset = float(offset)
        self.t0 = time.perf_counter()

    def __call__(self) -> float:
        return self.offset + time.perf_counter() - self.t0


_CKPT = re.compile(r"^ckpt_(?P<steps>[0-9]+)_steps\.zip$")


#: Complete checkpoints kept: the newest, and the one :meth:`Checkpoints.load_newest` falls back on
#: when the newest is unreadable; older ones are deleted after each save (an off-policy
#: checkpoint carries its replay buffer: 37 MB for SAC's 50,000 transitions).
KEEP = 2


class Checkpoints:
    """The checkpoints of a run folder: ``ckpt_<N>_steps.zip`` (model),
    ``ckpt_replay_buffer_<N>_steps.pkl`` (replay buffer, off-policy only) and
    ``ckpt_<N>_steps.json`` (record: steps, wall time, whether a buffer was saved), the record
    written last. The :data:`KEEP` newest complete ones are kept. Opening the folder removes the
    temporary files that a killed writer left (``.ckpt_*.tmp``; never a live process's)."""

    def __init__(self, folder: Path, keep: int = KEEP) -> None:
        if isinstance(keep, bool) or not isinstance(keep, int) or keep < 1:
            raise ValueError(f"keep must be an int >= 1, got {keep!r}")
        self.folder = Path(folder)
        self.keep = keep
        for line in recover(self.folder):  # a kill during a save left its temporary files
            print(f"checkpoints: {line}", file=sys.stderr)

    def paths(self, steps: int) -> tuple[Path, Path, Path]:
        f = self.folder
        return (
            f / f"ckpt_{steps}_steps.zip",
            f / f"ckpt_replay_buffer_{steps}_steps.pkl",
            f / f"ckpt_{steps}_steps.json",
        )

    def save(self, model: Any, wall_s: float) -> Path:
        """Write a checkpoint of ``model`` at its current step count."""
        steps = int(model.num_timesteps)
        zip_path, buf, rec = self.paths(steps)
        self.folder.mkdir(parents=True, exist_ok=True)
        with atomic_path(zip_path) as tmp:
            model.save(tmp)
        has_buffer = (
            hasattr(model, "save_replay_buffer") and getattr(model, "replay_buffer", None) is not None
        )
        if has_buffer:
            with atomic_path(buf) as tmp:
                model.save_replay_buffer(tmp)
        record = {"timesteps": steps, "wall_time_s": wall_s, "replay_buffer": has_buffer}
        atomic_write_text(rec, json.dumps(record, indent=1) + "\n")
        self.prune()
        return zip_path

    def prune(self) -> list[int]:
        """Delete the complete checkpoints beyond the ``keep`` newest (the record first, so
        a kill midway leaves an incomplete checkpoint, which is ignored); returns their steps.
        Checkpoints without a record that are older than the newest complete one go too."""
        complete = self.newest_first()
        drop = complete[self.keep :]
        for steps in drop:
            zip_path, buf, rec = self.paths(steps)
            for path in (rec, zip_path, buf):
                path.unlink(missing_ok=True)
        if complete and self.folder.is_dir():
            for p in self.folder.iterdir():
                m = _CKPT.match(p.name)
                if m and int(m["steps"]) < complete[0] and int(m["steps"]) not in complete[: self.keep]:
                    for path in self.paths(int(m["steps"])):
                        path.unlink(missing_ok=True)
        return drop

    def newest_first(self) -> list[int]:
        """Step counts of the complete checkpoints (those with a record), newest first."""
        if not self.folder.is_dir():
            return []
        steps = [int(m["steps"]) for p in self.folder.iterdir() if (m := _CKPT.match(p.name))]
        return sorted((n for n in steps if self.paths(n)[2].is_file()), reverse=True)

    def load_newest(
        self, cls: Any, env: Any, allow_empty_buffer: bool = False, log: Any = print
    ) -> tuple[Any, dict[str, Any]]:
        """The model of the newest checkpoint that loads (with its buffer), and its record.

        An unreadable checkpoint (truncated zip, corrupt buffer or record) is reported and the
        previous one tried. A checkpoint whose replay buffer is missing raises
        :class:`FileNotFoundError` unless ``allow_empty_buffer``.
        """
        candidates = self.newest_first()
        if not candidates:
            raise FileNotFoundError(
                f"--resume: no complete checkpoint in {self.folder} (one is written every "
                "--checkpoint-freq steps, at the end of a run and on Ctrl-C)"
            )
        for steps in candidates:
            zip_path, buf, rec = self.paths(steps)
            try:
                record = json.loads(rec.read_text(encoding="utf-8"))
                model = cls.load(zip_path, env=env, device="cpu")
            except Exception as exc:  # an unreadable checkpoint: try the one before
                log(
                    f"checkpoint {zip_path.name} is unreadable ({type(exc).__name__}: {exc}); "
                    "trying the previous one"
                )
                continue
            if hasattr(model, "load_replay_buffer") and record.get("replay_buffer", True):
                if not buf.is_file():
                    if not allow_empty_buffer:
                        raise FileNotFoundError(
                            f"--resume: the replay buffer {buf} of checkpoint {zip_path.name} is missing; "
                            "resuming would restart off-policy learning from an empty buffer. Pass "
                            "--allow-empty-buffer to accept that."
                        )
                    log(f"warning: {buf.name} is missing; resuming with an EMPTY replay buffer")
                else:
                    try:
                        model.load_replay_buffer(buf)
                    except Exception as exc:
                        log(
                            f"replay buffer {buf.name} is unreadable ({type(exc).__name__}: {exc}); "
                            "trying the previous checkpoint"
                        )
                        continue
            log(
                f"resuming from {zip_path.name} ({steps} steps, "
                f"{record.get('wall_time_s', 0.0):.0f} s of wall time so far)"
            )
            return model, record
        raise FileNotFoundError(f"--resume: no checkpoint in {self.folder} could be read (see above)")


#: ``{"timesteps", "return"}`` of the best model of a run (beside ``best_policy.safetensors``).
BEST_RECORD = "best.json"


def forget_best_after(run_dir: Path, steps: int) -> bool:
    """Delete the best model if it was found after ``steps`` (a timeline that a resume from an
    older checkpoint discards), so the best model always belongs to the history; returns
    whether it did (the next evaluation then sets a new best)."""
    rec = run_dir / BEST_RECORD
    if rec.is_file() and json.loads(rec.read_text())["timesteps"] > steps:
        for name in (BEST_RECORD, f"best_{POLICY_FILE}", "best_model.zip"):
            (run_dir / name).unlink(missing_ok=True)
        return True
    return False
