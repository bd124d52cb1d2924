"""The photometric tracker's figures for one frame (its columns of frames.jsonl)."""

from __future__ import annotations

from dataclasses import dataclass

from giga.tracker.diagnostics import Diagnostics


@dataclass(slots=True)
class PhotometricDiagnostics(Diagnostics):
    """``model``: "init" | "photometric" | "lost"."""

    iterations: int | None = None  # optimisation steps taken
    loss_initial: float | None = None  # the tracking loss at the predicted pose and at the pose found
    loss: float | None = None
    overlap: float | None = None  # share of the view the map covers at the pose found
    median_depth: float | None = None  # of the render there (else of the depth prior)
    keyframe_reason: str | None = None  # why the frame is a keyframe: "first" | "translation" | "overlap" | "interval"
