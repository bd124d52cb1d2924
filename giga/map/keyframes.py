"""Per-keyframe rows of a map: appearance embedding, exposure, and the camera centre.

Rows are appended when a keyframe first reaches the map, so sequences of any length fit (the
reference indexes a fixed 15,120-row table by frame id). A view that is no keyframe (a novel view
in evaluation, a tracker's render) borrows the rows of the nearest keyframe. Each parameter is its
own row space of the ``ParamSet`` (named like the parameter), so a map can leave one keyframe's
exposure fixed (``trainable_rows``): exposure and the map's colours share a global gain and offset,
and without a fixed reference the exposures soak up what the colours should learn, which shows in
renders (they carry no exposure).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch

from giga.checkpoint import Stateful
from giga.map.params import ParamSet
from giga.types import Keyframe, PoseUpdates


def corrected_batches(updates: PoseUpdates, keyframe_ids: torch.Tensor,
                      batch: int) -> Iterator[tuple[torch.Tensor, torch.Tensor]]:
    """(rows [b], T [b, 4, 4] float64) in batches of at most ``batch``: every map row whose creating
    keyframe (``keyframe_ids`` [N]) was updated, with that keyframe's T_new T_old^-1 (paper eq.
    batch_update; batches bound the memory of the per-row transforms)."""
    device = keyframe_ids.device
    ids = torch.as_tensor(updates.keyframe_ids, dtype=torch.int64, device=device)
    if not len(ids) or not len(keyframe_ids):
        return
    corrections = torch.as_tensor(updates.corrections(), dtype=torch.float64, device=device)
    lut = torch.zeros(int(max(ids.max(), keyframe_ids.max())) + 1, dtype=torch.int64, device=device)
    lut[ids] = torch.arange(len(ids), device=device)
    moved = torch.nonzero(torch.isin(keyframe_ids, ids)).squeeze(1)
    for start in range(0, len(moved), batch):
        rows = moved[start:start + batch]
        yield rows, corrections[lut[keyframe_ids[rows]]]


class KeyframeRows(Stateful):
    """Keyframe id -> its row in every per-keyframe parameter of a ``ParamSet``."""

    STATE = ("_rows", "centres", "poses")
    TRANSIENT = ("params",)  # the map's own, saved by the map

    def __init__(self, params: ParamSet, specs: dict[str, tuple[int, float]], device):
        """``specs``: parameter name -> (width, learning rate); new rows start at zero (for
        exposure (log gain, bias) that is the identity)."""
        self.params, self.device = params, device
        self._specs = specs
        for name, (dim, lr) in specs.items():
            params.add(name, torch.zeros(0, dim, device=device), lr, name)
        self._rows: dict[int, int] = {}
        self.centres = torch.zeros(0, 3, device=device)  # [K, 3] current camera centres
        self.poses: dict[int, np.ndarray] = {}  # keyframe id -> current world_T_cam (float64)

    def __len__(self) -> int:
        return len(self._rows)

    def register(self, kf: Keyframe) -> Keyframe:
        """Give ``kf`` its rows if it has none; record its current pose. Returns ``kf``."""
        if kf.id not in self._rows:
            self._rows[kf.id] = len(self._rows)
            for name, (dim, _) in self._specs.items():
                self.params.append(name, torch.zeros(1, dim, device=self.device))
            self.centres = torch.cat([self.centres, torch.zeros(1, 3, device=self.device)])
        self.set_pose(kf.id, kf.pose)
        return kf

    def follow(self, updates: PoseUpdates) -> None:
        """Take the new poses of the updated keyframes (those the map knows)."""
        for kf_id, pose in zip(updates.keyframe_ids, updates.new_poses, strict=True):
            self.set_pose(kf_id, pose)

    def set_pose(self, kf_id: int, pose: np.ndarray) -> None:
        if kf_id in self._rows:
            self.centres[self._rows[kf_id]] = torch.as_tensor(pose[:3, 3], dtype=torch.float32, device=self.device)
            self.poses[kf_id] = np.array(pose, dtype=np.float64)

    def row(self, kf_id: int) -> int:
        return self._rows[kf_id]

    def rows(self, kf_ids: torch.Tensor) -> torch.Tensor:
        """[n] keyframe ids -> [n] rows (all ids must be registered)."""
        ids = torch.tensor(list(self._rows), dtype=torch.int64, device=self.device)
        lut = torch.full((int(ids.max()) + 1,), -1, dtype=torch.int64, device=self.device)
        lut[ids] = torch.tensor(list(self._rows.values()), dtype=torch.int64, device=self.device)
        return lut[kf_ids]

    def trainable_rows(self, kf_id: int) -> dict[str, torch.Tensor]:
        """Row spaces -> the rows of ``kf_id`` a step may change: all of them, except the exposure of
        the first keyframe, which fixes the exposure gauge."""
        row = self._rows[kf_id]
        idx = torch.tensor([row], dtype=torch.int64, device=self.device)
        return {name: (idx[:0] if name == "exposure" and row == 0 else idx) for name in self._specs}

    def nearest(self, centre: np.ndarray) -> int | None:
        """Row of the keyframe whose camera centre is closest to ``centre``; None without keyframes."""
        if not self._rows:
            return None
        c = torch.as_tensor(centre, dtype=torch.float32, device=self.device)
        return int((self.centres - c).norm(dim=1).argmin())
