"""ORB-SLAM3 in a process of its own, one per sequence.

ORB-SLAM3 keeps process-wide state (its frame grid is sized once, from the first image it sees)
and can bring its process down on bad input, so each sequence gets a fresh process: a second
image size or a crash never reaches the process that runs giga.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Tracked:
    """What ORB-SLAM3 reports for one frame."""

    state: str  # ORB-SLAM3's tracking state: "OK", "NOT_INITIALIZED", "RECENTLY_LOST", "LOST", ...
    world_T_cam: np.ndarray | None  # [4, 4] in ORB-SLAM3's world, None when it has no pose
    n_points: int  # map points tracked in this frame
    map_changed: bool  # ORB-SLAM3 corrected its map (loop closure, global BA) since the last frame
    points: np.ndarray  # [N, 3] the tracked map points, ORB-SLAM3's world


def _to_file(console: str | None) -> None:
    """This process's standard output into ``console`` (appended; None: discarded): ORB-SLAM3 writes its
    banner and its per-frame complaints there from its own threads, which would interleave with giga's."""
    fd = os.open(console or os.devnull, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.close(fd)


def _serve(connection, vocabulary: str, settings: str, console: str | None) -> None:
    _to_file(console)
    import pyorbslam3 as pos

    slam = pos.Slam(vocabulary, settings, pos.Sensor.MONOCULAR, use_viewer=False)
    try:
        while True:
            message = connection.recv()
            if message is None:
                break
            image, timestamp = message
            result = slam.track_monocular(image, timestamp)
            pose = np.asarray(result.pose_wc, np.float64) if result.pose_valid else None
            points = np.asarray(slam.tracked_map_points(), np.float64).reshape(-1, 3) if pose is not None else None
            connection.send(Tracked(str(result.state).rsplit(".", 1)[-1], pose, int(result.num_tracked_points),
                                    bool(slam.map_changed()), np.zeros((0, 3)) if points is None else points))
    finally:
        slam.shutdown()
        connection.close()


class SlamProcess:
    """One ORB-SLAM3 monocular system in a spawned process; ``track`` raises RuntimeError if it died."""

    def __init__(self, vocabulary: str, settings: str, console: str | None = None):
        context = mp.get_context("spawn")  # no fork of giga's threads and torch state
        self._connection, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child, vocabulary, settings, console), daemon=True)
        self._process.start()
        child.close()

    def track(self, image: np.ndarray, timestamp: float) -> Tracked:
        try:
            self._connection.send((np.ascontiguousarray(image), float(timestamp)))
            return self._connection.recv()
        except (EOFError, BrokenPipeError, ConnectionResetError):
            self._process.join(timeout=5)
            raise RuntimeError(f"ORB-SLAM3's process stopped (exit code {self._process.exitcode})") from None

    def close(self) -> None:
        if self._process.is_alive():
            try:
                self._connection.send(None)
            except (BrokenPipeError, OSError):
                pass
            self._process.join(timeout=10)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()
        self._connection.close()
