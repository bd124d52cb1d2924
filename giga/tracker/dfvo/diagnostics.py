"""The dfvo tracker's figures for one frame (its columns of frames.jsonl)."""

from __future__ import annotations

from dataclasses import dataclass

from giga.tracker.diagnostics import Diagnostics


@dataclass(slots=True)
class DFVODiagnostics(Diagnostics):
    """``model``: "init" | "E" | "H" | "PnP" | "stationary" | "low_parallax" | "initialising" |
    "predicted" | "lost" (see ``DFVOTracker``)."""

    n_keypoints: int = 0  # keypoints extracted from the frame
    n_matches: int = 0  # matches to the reference view
    n_inliers: int = 0  # inliers of the model that gave the pose
    n_model_inliers: int | None = None  # inliers of the two-view fit (E or H)
    parallax_px: float | None = None  # median displacement of the matches with the fitted rotation taken out
    scale: float | None = None  # the length given to E's unit translation
    scale_from: str | None = None  # "speed": the direction was measured, its length is the recent speed
    flow_px: float | None = None  # the keyframe gate's median optical flow from the last keyframe
    gric_e: float | None = None  # GRIC scores of the essential matrix and the homography (lower wins)
    gric_h: float | None = None
    match_noise_px: float | None = None  # the first pair's match noise, which decides sub-pixel refinement
    window_points: int | None = None  # the bundle-adjustment window at a window keyframe: points adjusted,
    window_outliers: int | None = None  # observations dropped,
    window_error_px: float | None = None  # median reprojection error after it,
    window_shift: float | None = None  # how far it moved the keyframe (tracker units)
    window_rejected: bool | None = None  # True: the adjustment contradicted the tracker's motion, not taken
    smoothed: int | None = None  # earlier frames the smoother re-estimated after the window's adjustment
    focal_scale: float | None = None  # the window's focal length over the calibration's
