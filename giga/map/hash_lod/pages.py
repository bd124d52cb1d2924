"""Anchors that left memory: pages on disk, each a compact region of the map with its Adam state.

A long drive leaves most of its map behind it. Beyond a budget of anchors in memory, the anchors
farthest from the cameras at work go to disk, one page per cell of space, with everything needed to
take them back as they were: their rows of every parameter with moments and step counts, their
points, levels and creating keyframes, and those keyframes' poses at that moment. Only the points,
levels and creating keyframes stay in memory (40 bytes an anchor, against kilobytes with the Adam
state): a page comes back when a camera comes near one of its points, and the map adds no anchor
in a voxel a page's points hold. A loop correction moves those points at once (``follow``) and the
anchors themselves when the page comes back, from the poses it remembers (``HashLoDMap``).

In a run's spill folder (``use_folder``) a checkpoint refers to the pages' files instead of
copying them, and a page read back stays on disk until a later checkpoint no longer needs it; in a
temporary folder of their own (a map used outside a run) a checkpoint holds the pages whole.
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from giga.atomic import replacing
from giga.checkpoint import CheckpointError, Stateful


@dataclass(frozen=True)
class Paging:
    """A budget of anchors in memory (``map.pages``; not the paper's, which keeps every anchor)."""

    # anchors kept in memory (None: all, the paper); beyond, the farthest go to disk
    resident_anchors: int | None = None
    # ... but only those farther than this (m) from every camera at work; back within half (on a drive that
    # keeps to a smaller area, less: docs/benchmarks.md, "Memory along a long drive")
    distance: float = 400.0

    def __post_init__(self) -> None:
        if (self.resident_anchors is not None and self.resident_anchors < 1) or self.distance <= 0:
            raise ValueError(f"resident_anchors must be >= 1 or null (all in memory) and distance > 0, got "
                             f"{self.resident_anchors} and {self.distance}")


@dataclass
class Page:
    file: str  # name in the pages folder
    points: np.ndarray  # [n, 3] float64 anchor points, following loop corrections
    levels: np.ndarray  # [n] int64 level of each
    keyframe_ids: np.ndarray  # [n] int64 creating keyframe of each


class AnchorPages(Stateful):
    """Pages of anchors in a folder: a temporary one (removed by ``close``) or the run's (``use_folder``)."""

    STATE = ("_pages", "_written")
    TRANSIENT = ("_folder", "_temporary", "_checkpointed", "_released", "_released_before", "_box", "_boxes")

    def __init__(self):
        self._pages: dict[int, Page] = {}
        self._written = 0  # pages written so far: names are never reused
        self._folder: Path | None = None
        self._temporary = True
        # In the run's folder, what checkpoints refer to: the files of the latest one, those read back
        # since it (it needs them), and those read back before it (the one before needs them).
        self._checkpointed: set[str] = set()
        self._released: list[str] = []
        self._released_before: list[str] = []
        # For ``near``: each page's bounding box [2, 3] (its points move only with a loop correction),
        # and all of them stacked (keys, low, high [p, 3]), remade when a page comes or goes.
        self._box: dict[int, np.ndarray] = {}
        self._boxes: tuple[list[int], np.ndarray, np.ndarray] | None = None

    def use_folder(self, folder: str | Path) -> None:
        """Write the pages into ``folder`` (the run's spill folder, kept with its checkpoint), not a
        temporary one; before the first page."""
        if self._written:
            raise RuntimeError("use_folder must come before the first page is written")
        self._folder, self._temporary = Path(folder), False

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
        self._folder.mkdir(parents=True, exist_ok=True)
        with replacing(self._folder / page.file) as tmp:
            torch.save({k: v.detach().cpu() for k, v in content.items()}, tmp)
        self._pages[key] = page
        self._changed(key)

    def follow(self, ids: np.ndarray, corrections: np.ndarray) -> None:
        """Move the points of the anchors made by keyframes ``ids`` [u] by their ``corrections``
        [u, 4, 4] (T_new T_old^-1)."""
        order = np.argsort(ids)
        ids = np.asarray(ids)[order]
        for key, page in self._pages.items():
            at = np.minimum(np.searchsorted(ids, page.keyframe_ids), len(ids) - 1)
            moved = ids[at] == page.keyframe_ids
            if moved.any():
                T = corrections[order[at[moved]]]
                page.points[moved] = np.einsum("bij,bj->bi", T[:, :3, :3], page.points[moved]) + T[:, :3, 3]
                self._changed(key)

    def near(self, centres: np.ndarray, radius: float) -> list[int]:
        """Pages with a point within ``radius`` of any of ``centres`` [m, 3]. The pages' bounding boxes
        are tested all at once, so that a drive that has left thousands of pages behind checks only
        those within reach point by point."""
        c = np.asarray(centres, np.float64).reshape(-1, 3)
        if not self._pages:
            return []
        if self._boxes is None:
            keys = list(self._pages)
            boxes = np.stack([self._box_of(k) for k in keys])
            self._boxes = (keys, boxes[:, 0], boxes[:, 1])
        keys, low, high = self._boxes
        gap = np.maximum(np.maximum(low[:, None] - c[None], c[None] - high[:, None]), 0.0)  # [p, m, 3]
        reach = ((gap ** 2).sum(axis=2) <= radius * radius).any(axis=1)
        return [key for key, hit in zip(keys, reach.tolist(), strict=True) if hit and
                (((self._pages[key].points[:, None, :] - c[None]) ** 2).sum(axis=2) <= radius * radius).any()]

    def _changed(self, key: int) -> None:
        """Page ``key`` came, went or moved: its box and the stacked boxes are remade when next needed."""
        self._box.pop(key, None)
        self._boxes = None

    def _box_of(self, key: int) -> np.ndarray:
        if key not in self._box:
            points = self._pages[key].points
            self._box[key] = np.stack([points.min(axis=0), points.max(axis=0)])
        return self._box[key]

    def read(self, key: int, remove: bool = True) -> dict[str, torch.Tensor]:
        """The content of page ``key``; with ``remove`` the page is gone from disk and from the list."""
        path = self._folder / self._pages[key].file
        content = torch.load(path, weights_only=True)
        if remove:
            del self._pages[key]
            self._changed(key)
            if path.name in self._checkpointed:
                self._released.append(path.name)
            else:
                path.unlink()
        return content

    def keys(self) -> list[int]:
        return list(self._pages)

    def files(self) -> list[Path]:
        """The pages' files."""
        return [self._folder / page.file for page in self._pages.values()]

    def voxels(self, level: int, size: float) -> np.ndarray:
        """[m, 3] voxels of side ``size`` that paged anchors of ``level`` hold (the map adds none there)."""
        parts = [page.points[page.levels == level] for page in self._pages.values()]
        return np.floor(np.concatenate(parts) / size).astype(np.int64) if parts else np.zeros((0, 3), np.int64)

    def close(self) -> None:
        """A temporary folder is removed; the run's stays, for its checkpoint (the run removes it)."""
        if self._folder is not None and self._temporary:
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder = None

    # -- checkpoints ---------------------------------------------------------------------------------
    def state_dict(self) -> dict:
        """The pages by file name in the run's folder, their content in a temporary one's.

        Called as a checkpoint is about to be written, so the one before is whole on disk: the
        files only the one before that needed can go."""
        if self._temporary:
            return {"pages": {key: (page, self.read(key, remove=False)) for key, page in self._pages.items()},
                    "written": self._written}
        for name in self._released_before:
            (self._folder / name).unlink(missing_ok=True)
        self._released_before, self._released = self._released, []
        self._checkpointed = {page.file for page in self._pages.values()}
        return {"pages": dict(self._pages), "written": self._written}

    def load_state_dict(self, state: dict) -> None:
        self.close()
        self._pages, self._box, self._boxes = {}, {}, None
        for key, value in state["pages"].items():
            if isinstance(value, Page):  # a file in the run's folder
                if self._temporary or not (self._folder / value.file).is_file():
                    where = "no run folder" if self._temporary else self._folder
                    raise CheckpointError(f"the checkpoint's map page {value.file} is not in {where}: resume the "
                                          "run with `giga resume=RUN_DIR`, whose spill/ folder holds its pages")
                self._pages[key] = value
            else:
                self._store(key, value[1], value[0])
        self._checkpointed = {page.file for page in self._pages.values()}
        self._released, self._released_before = [], []
        self._written = state["written"]
