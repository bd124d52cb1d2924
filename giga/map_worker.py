"""The map's work, on its own thread beside tracking, or in the caller (deterministic).

Each keyframe sends the map one message holding every call the sequential pipeline would make for
it, in the same order: insert the keyframe, apply the pose corrections that came with it, optimise
the window chosen for it. The map therefore sees the same calls whichever thread runs them; only a
tracker that reads the map (``context.render``/``gaussians``) sees it at another moment. Readers
take the map's lock, so they never see a step half done. The queue holds at most ``max_behind``
keyframes: tracking waits when mapping falls that far behind.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from giga.interfaces import MapRepresentation, Renderer
from giga.resources import release_free_memory
from giga.types import Keyframe, PoseUpdates
from giga.worker import BackgroundWorker


@dataclass(frozen=True)
class KeyframeWork:
    """What the map does for one new keyframe."""

    keyframe: Keyframe
    corrections: tuple[PoseUpdates, ...]  # the backend's, found while the keyframe was added
    window: tuple[Keyframe, ...]  # optimised against, with their poses once corrected


@dataclass(frozen=True)
class Corrections:
    """Pose corrections with no keyframe (the end of the run's last loop closures)."""

    updates: tuple[PoseUpdates, ...]


@dataclass(frozen=True)
class Mapped:
    """One message done: its mapping step's figures (``RunResult.map_stats``) and its wall time."""

    stats: dict | None  # None for corrections alone, or without a renderer (nothing optimised)
    seconds: float


class MapWorker:
    """Runs map messages on the ``giga-map`` thread (``asynchronous``) or at once in the caller."""

    def __init__(self, map: MapRepresentation, renderer: Renderer | None, asynchronous: bool = True,
                 max_behind: int = 2):
        if max_behind < 1:
            raise ValueError(f"pipeline.map_max_behind must be >= 1 keyframe, got {max_behind}")
        self.map, self.renderer = map, renderer
        self._lock = threading.RLock()
        self._worker = BackgroundWorker(self._do, name="giga-map", max_pending=max_behind) if asynchronous else None

    @property
    def asynchronous(self) -> bool:
        return self._worker is not None

    def send(self, work: KeyframeWork | Corrections) -> list[Mapped]:
        """Hand ``work`` to the map; return the steps finished since the last call (in the caller's
        mode, this one's). Waits while ``max_behind`` keyframes are queued."""
        if self._worker is None:
            return self._do(work)
        return self._worker.submit(work)

    def settle(self) -> list[Mapped]:
        """Wait until the map has done everything sent; return the steps not yet collected."""
        return self._worker.drain() if self._worker is not None else []

    @contextmanager
    def reading(self) -> Iterator[MapRepresentation]:
        """The map between two steps, for a reader on another thread (the tracker's render hooks)."""
        with self._lock:
            yield self.map

    def close(self, cancel: bool = False) -> list[Mapped]:
        """Stop the thread (with ``cancel``, dropping the queued keyframes: a stopped run); return the
        steps finished and not yet collected."""
        if self._worker is None:
            return []
        self._worker.close(cancel=cancel)
        return self._worker.take()

    def _do(self, work: KeyframeWork | Corrections) -> list[Mapped]:
        start = time.perf_counter()
        with self._lock:
            if isinstance(work, KeyframeWork):
                self.map.insert(work.keyframe)
            for updates in work.corrections if isinstance(work, KeyframeWork) else work.updates:
                self.map.apply_pose_updates(updates)
            stats = None
            if isinstance(work, KeyframeWork) and self.renderer is not None:
                losses = self.map.optimize(list(work.window), self.renderer)
                stats = {"keyframe": work.keyframe.id, **(losses or {}), **self.map.stats()}
        release_free_memory()  # what a keyframe's work freed, so that memory follows the data
        return [Mapped(stats, time.perf_counter() - start)]
