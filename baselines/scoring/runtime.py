"""What the long commands share: a progress line on stderr, and one torch thread.

:class:`Progress` prints what is done (rows, episodes), episodes per second and the time left,
at most every few seconds and when a row ends, on stderr (so the leaderboard printed on stdout
stays clean); ``--no-progress`` turns it off.

:func:`one_torch_thread`: the evaluators run small networks (two layers of 64–128) one batch per
step, where torch's threads cost more than they give and fight other work for the cores: one
PPO agent on 10 tasks took 12.6 s with one thread and 75.3 s with two on a busy 2-core
machine. Training sets the same (``baselines.training.train``).
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["Progress", "one_torch_thread"]


def one_torch_thread(if_imported: bool = False) -> None:
    """Run torch's CPU kernels on one thread (imports torch, unless ``if_imported`` and nothing
    has imported it yet)."""
    if if_imported and "torch" not in sys.modules:
        return
    import torch

    if torch.get_num_threads() != 1:
        torch.set_num_threads(1)


class Progress:
    """Progress of ``total`` episodes in ``rows`` rows on ``stream`` (default stderr).

    ``add(n)`` counts finished episodes, ``row_done(name, failed)`` a finished row; a line is
    printed when a row ends and otherwise at most every ``every`` seconds.
    """

    def __init__(
        self,
        what: str,
        total: int,
        rows: int,
        enabled: bool = True,
        every: float = 5.0,
        stream: TextIO | None = None,
    ) -> None:
        self.what, self.total, self.rows = what, max(int(total), 1), int(rows)
        self.enabled, self.every = enabled, every
        self.stream = sys.stderr if stream is None else stream
        self.done = self.rows_done = 0
        self.t0 = self._last = time.perf_counter()

    def _line(self, note: str) -> None:
        if not self.enabled:
            return
        dt = time.perf_counter() - self.t0
        rate = self.done / dt if dt > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        eta = f"about {left:.0f} s left" if left == left else "time left unknown"
        print(
            f"[{self.what}] rows {self.rows_done}/{self.rows}, episodes {self.done}/{self.total}, "
            f"{rate:.1f} episodes/s, {eta}{note}",
            file=self.stream,
            flush=True,
        )
        self._last = time.perf_counter()

    def add(self, n: int, what: str = "") -> None:
        """``n`` more episodes done (``what``: of what, shown on the line)."""
        self.done += int(n)
        if time.perf_counter() - self._last >= self.every:
            self._line(f" — {what}" if what else "")

    def row_done(self, name: str, failed: str = "", skipped: int = 0) -> None:
        """Row ``name`` is done (``failed``: the reason it failed; ``skipped``: its episodes that
        will not run)."""
        self.rows_done += 1
        self.total = max(self.total - int(skipped), self.done, 1)
        self._line(f" — {name} failed: {failed}" if failed else f" — {name} done")

    def close(self) -> None:
        """The final line: the wall time."""
        if self.enabled:
            print(
                f"[{self.what}] {self.done} episodes in {time.perf_counter() - self.t0:.1f} s",
                file=self.stream,
                flush=True,
            )
