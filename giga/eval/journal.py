"""Every frame's pose from a run's journal (``frames.jsonl``, ``keyframe_updates.jsonl``).

The journal is written as the run goes (``giga.callbacks.journal``), so this is how the trajectory
of a run that never reached its end (killed, out of memory, the machine lost) is recovered: each
frame's pose relative to its keyframe, each keyframe's pose as it was when the frame was written,
and the backend's corrections replayed in the order they happened.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from giga.errors import DatasetError

FRAMES = "frames.jsonl"
KEYFRAME_UPDATES = "keyframe_updates.jsonl"


@dataclass(frozen=True)
class JournalTrajectory:
    timestamps: np.ndarray  # [N]
    poses: np.ndarray  # [N, 4, 4] world_T_cam, with every correction applied
    gt: np.ndarray | None  # [N, 4, 4] where every frame has a true pose
    keyframe_mask: np.ndarray  # [N] bool


def pose_row(pose: np.ndarray) -> list[float]:
    """The 12 numbers of a [4, 4] pose's top three rows, row by row, as the journal holds a pose."""
    return [float(v) for v in np.asarray(pose, np.float64)[:3, :4].reshape(12)]


def _pose(row: list[float]) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :4] = np.asarray(row, np.float64).reshape(3, 4)
    return pose


def _lines(path: Path) -> list[dict]:
    """The JSON lines of ``path``; a torn last line (the process died mid-write) is left out."""
    if not path.is_file():
        return []
    text = path.read_text().splitlines()
    lines = []
    for number, line in enumerate(text, 1):
        try:
            lines.append(json.loads(line))
        except json.JSONDecodeError:
            if number == len(text):
                break
            raise DatasetError(f"{path}, line {number}, is not JSON: the journal is damaged; "
                               "rerun, or cut the file before that line") from None
    return lines


def frame_lines(run_dir: str | Path) -> list[dict]:
    """Each posed frame's last line in the journal of ``run_dir``, in the order the frames came."""
    frames: dict[int, dict] = {}
    for line in _lines(Path(run_dir) / FRAMES):
        if "ref_T_cam" in line:
            frames[line["index"]] = line
    return list(frames.values())


def read_journal(run_dir: str | Path) -> JournalTrajectory | None:
    """The trajectory the journal of ``run_dir`` holds; None when it has no posed frame."""
    run_dir = Path(run_dir)
    frame_lines = [line for line in _lines(run_dir / FRAMES) if "ref_T_cam" in line]
    if not frame_lines:
        return None
    updates = _lines(run_dir / KEYFRAME_UPDATES)
    keyframes: dict[int, np.ndarray] = {}
    frames: dict[int, dict] = {}  # index -> its last line, in order of first appearance
    pending = iter(updates)
    update = next(pending, None)
    for position, line in enumerate(frame_lines):
        while update is not None and update["after_frame"] <= position:
            _apply(update, keyframes)
            update = next(pending, None)
        if line.get("keyframe") and not line.get("revised"):
            keyframes[line["keyframe_id"]] = _pose(line["world_T_cam"])
        frames[line["index"]] = line
    while update is not None:
        _apply(update, keyframes)
        update = next(pending, None)
    lines = list(frames.values())
    poses = np.stack([keyframes[line["keyframe_id"]] @ _pose(line["ref_T_cam"]) for line in lines])
    gt = np.stack([_pose(line["gt_T_cam"]) for line in lines]) if all("gt_T_cam" in line for line in lines) else None
    return JournalTrajectory(np.array([line["timestamp"] for line in lines], np.float64), poses, gt,
                             np.array([bool(line.get("keyframe")) for line in lines]))


def _apply(update: dict, keyframes: dict[int, np.ndarray]) -> None:
    """A backend correction; a keyframe not yet in the journal gets its corrected pose from its own line."""
    for kf_id, row in zip(update["keyframe_ids"], update["world_T_cam"], strict=True):
        if kf_id in keyframes:
            keyframes[kf_id] = _pose(row)
