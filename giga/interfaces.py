"""The six component interfaces of giga.

A component is a class implementing one of these, named by ``_target_`` in a config of its group
(``conf/tracker/*.yaml`` and so on). Components never hold references to each other: the
orchestrator (``giga.pipeline``) calls them in one direction per frame and passes what each needs.
``giga.testing.contracts`` has a contract test base class per interface that every implementation,
built-in or third party, should pass.

Constructors must be cheap and side-effect free apart from loading what the component needs
(weights, vocabularies). A tracker, map, loop detector or backend that can be continued from a
checkpoint (``giga resume=RUN_DIR``) is also ``giga.checkpoint.Stateful``, naming what changes as
it runs; without it a run keeps no checkpoints. Depth models and renderers keep nothing between
calls. A component that cannot run on this machine raises
``giga.errors.ComponentUnavailable`` from its constructor, naming a fallback option when one exists.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from giga.types import (
    Camera,
    DepthPrediction,
    Frame,
    Gaussians,
    Keyframe,
    LoopCandidate,
    PoseUpdates,
    RenderOutput,
    TrackingContext,
    TrackResult,
)


class Component:
    """What every component shares: a name for the run summary and a clean shutdown."""

    #: Dataset capabilities this component needs ("gt_poses", "gt_depth"); checked before frame 0.
    requires: frozenset[str] = frozenset()

    def describe(self) -> str:
        """The fully qualified class name recorded in ``metrics.json``."""
        cls = type(self)
        return f"{cls.__module__}.{cls.__qualname__}"

    def keep_files_in(self, folder: Path) -> None:
        """Write the files made while running (what leaves memory) under ``folder``: the run's, kept
        with its checkpoint until the run completes, so a checkpoint may refer to them. Called
        before the first frame; a component that writes none ignores it."""

    def close(self) -> None:
        """Release threads, processes and files. Called once at the end of a run, even on error."""


class DepthModel(Component, ABC):
    """Predicts a depth map for a frame (metric where the model is metric)."""

    #: True when the predictions are in metres.
    is_metric: bool = True

    @abstractmethod
    def predict(self, frame: Frame) -> DepthPrediction | None:
        """Depth for ``frame`` at the frame's resolution, or None when this model gives none."""


class Tracker(Component, ABC):
    """Estimates the pose of each frame and decides which frames become keyframes."""

    @abstractmethod
    def track(self, frame: Frame, depth: DepthPrediction | None, context: TrackingContext) -> TrackResult:
        """Pose of ``frame`` (world_T_cam) given its depth and the orchestrator's past poses.

        Must never return a non-finite pose: when tracking fails, return a prediction with
        ``tracking_lost=True``. Earlier frames it has re-estimated go in ``TrackResult.revised``.
        """


class Renderer(Component, ABC):
    """Rasterises decoded Gaussians into colour, depth and alpha. Differentiable."""

    @abstractmethod
    def render(
        self, gaussians: Gaussians, camera: Camera, background: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> RenderOutput:
        """Render ``gaussians`` from ``camera`` at the intrinsics' image size."""


class MapRepresentation(Component, ABC):
    """The scene model: grows from keyframes, is optimised against them, follows pose updates."""

    @abstractmethod
    def insert(self, keyframe: Keyframe) -> None:
        """Expand the map from a new keyframe (its depth, or the tracker's landmarks)."""

    @abstractmethod
    def optimize(self, keyframes: Sequence[Keyframe], renderer: Renderer) -> dict[str, Any]:
        """Refine the map against ``keyframes`` (a window chosen by the orchestrator).

        Returns loss figures for logging.
        """

    @abstractmethod
    def apply_pose_updates(self, updates: PoseUpdates) -> None:
        """Move what each keyframe created by that keyframe's pose correction."""

    @abstractmethod
    def gaussians_for(self, camera: Camera) -> Gaussians:
        """The decoded Gaussians seen from ``camera`` (level-of-detail selection happens here)."""

    def refine(self, keyframes: Sequence[Keyframe], renderer: Renderer) -> dict[str, Any]:
        """Once, after the sequence (and its last loop correction): a final refinement against every
        keyframe. Returns figures for ``metrics.json`` ({} when the map has none or it is off)."""
        return {}

    @abstractmethod
    def stats(self) -> dict[str, Any]:
        """Size figures for progress and ``metrics.json`` (anchors, Gaussians, ...)."""

    def save(self, path: str) -> None:
        """Write the map to ``path`` (a 3DGS PLY for Gaussian maps)."""
        raise NotImplementedError(f"{self.describe()} cannot be saved")


class LoopDetector(Component, ABC):
    """Finds places the camera has seen before."""

    @abstractmethod
    def add_keyframe(self, keyframe: Keyframe) -> list[LoopCandidate]:
        """Query ``keyframe`` against the past, then add it to the database.

        Returns verified candidates (with ``match_T_query`` set) ready for the backend.
        """

    def drain(self) -> list[LoopCandidate]:
        """Wait for detection still running in the background; return the candidates it verified since."""
        return []

    def matched_pixels(self, query_id: int, match_id: int) -> tuple[np.ndarray, np.ndarray] | None:
        """The pixels [n, 2] of query and match that verified the loop between two keyframes, for its
        picture; None when the detector keeps none."""
        return None


class Backend(Component, ABC):
    """Optimises keyframe poses over odometry and loop constraints."""

    @abstractmethod
    def add_keyframe(self, keyframe: Keyframe) -> None:
        """Add a keyframe; the odometry edge to the previous one comes from their poses."""

    @abstractmethod
    def add_loop(self, candidate: LoopCandidate) -> None:
        """Add a verified loop constraint."""

    @abstractmethod
    def optimize(self) -> PoseUpdates | None:
        """Optimise when there is something new to optimise; None when nothing changed."""


#: The config group of each interface, in pipeline order.
INTERFACES: dict[str, type[Component]] = {
    "depth": DepthModel,
    "tracker": Tracker,
    "map": MapRepresentation,
    "renderer": Renderer,
    "loop": LoopDetector,
    "backend": Backend,
}
