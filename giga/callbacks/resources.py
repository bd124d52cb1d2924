"""``resources.jsonl``: what a run costs as it goes, one line every ``every`` frames.

Each line: frames processed, wall seconds since the start (a resumed run's go on from its
checkpoint) and CPU seconds of this process, resident memory now and its peak
over the interval, keyframes, the map's size, and the seconds spent so far in each stage
(``stage_s``, as in metrics.json). A long drive's memory and speed can be read (and
plotted, ``experiments/bench/bench_long_run.py``) while it runs, and after a crash.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from giga.callbacks.base import Callback
from giga.resources import cpu_s, interval_peak_mb, rss_mb

RESOURCES = "resources.jsonl"


class ResourceCallback(Callback):
    def __init__(self, run_dir: str | Path, every: int = 100):
        if every < 1:
            raise ValueError(f"output.resources_every must be >= 1, got {every}")
        self.path, self.every = Path(run_dir) / RESOURCES, every
        self._file = None
        self._start = self._cpu = 0.0

    def on_run_start(self, result) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        kept = _lines_up_to(self.path, len(result.frames)) if result.frames else []  # a resumed run's
        self._file = self.path.open("w")
        self._file.writelines(kept)
        self._start, self._cpu = time.perf_counter() - result.wall_s, cpu_s()
        interval_peak_mb()  # the intervals start here

    def on_frame(self, result, record) -> None:
        if len(result.frames) % self.every == 0:
            self._write(result)

    def on_run_end(self, result) -> None:
        if result.frames and len(result.frames) % self.every:
            self._write(result)

    def _write(self, result) -> None:
        stats = result.map_stats[-1] if result.map_stats else {}
        line = {"frames": len(result.frames), "wall_s": round(time.perf_counter() - self._start, 3),
                "cpu_s": round(cpu_s() - self._cpu, 3), "rss_mb": _mb(rss_mb()), "peak_rss_mb": _mb(interval_peak_mb()),
                "keyframes": len(result.keyframes), "keyframes_in_memory": result.keyframes.n_resident,
                **{k: stats[k] for k in ("n_anchors", "n_anchors_on_disk", "n_gaussians") if k in stats},
                "stage_s": {k: round(v, 3) for k, v in result.stage_s.items()}}
        self._file.write(json.dumps(line) + "\n")
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def _mb(value: float | None) -> float | None:
    return None if value is None else round(value, 1)


def _lines_up_to(path: Path, n_frames: int) -> list[str]:
    """The lines of ``path`` written by frame ``n_frames`` at the latest (those of the run before a resume)."""
    if not path.is_file():
        return []
    kept = []
    for line in path.read_text().splitlines(keepends=True):
        try:
            if json.loads(line)["frames"] <= n_frames:
                kept.append(line)
        except (ValueError, KeyError, TypeError):  # a line cut by the crash
            break
    return kept
