"""The embedded default sequence: one lap around a procedural city block, with exact ground truth.

It needs no files, so ``giga`` runs out of the box and the tests of tracking, mapping and loop
closure have data whose poses and depth are exact. The car drives ``step_m`` per frame at 10 Hz
around a ring road whose length is chosen so that frame ``loop_frame`` is back at the start (0.4 m
to the left of frame 0, looking the same way), then goes on ``n_frames // 15`` frames so that the
start is seen again from nearly the same viewpoints: a loop revisit. Frames are rendered on demand
(see ``giga.data.synthetic_scene``); colour is supersampled 1.5 x 1.5 and averaged, depth is the
exact z-depth at each pixel centre. ``building_height`` scales the buildings, ``hills_distance``
(metres, 0: none) rings the block with hills and ``block_aspect`` stretches it into long straight
streets, for views that reach far (``+experiment=ablation_lod``). ``stops`` ([frame, length] pairs:
the car waits ``length`` frames from raw frame ``frame``) and ``speeds`` ([frame, factor] pairs: from
raw frame ``frame`` on, ``factor`` times ``step_m`` per frame) drive it as traffic does; the lap and
its revisit stay where they were (the block is sized to the distance driven).
"""

from __future__ import annotations

import math
import re
import zlib

import numpy as np

from giga.data.base import SequenceDataset, SequenceIndex
from giga.data.synthetic_scene import Street, render_frame
from giga.errors import DatasetError
from giga.types import Intrinsics

MIN_PERIMETER_M = 100.0  # shorter sequences drive part of a block of this size instead of a tiny one
FPS = 10.0


class RenderedSequence(SequenceDataset):
    """A sequence rendered on demand from a synthetic scene along ``distances``: frames, exact depth, poses.

    A subclass sets ``n_frames``, ``distances`` and ``_size`` (width, height) and provides ``scene``
    (anything with ``poses(distances)`` and ``render``) before ``SequenceDataset.__init__``.
    """

    n_frames: int
    distances: np.ndarray
    _size: tuple[int, int]
    _cache: tuple[int, np.ndarray, np.ndarray] | None = None

    @property
    def scene(self):
        raise NotImplementedError

    def _index(self) -> SequenceIndex:
        w, h = self._size
        sources = [f"{self.name}#{i}" for i in range(self.n_frames)]
        return SequenceIndex(
            images=sources,
            timestamps=np.arange(self.n_frames) / FPS,
            intrinsics=Intrinsics(0.6 * w, 0.6 * w, (w - 1) / 2, (h - 1) / 2, w, h),
            gt_poses=self.scene.poses(self.distances),
            depths=sources,
        )

    def render(self, raw: int) -> tuple[np.ndarray, np.ndarray]:
        """(RGB [H, W, 3] uint8, z-depth [H, W] float32) of raw frame ``raw``; the last one is cached."""
        if self._cache is None or self._cache[0] != raw:
            self._cache = (raw, *render_frame(self.scene, self.index.gt_poses[raw], self.intrinsics))
        return self._cache[1], self._cache[2]

    def _load_image(self, raw: int) -> np.ndarray:
        return self.render(raw)[0]

    def _load_depth(self, raw: int) -> np.ndarray:
        return self.render(raw)[1]


def sequence_seed(sequence: str) -> int:
    """The street a sequence name picks, so that a sweep over a dataset's sequences runs in small: the last
    number in it ("07" for KITTI, "2013_05_28_drive_0007_sync" for KITTI-360: seed 7), else a fixed
    digest of the name (4Seasons' "office_loop")."""
    numbers = re.findall(r"\d+", sequence)
    return int(numbers[-1]) if numbers else zlib.crc32(sequence.encode()) % 10_000


class SyntheticStreet(RenderedSequence):
    """A seeded street loop rendered by analytic ray casting: RGB, z-depth (0 for sky) and poses."""

    name = "synthetic"

    def __init__(
        self,
        # raw frames at 10 Hz: one lap of the block, then n_frames // 15 more that revisit the start (at least 2)
        n_frames: int = 150,
        width: int = 480,  # image width, pixels (at least 16)
        height: int = 144,  # image height, pixels (at least 16)
        seed: int = 0,  # the street drawn: buildings, their facades and textures
        step_m: float = 1.0,  # metres driven per frame
        start: int = 0,  # the first raw frame used (0: the sequence's first)
        end: int | None = None,  # the raw frame the selection stops before (exclusive; null: the sequence's end)
        stride: int = 1,  # every this many raw frames from start (1: all)
        building_height: float = 1.0,  # scale of the facades' heights (ablation_lod lowers them to see far)
        hills_distance: float = 0.0,  # metres to a ring of hills around the block (0: none)
        hills_height: float = 40.0,  # the hills' height, metres
        block_aspect: float = 1.875,  # long side / short side of the block (ablation_lod: long straight streets)
        stops: list | None = None,  # [[frame, length], ...]: the car waits length frames from raw frame `frame`
        # [[frame, factor], ...]: from raw frame `frame` on it drives factor * step_m per frame
        speeds: list | None = None,
        # a sequence name with a number ("07", "2013_05_28_drive_0007_sync"): the street drawn with that seed,
        # so a sweep over data.sequence (+experiment=gigaslam_kitti +smoke=small) runs here; null: data.seed
        sequence: str | None = None,
    ):
        if sequence is not None:
            seed = sequence_seed(str(sequence))
        if n_frames < 2 or width < 16 or height < 16 or not step_m > 0 or not block_aspect >= 1:
            raise DatasetError(f"data: synthetic needs n_frames >= 2, width, height >= 16, step_m > 0 and "
                               f"block_aspect >= 1, got n_frames={n_frames}, {width}x{height}, step_m={step_m}, "
                               f"block_aspect={block_aspect}")
        self.n_frames, self.step_m, self._size = int(n_frames), float(step_m), (int(width), int(height))
        self.distances = driven_distances(self.n_frames, self.step_m, stops or [], speeds or [])  # [N] metres
        # The lap ends n_frames // 15 frames before the end, whatever the stops and speeds before it.
        lap_end = self.n_frames - self.n_frames // 15
        perimeter = max(self.distances[lap_end] if lap_end < self.n_frames else 0.0,
                        math.ceil(MIN_PERIMETER_M / self.step_m) * self.step_m)
        back = np.flatnonzero(self.distances >= perimeter - 1e-9)
        #: The raw frame back at frame 0's place after one lap, or None when the sequence is too short to close.
        self.loop_frame = int(back[0]) if len(back) else None
        self.street = Street(perimeter, int(seed), building_height, hills_distance, hills_height,
                             float(block_aspect))
        super().__init__(start, end, stride)

    @property
    def route_length_m(self) -> float:
        """The length of one lap of the ring road."""
        return self.street.ring.perimeter

    @property
    def scene(self) -> Street:
        return self.street


def driven_distances(n_frames: int, step_m: float, stops: list, speeds: list) -> np.ndarray:
    """[N] metres along the road at each raw frame: ``step_m`` per frame, times the ``speeds`` factor
    in force, 0 during ``stops``."""
    steps = np.full(n_frames, float(step_m))
    for entry in sorted(speeds):
        frame, factor = _pair(entry, "speeds")
        if not factor > 0:
            raise DatasetError(f"data.speeds: factor must be > 0, got {entry}")
        steps[int(frame):] = step_m * float(factor)
    for entry in stops:
        frame, length = _pair(entry, "stops")
        steps[int(frame):int(frame) + int(length)] = 0.0
    return np.concatenate([[0.0], np.cumsum(steps[:-1])])


def _pair(entry, key: str) -> tuple[float, float]:
    try:
        a, b = entry
        return float(a), float(b)
    except (TypeError, ValueError):
        raise DatasetError(f"data.{key}: each entry must be a pair [frame, value], got {entry!r}") from None
