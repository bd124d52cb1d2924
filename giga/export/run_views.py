"""What every export is made of: a run folder's camera, its posed frames with their images, its map.

Poses are the run's final ones (``trajectory.txt``, loop corrections applied); each frame's image is
the file it was read from (``frames.jsonl``'s ``source``) or, for a frame that came from no file, the
copy the run kept (``keyframe_images/``). Nothing in the folder is executed: its Hydra config is
never read.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from giga.callbacks.keyframe_images import keyframe_image_path
from giga.errors import DatasetError
from giga.eval.journal import FRAMES, frame_lines
from giga.eval.run_camera import read_intrinsics
from giga.eval.run_folder import frame_indices, read_run
from giga.types import Intrinsics

FRAME_CHOICES = ("keyframes", "all")


@dataclass(frozen=True)
class PosedImage:
    index: int  # the frame's index in the run
    timestamp: float
    world_T_cam: np.ndarray  # [4, 4] in giga's world
    image: Path  # the image file the frame was tracked on


@dataclass(frozen=True)
class RunViews:
    camera: Intrinsics
    views: list[PosedImage]


def read_views(run_dir: str | Path, frames: str = "keyframes") -> RunViews:
    """The camera and the posed ``frames`` (keyframes | all) of ``run_dir``, each with its image file."""
    if frames not in FRAME_CHOICES:
        raise ValueError(f"frames must be keyframes or all, got {frames!r}")
    run_dir = Path(run_dir)
    camera = read_intrinsics(run_dir)
    stamps, poses, _, keyframe_mask = read_run(run_dir)
    lines = frame_lines(run_dir)
    if not lines:
        raise DatasetError(f"{run_dir / FRAMES} holds no frame: export a run folder giga wrote")
    rows = frame_indices(np.array([line["timestamp"] for line in lines], np.float64), stamps, run_dir / FRAMES)
    chosen = np.flatnonzero(keyframe_mask) if frames == "keyframes" else np.arange(len(stamps))
    views = []
    for i in chosen:
        line = lines[rows[i]]
        views.append(PosedImage(int(line["index"]), float(stamps[i]), poses[i], _image_of(run_dir, line)))
    return RunViews(camera, views)


def _image_of(run_dir: Path, line: dict) -> Path:
    source = Path(line.get("source") or "")
    if line.get("source") and source.is_file():
        return source
    kept = keyframe_image_path(run_dir, line["index"])
    if kept.is_file():
        return kept
    if line.get("source") and "#" not in line["source"]:  # "file#frame": a video's frame, a generated one
        raise DatasetError(f"frame {line['index']}'s image {source} is not found: export on the machine that "
                           "holds the dataset, at the same path")
    raise DatasetError(f"frame {line['index']} came from no image file and {kept} is missing: only keyframes are "
                       "kept (run with output.keyframe_images=true and export --frames keyframes)")


def copy_images(views: list[PosedImage], camera: Intrinsics, folder: Path) -> list[str]:
    """Put each view's image into ``folder`` at the camera's size; the file names, in order.

    A file already at that size is copied as it is; another is read and resized (a dataset read at a
    smaller size than its files).
    """
    folder.mkdir(parents=True, exist_ok=True)
    names = []
    for view in views:
        name = f"{view.index:06d}{view.image.suffix.lower() or '.png'}"
        image = cv2.imread(str(view.image), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise DatasetError(f"{view.image} is not an image OpenCV can read")
        if image.shape[:2] == (camera.height, camera.width):
            shutil.copyfile(view.image, folder / name)
        else:
            resized = cv2.resize(image, (camera.width, camera.height), interpolation=cv2.INTER_AREA)
            if not cv2.imwrite(str(folder / name), resized):
                raise OSError(f"could not write {folder / name}")
        names.append(name)
    return names


def map_points(run_dir: str | Path, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """(xyz [N, 3] float64, rgb [N, 3] uint8) of the map's most opaque Gaussians, at most ``max_points``;
    empty without ``map.ply`` (a run without a map)."""
    path = Path(run_dir) / "map.ply"
    if not path.is_file():
        return np.zeros((0, 3)), np.zeros((0, 3), np.uint8)
    gaussians = load_splats(path)
    keep = most_opaque(gaussians, max_points)
    xyz = gaussians.means.numpy()[keep].astype(np.float64)
    rgb = np.clip(np.round(gaussians.colors.numpy()[keep] * 255), 0, 255).astype(np.uint8)
    return xyz, rgb


def most_opaque(gaussians, n: int) -> np.ndarray:
    """Indices of the ``n`` most opaque of ``gaussians`` (all of them when fewer), most opaque first."""
    return np.argsort(-gaussians.opacities.detach().cpu().numpy(), kind="stable")[:n]


def load_splats(path: Path):
    """The Gaussians of a 3DGS PLY, or a DatasetError naming the file."""
    from giga.map.ply import load_ply

    try:
        return load_ply(str(path))
    except (ValueError, OSError) as e:
        raise DatasetError(f"{path} is not a map giga can read ({e}): export a run saved with output.save_map=true") \
            from None
