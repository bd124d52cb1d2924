"""The data that flows between giga's components, in one place.

Small frozen dataclasses; shapes in the comments. Poses are ``world_T_cam`` 4x4 float64 numpy
arrays (see ``giga.geometry``); images and depth live on the host as numpy arrays, and only the
map and renderer side (``Gaussians``, ``RenderOutput``) holds torch tensors. This module imports
no torch so that datasets, evaluation and the CLI stay light.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:  # torch only for annotations
    import torch


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of an image of ``width`` x ``height`` pixels."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        values = (self.fx, self.fy, self.cx, self.cy)
        if not all(np.isfinite(v) for v in values) or self.fx <= 0 or self.fy <= 0:
            raise ValueError(f"intrinsics need finite positive focal lengths, got {values}")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"intrinsics need a positive image size, got {self.width}x{self.height}")

    @property
    def K(self) -> np.ndarray:
        """The 3x3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_K(cls, K: np.ndarray, width: int, height: int) -> Intrinsics:
        return cls(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]), int(width), int(height))

    def scaled(self, width: int, height: int) -> Intrinsics:
        """The intrinsics of the same camera resampled to ``width`` x ``height``."""
        sx, sy = width / self.width, height / self.height
        return Intrinsics(self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy, width, height)

    def cropped(self, left: int, top: int, width: int, height: int) -> Intrinsics:
        return Intrinsics(self.fx, self.fy, self.cx - left, self.cy - top, width, height)


@dataclass(frozen=True)
class Frame:
    """One image of a sequence, with what the dataset knows about it."""

    index: int  # position in the (strided) sequence, 0-based
    timestamp: float  # seconds
    image: np.ndarray  # [H, W, 3] uint8 RGB
    intrinsics: Intrinsics
    gt_pose: np.ndarray | None = None  # [4, 4] world_T_cam, float64
    gt_depth: np.ndarray | None = None  # [H, W] float32 metres, 0 where unknown
    source: str = ""  # file (or file#frame) the image came from

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        return int(self.image.shape[1])


@dataclass(frozen=True)
class DepthPrediction:
    """A depth map for one frame, from a network, the dataset or the tracker."""

    depth: np.ndarray  # [H, W] float32 metres (or tracker units when not metric), 0 = invalid
    is_metric: bool = True
    confidence: np.ndarray | None = None  # [H, W] float32 in [0, 1]
    intrinsics: Intrinsics | None = None  # predicted intrinsics, for models that estimate them
    source: str = ""  # name of the model or "gt"

    def valid_mask(self) -> np.ndarray:
        """[H, W] bool: finite, positive depth."""
        return np.isfinite(self.depth) & (self.depth > 0)


class RenderAt(Protocol):
    """The map rendered from ``pose`` [4, 4] world_T_cam with ``intrinsics``."""

    def __call__(self, pose: np.ndarray, intrinsics: Intrinsics) -> RenderOutput: ...


class GaussiansAt(Protocol):
    """The map's Gaussians seen from ``pose`` with ``intrinsics``, detached from its parameters."""

    def __call__(self, pose: np.ndarray, intrinsics: Intrinsics) -> Gaussians: ...


class Rasterize(Protocol):
    """The run's renderer: ``gaussians`` drawn from ``camera``, differentiable."""

    def __call__(self, gaussians: Gaussians, camera: Camera) -> RenderOutput: ...


@dataclass(frozen=True)
class TrackingContext:
    """What the orchestrator tells a tracker about the past, in the current (corrected) frame.

    The orchestrator owns the poses: after a loop correction the tracker sees the corrected ones
    here, so it keeps no absolute pose of its own that could go stale.
    """

    previous_pose: np.ndarray | None = None  # [4, 4] world_T_cam of the previous frame
    keyframe_pose: np.ndarray | None = None  # [4, 4] world_T_cam of the last keyframe
    keyframe_index: int | None = None  # frame index of the last keyframe
    render: RenderAt | None = None  # the map rendered from a pose, when a map exists
    # For trackers that differentiate through the renderer (photometric): the map's Gaussians seen
    # from a pose, detached, and the renderer itself. Both None without map and renderer.
    gaussians: GaussiansAt | None = None
    rasterize: Rasterize | None = None


@dataclass(frozen=True)
class TrackResult:
    """The tracker's answer for one frame."""

    pose: np.ndarray  # [4, 4] world_T_cam, float64
    is_keyframe: bool
    tracking_lost: bool = False
    landmarks: np.ndarray | None = None  # [N, 3] triangulated points in this camera's frame
    diagnostics: Mapping[str, Any] = field(default_factory=dict)  # matches, inliers, model, ...
    # world_T_cam of earlier frames the tracker re-estimated (frame index -> [4, 4]), e.g. by smoothing
    revised: Mapping[int, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class Keyframe:
    """A frame the system keeps: the unit of mapping, loop closure and pose optimisation."""

    id: int  # 0-based keyframe number
    frame: Frame
    pose: np.ndarray  # [4, 4] world_T_cam at the time it was made
    depth: DepthPrediction | None
    track: TrackResult

    def with_pose(self, pose: np.ndarray) -> Keyframe:
        return replace(self, pose=pose)


@dataclass(frozen=True)
class LoopCandidate:
    """A proposed revisit: keyframe ``query_id`` sees the place of keyframe ``match_id``."""

    query_id: int
    match_id: int
    score: float
    match_T_query: np.ndarray | None = None  # [4, 4] relative Sim(3), None until verified
    inliers: int = 0


@dataclass(frozen=True)
class PoseUpdates:
    """New world poses for keyframes after an optimisation; the old ones for map transfer."""

    keyframe_ids: tuple[int, ...]
    old_poses: np.ndarray  # [N, 4, 4] world_T_cam before
    new_poses: np.ndarray  # [N, 4, 4] world_T_cam (Sim(3) allowed) after

    def __len__(self) -> int:
        return len(self.keyframe_ids)

    def corrections(self) -> np.ndarray:
        """[N, 4, 4] ``T_new @ inv(T_old)``: what moves a point made by each keyframe."""
        from giga.geometry import inverse

        return np.stack([n @ inverse(o) for n, o in zip(self.new_poses, self.old_poses, strict=True)])


@dataclass(frozen=True)
class Camera:
    """A view to render: pose and intrinsics (the image size is in the intrinsics)."""

    world_T_cam: np.ndarray  # [4, 4]
    intrinsics: Intrinsics


@dataclass(frozen=True)
class Gaussians:
    """Decoded 3D Gaussians ready for rasterisation (torch tensors on one device)."""

    means: torch.Tensor  # [N, 3] world
    quats: torch.Tensor  # [N, 4] (w, x, y, z), normalised
    scales: torch.Tensor  # [N, 3] metres (not log)
    opacities: torch.Tensor  # [N] in (0, 1]
    colors: torch.Tensor  # [N, 3] RGB in [0, 1]

    def __len__(self) -> int:
        return int(self.means.shape[0])


@dataclass(frozen=True)
class RenderOutput:
    """What a renderer returns for one view."""

    color: torch.Tensor  # [H, W, 3] in [0, 1]
    depth: torch.Tensor  # [H, W] alpha-weighted depth, metres
    alpha: torch.Tensor  # [H, W] accumulated opacity
    n_gaussians: int = 0  # Gaussians that reached the rasteriser
