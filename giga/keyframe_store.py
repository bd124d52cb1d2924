"""The run's keyframes, with the pixels of only the newest few in memory.

A long drive makes thousands of keyframes, and a whole keyframe (its image, its ground-truth depth
and a network's depth and confidence) is megabytes: kept whole, they outgrow any machine. The store
keeps every keyframe's track and frame metadata, its current pose (the tracked one until the backend
corrects it), and the pixels of the newest ``resident``.
An older keyframe asked for again is rebuilt: its frame re-read from the dataset (``load_frame``)
and its depth prediction, which no dataset can give back, from the file it was spilled to when it
left memory (float32, exactly what was predicted). Held-out views are frame indices, re-read the
same way. Without ``load_frame`` (frames given as a list) everything stays in memory.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from giga.atomic import replacing
from giga.checkpoint import Appended
from giga.depth.cache import decode_depth, encode_depth
from giga.types import Frame, Keyframe

_NO_PIXELS = np.zeros((0, 0, 3), np.uint8)


class KeyframeStore(Sequence[Keyframe]):
    """A sequence of whole keyframes, most of them rebuilt on demand."""

    def __init__(self, load_frame: Callable[[int], Frame | None] | None = None, spill_dir: str | Path | None = None,
                 resident: int | None = None):
        if resident is not None and (resident < 1 or load_frame is None or spill_dir is None):
            raise ValueError("a bounded keyframe store needs resident >= 1, a frame loader and a spill folder")
        self.load_frame, self.resident = load_frame, resident
        self.spill_dir = None if spill_dir is None else Path(spill_dir)
        self._keyframes: list[Keyframe] = []  # as made: ``Keyframe.pose`` is the tracked pose
        self._poses: list[np.ndarray] = []  # each keyframe's current world_T_cam
        self._slim: dict[int, bool] = {}  # keyframes whose pixels are not in memory: id -> depth spilled
        self._spilled: set[int] = set()  # keyframes whose depth is on disk (a checkpoint spills resident ones)
        self._views: dict[int, Frame] = {}  # held-out frames by index, kept only without a loader

    # -- keyframes ------------------------------------------------------------------------------
    def append(self, kf: Keyframe) -> None:
        if kf.id != len(self._keyframes):
            raise ValueError(f"keyframes must arrive in order: expected {len(self._keyframes)}, got {kf.id}")
        self._keyframes.append(kf)
        self._poses.append(np.array(kf.pose, np.float64))
        if self.resident is not None and len(self._keyframes) > self.resident:
            self._slim_down(len(self._keyframes) - self.resident - 1)

    def __len__(self) -> int:
        return len(self._keyframes)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        kf = self._keyframes[i]
        return self._rebuilt(kf) if kf.id in self._slim else kf

    def __iter__(self) -> Iterator[Keyframe]:
        return (self[i] for i in range(len(self)))

    def pose(self, i: int) -> np.ndarray:
        """[4, 4] current world_T_cam of keyframe ``i``."""
        return self._poses[i]

    def set_pose(self, i: int, pose: np.ndarray) -> None:
        self._poses[i] = np.array(pose, np.float64)

    def posed(self, i: int) -> Keyframe:
        """Keyframe ``i`` with its current pose."""
        return self[i].with_pose(self._poses[i])

    def poses(self) -> np.ndarray:
        """[N, 4, 4] current world_T_cam of every keyframe."""
        return np.array(self._poses, np.float64).reshape(-1, 4, 4)

    def frame_index(self, i: int) -> int:
        """The frame index of keyframe ``i``, without rebuilding it."""
        return self._keyframes[i].frame.index

    @property
    def n_resident(self) -> int:
        return len(self._keyframes) - len(self._slim)

    def _slim_down(self, i: int) -> None:
        kf = self._keyframes[i]
        if kf.id in self._slim:  # already (a resumed run's keyframes all start slim)
            return
        self._spill(kf)
        self._keyframes[i] = _without_pixels(kf)
        self._slim[kf.id] = kf.depth is not None

    def _spill(self, kf: Keyframe) -> None:
        if kf.depth is None or kf.id in self._spilled:
            return
        self.spill_dir.mkdir(parents=True, exist_ok=True)
        with replacing(self._spill_path(kf.id)) as tmp, open(tmp, "wb") as f:
            np.savez(f, **encode_depth(kf.depth))
        self._spilled.add(kf.id)

    def _rebuilt(self, slim: Keyframe) -> Keyframe:
        frame = self._reload(slim.frame.index, f"keyframe {slim.id}")
        depth = None
        if self._slim[slim.id]:
            with np.load(self._spill_path(slim.id), allow_pickle=False) as data:
                depth = decode_depth(data)
        return replace(slim, frame=frame, depth=depth)

    def _spill_path(self, kf_id: int) -> Path:
        return self.spill_dir / f"keyframe_{kf_id:06d}.npz"

    # -- checkpoints ------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """Every keyframe, without the pixels that can be rebuilt: with a loader, the newest ones'
        depth is spilled now, so that a resumed run rebuilds them all; without one, whole."""
        if self.load_frame is None:
            return {"keyframes": Appended(self._keyframes), "poses": self.poses(), "slim": dict(self._slim),
                    "views": dict(self._views)}
        slim = dict(self._slim)
        for kf in self._keyframes:
            if kf.id not in slim:
                self._spill(kf)
                slim[kf.id] = kf.depth is not None
        keyframes = [_without_pixels(kf) if kf.id not in self._slim else kf for kf in self._keyframes]
        return {"keyframes": Appended(keyframes), "poses": self.poses(), "slim": slim, "views": {}}

    def load_state_dict(self, state: dict) -> None:
        if state["slim"] and self.load_frame is None:
            raise ValueError("the checkpoint's keyframes are re-read from the dataset, and this store has no loader")
        self._keyframes, self._slim, self._views = list(state["keyframes"]), dict(state["slim"]), dict(state["views"])
        self._poses = list(state["poses"])
        self._spilled = {kf_id for kf_id, spilled in self._slim.items() if spilled}

    # -- held-out views -------------------------------------------------------------------------
    def keep_view(self, frame: Frame) -> None:
        """Remember ``frame`` as a held-out view: its index, or the frame itself without a loader."""
        if self.load_frame is None:
            self._views[frame.index] = frame

    def view(self, index: int) -> Frame:
        """The held-out frame ``index``, as it was seen."""
        return self._views[index] if self.load_frame is None else self._reload(index, "held-out view")

    def _reload(self, index: int, what: str) -> Frame:
        frame = self.load_frame(index)
        if frame is None or frame.index != index:
            raise RuntimeError(f"cannot re-read frame {index} ({what}) from the dataset: were its files moved "
                               "or deleted during the run?")
        return frame


def _without_pixels(kf: Keyframe) -> Keyframe:
    return replace(kf, frame=replace(kf.frame, image=_NO_PIXELS, gt_depth=None), depth=None)


class OnDemand(Sequence):
    """``n`` items made by ``make(i)`` each time one is asked for: a sequence of rebuilt keyframes
    or views that never holds them all at once."""

    def __init__(self, n: int, make: Callable[[int], object]):
        self._n, self._make = n, make

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self._n))]
        if not -self._n <= i < self._n:
            raise IndexError(i)
        return self._make(i % self._n)
