"""Anchors that left memory: pages on disk, each a compact region of the map with its Adam state.

A long drive leaves most of its map behind it. Beyond a budget of anchors in memory, the anchors
farthest from the cameras at work go to disk, one page per cell of space, with everything needed to
take them back as they were: their rows of every parameter with moments and step counts, their
points, levels and creating keyframes, and those keyframes' poses at that moment. Only the points,
levels and creating keyframes stay in memory (40 bytes an anchor, against kilobytes with the Adam
state): a page comes back when a camera comes near one of its points, and the map adds no anchor
in a voxel a page's points hold. A loop correction moves those points at once (``follow``) and the
anchors themselves when the page comes back, from the poses it remembers (``HashLoDMap``).
The pages of a checkpoint are written into it whole.
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from giga.atomic import replacing
from giga.checkpoint import Stateful


@dataclass
class Page:
    file: str  # name in the pages folder
    points: np.ndarray  # [n, 3] float64 anchor points, following loop corrections
    levels: np.ndarray  # [n] int64 level of each
    keyframe_ids: np.ndarray  # [n] int64 creating keyframe of each


class AnchorPages(Stateful):
    """Pages of anchors in a folder of their own (a temporary one, removed by ``close``)."""

    STATE = ("_pages", "_written")
    TRANSIENT = ("_folder",)  # a resumed run writes its pages into a folder of its own

    def __init__(self):
        self._pages: dict[int, Page] = {}
        self._written = 0  # pages written so far: names are never reused
        self._folder: Path | None = None

    def __len__(self) -> int:
        return len(self._pages)

    @property
    def n_anchors(self) -> int:
        return sum(len(page.points) for page in self._pages.values())

    def write(self, content: dict[str, torch.Tensor], points: np.ndarray, levels: np.ndarray,
              keyframe_ids: np.ndarray) -> None:
        """One page of the anchors at ``points`` [n, 3] of ``levels`` [n] made by ``keyframe_ids`` [n];
        ``content`` holds tensors (CPU copies are made)."""
        key = self._written
        self._written += 1
        self._store(key, content, Page(f"page_{key:07d}.pt", np.asarray(points, np.float64),
                                       np.asarray(levels, np.int64), np.asarray(keyframe_ids, np.int64)))

    def _store(self, key: int, content: dict[str, torch.Tensor], page: Page) -> None:
        if self._folder is None:
            self._folder = Path(tempfile.mkdtemp(prefix="giga-map-pages-"))
        with replacing(self._folder / page.file) as tmp:
            torch.save({k: v.detach().cpu() for k, v in content.items()}, tmp)
        self._pages[key] = page

    def follow(self, ids: np.ndarray, corrections: np.ndarray) -> None:
        """Move the points of the anchors made by keyframes ``ids`` [u] by their ``corrections``
        [u, 4, 4] (T_new T_old^-1)."""
        order = np.argsort(ids)
        ids = np.asarray(ids)[order]
        for page in self._pages.values():
            at = np.minimum(np.searchsorted(ids, page.keyframe_ids), len(ids) - 1)
            moved = ids[at] == page.keyframe_ids
            if moved.any():
                T = corrections[order[at[moved]]]
                page.points[moved] = np.einsum("bij,bj->bi", T[:, :3, :3], page.points[moved]) + T[:, :3, 3]

    def near(self, centres: np.ndarray, radius: float) -> list[int]:
        """Pages with a point within ``radius`` of any of ``centres`` [m, 3]."""
        c = np.asarray(centres, np.float64)
        return [key for key, page in self._pages.items()
                if (((page.points[:, None, :] - c[None]) ** 2).sum(axis=2) <= radius * radius).any()]

    def read(self, key: int, remove: bool = True) -> dict[str, torch.Tensor]:
        """The content of page ``key``; with ``remove`` the page is gone from disk and from the list."""
        path = self._folder / self._pages[key].file
        content = torch.load(path, weights_only=True)
        if remove:
            del self._pages[key]
            path.unlink()
        return content

    def keys(self) -> list[int]:
        return list(self._pages)

    def voxels(self, level: int, size: float) -> np.ndarray:
        """[m, 3] voxels of side ``size`` that paged anchors of ``level`` hold (the map adds none there)."""
        parts = [page.points[page.levels == level] for page in self._pages.values()]
        return np.floor(np.concatenate(parts) / size).astype(np.int64) if parts else np.zeros((0, 3), np.int64)

    def close(self) -> None:
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder = None

    # -- checkpoints: the pages' content goes into the checkpoint ----------------------------------
    def state_dict(self) -> dict:
        return {"pages": {key: (page, self.read(key, remove=False)) for key, page in self._pages.items()},
                "written": self._written}

    def load_state_dict(self, state: dict) -> None:
        self._folder = getattr(self, "_folder", None)  # a checkpoint's own copy is built without __init__
        self.close()
        self._pages = {}
        for key, (page, content) in state["pages"].items():
            self._store(key, content, page)
        self._written = state["written"]
