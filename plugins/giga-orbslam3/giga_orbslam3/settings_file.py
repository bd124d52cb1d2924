"""The ORB-SLAM3 settings file (OpenCV YAML, format 1.0) for a pinhole camera and ORB extractor settings."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from giga.types import Intrinsics


@dataclass(frozen=True)
class OrbExtractor:
    """ORB-SLAM3's feature settings (``tracker.orb``); defaults are its KITTI settings."""

    n_features: int = 2000  # ORB features per image
    scale_factor: float = 1.2  # scale between pyramid levels
    n_levels: int = 8  # pyramid levels (fewer where the image is too small for them all)
    ini_fast: int = 20  # FAST threshold per grid cell, lowered to min_fast where a cell finds no corner
    min_fast: int = 7  # FAST threshold of the cells that find no corner at ini_fast

    def __post_init__(self) -> None:
        fast_ok = 0 < self.min_fast <= self.ini_fast
        if self.n_features < 100 or self.scale_factor <= 1 or self.n_levels < 1 or not fast_ok:
            raise ValueError(f"tracker.orb needs n_features >= 100, scale_factor > 1, n_levels >= 1 and "
                             f"0 < min_fast <= ini_fast, got {self}")


#: ORB-SLAM3's extractor leaves a 16 px border and works in 35 px cells: a pyramid level whose
#: shorter side is below this crashes it, so small images are enlarged and the pyramid cut short.
MIN_LEVEL_SIDE = 70


def pyramid(width: int, height: int, orb: OrbExtractor) -> tuple[int, int, int]:
    """(width, height, levels) ORB-SLAM3 works at: enlarged when too small, as many levels as fit."""
    grow = max(1.0, MIN_LEVEL_SIDE / min(width, height))
    width, height = math.ceil(width * grow), math.ceil(height * grow)
    fit = 1 + int(math.floor(math.log(min(width, height) / MIN_LEVEL_SIDE) / math.log(orb.scale_factor)))
    return width, height, max(1, min(orb.n_levels, fit))


def write_settings(path: Path, intrinsics: Intrinsics, fps: float, orb: OrbExtractor) -> Path:
    """Write the monocular settings ORB-SLAM3 reads for images of ``intrinsics`` (undistorted)."""
    width, height, levels = pyramid(intrinsics.width, intrinsics.height, orb)
    resize = [f"Camera.newWidth: {width}", f"Camera.newHeight: {height}"] if width != intrinsics.width else []
    lines = [
        "%YAML:1.0",
        'File.version: "1.0"',
        'Camera.type: "PinHole"',
        f"Camera1.fx: {intrinsics.fx:.6f}",
        f"Camera1.fy: {intrinsics.fy:.6f}",
        f"Camera1.cx: {intrinsics.cx:.6f}",
        f"Camera1.cy: {intrinsics.cy:.6f}",
        *(f"Camera1.{k}: 0.0" for k in ("k1", "k2", "p1", "p2")),  # giga's frames are undistorted
        f"Camera.width: {intrinsics.width}",
        f"Camera.height: {intrinsics.height}",
        *resize,  # pyorbslam3 resizes each image to this, ORB-SLAM3 scales the calibration
        f"Camera.fps: {fps:g}",
        "Camera.RGB: 1",
        f"ORBextractor.nFeatures: {orb.n_features}",
        f"ORBextractor.scaleFactor: {orb.scale_factor:g}",
        f"ORBextractor.nLevels: {levels}",
        f"ORBextractor.iniThFAST: {orb.ini_fast}",
        f"ORBextractor.minThFAST: {orb.min_fast}",
        # Read even with the viewer off.
        "Viewer.KeyFrameSize: 0.1", "Viewer.KeyFrameLineWidth: 1.0", "Viewer.GraphLineWidth: 1.0",
        "Viewer.PointSize: 2.0", "Viewer.CameraSize: 0.15", "Viewer.CameraLineWidth: 2.0",
        "Viewer.ViewpointX: 0.0", "Viewer.ViewpointY: -10.0", "Viewer.ViewpointZ: -0.1", "Viewer.ViewpointF: 2000.0",
    ]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return path
