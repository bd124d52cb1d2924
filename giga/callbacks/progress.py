"""Progress of a run: a rich bar on a terminal, periodic log lines elsewhere (CI, files)."""

from __future__ import annotations

import logging
import sys
import time

from giga.callbacks.base import Callback

log = logging.getLogger("giga")


def _map_size(result) -> str:
    if not result.map_stats:
        return ""
    stats = result.map_stats[-1]
    for key in ("n_anchors", "n_gaussians"):
        if key in stats:
            return f" {key[2:]}={stats[key]}"
    return ""


def _rate(frames: int, seconds: float) -> str:
    """Frames per second, or seconds per frame when slower than one a second (a mapping run on a CPU)."""
    if frames <= 0:
        return "0 frames"
    fps = frames / seconds
    return f"{fps:.1f} fps" if fps >= 1 else f"{1 / fps:.1f} s/frame"


class ProgressCallback(Callback):
    """Frames/s, keyframes, loops and map size while the sequence runs."""

    def __init__(self, total: int, mode: str = "auto", log_every: int = 25):
        if mode not in ("auto", "rich", "log", "none"):
            raise ValueError(f"output.progress must be auto, rich, log or none, got {mode!r}")
        if mode == "auto":
            mode = "rich" if sys.stderr.isatty() else "log"
        self.mode, self.total, self.log_every = mode, total, log_every
        self._bar = None
        self._start = 0.0
        self._first = 0  # frames done before this process (a resumed run)

    def on_run_start(self, result) -> None:
        self._start, self._first = time.perf_counter(), len(result.frames)
        if self.mode == "rich":
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

            self._bar = Progress(
                TextColumn("[bold]giga"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                TextColumn("{task.fields[status]}"), transient=False,
            )
            self._bar.start()
            self._task = self._bar.add_task("frames", total=self.total, status="")

    def _status(self, result) -> str:
        elapsed = max(time.perf_counter() - self._start, 1e-9)
        return f"{_rate(len(result.frames) - self._first, elapsed)} kf={len(result.keyframes)} " \
               f"loops={len(result.loops)}{_map_size(result)}"

    def on_frame(self, result, record) -> None:
        n = len(result.frames)
        if self._bar is not None:
            self._bar.update(self._task, completed=n, status=self._status(result))
        elif self.mode == "log" and (n % self.log_every == 0 or n == self.total):
            log.info("frame %d/%d %s", n, self.total, self._status(result))

    def on_run_end(self, result) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
