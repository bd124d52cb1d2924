"""The length of a unit two-view translation, from depths the tracker already trusts.

Triangulating matches with a unit translation gives depths that are the true ones divided by the
unknown scale; any trusted depth of the same points (a metric depth map, or the structure the
tracker triangulated in the previous pair) gives that scale as a ratio per point. Ratios of mismatches,
moving objects and near-degenerate triangulations are wild, so the fit is a robust consensus
rather than a mean (DF-VO fits the ratios by RANSAC).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ScaleSettings:
    """The fit of a unit translation's length to the prior depth (``tracker.scale``)."""

    min_row: float = 0.3  # only keypoints below this fraction of the image height
    min_depth_m: float = 0.0  # prior depth range (m): from this
    max_depth_m: float = 100.0  # ... up to this
    min_points: int = 10  # fewer consistent points means the fit failed (-> PnP)
    threshold: float = 0.1  # relative depth-ratio tolerance of an inlier

@dataclass(frozen=True)
class ScaleFit:
    scale: float  # multiply the unit translation (and the triangulated points) by this
    n_points: int  # ratios offered
    n_inliers: int  # ratios within the threshold of the scale


def fit_scale(
    triangulated: np.ndarray, prior: np.ndarray, threshold: float = 0.1, min_points: int = 10
) -> ScaleFit | None:
    """Scale ``s`` with ``s * triangulated ~ prior`` ([N] positive depths each); None below ``min_points``.

    RANSAC with one-point hypotheses, done exhaustively: in log space every hypothesis is a window
    of width ``2 log(1 + threshold)`` over the sorted ratios, so the window holding most ratios is
    the maximum-consensus answer (exact and deterministic, O(N log N)). The scale is the median of
    its inliers.
    """
    ok = np.isfinite(triangulated) & np.isfinite(prior) & (triangulated > 0) & (prior > 0)
    if ok.sum() < min_points:
        return None
    log_ratio = np.sort(np.log(prior[ok]) - np.log(triangulated[ok]))  # [N]
    width = 2.0 * np.log1p(threshold)
    ends = np.searchsorted(log_ratio, log_ratio + width, side="right")  # [N] window i holds i..ends[i]-1
    counts = ends - np.arange(len(log_ratio))
    best = int(np.argmax(counts))
    inliers = log_ratio[best:ends[best]]
    if len(inliers) < min_points:
        return None
    return ScaleFit(float(np.exp(np.median(inliers))), int(ok.sum()), len(inliers))


def depth_at(depth: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """[N] depth-map values at pixels [N, 2] (nearest pixel; 0 outside the image)."""
    h, w = depth.shape
    u = np.rint(pts[:, 0]).astype(np.int64)
    v = np.rint(pts[:, 1]).astype(np.int64)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    out = np.zeros(len(pts), dtype=np.float64)
    out[inside] = depth[v[inside], u[inside]]
    return np.where(np.isfinite(out), out, 0.0)

