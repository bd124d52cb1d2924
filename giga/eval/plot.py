"""Top view of a trajectory as a PNG (matplotlib's Agg canvas, no pyplot state)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from giga.atomic import replacing


def plot_trajectory(
    path: str | Path,
    est_xyz: np.ndarray,
    gt_xyz: np.ndarray | None = None,
    keyframe_xyz: np.ndarray | None = None,
    title: str = "",
) -> None:
    """Write a top view (x against z: camera y points down) of est_xyz [N, 3], gt_xyz [N, 3] and
    keyframe_xyz [K, 3] world positions to the PNG ``path``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 7), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    est_xyz = np.asarray(est_xyz, dtype=np.float64)
    _top_view(ax, est_xyz, gt_xyz, linewidth=1.2)
    if keyframe_xyz is not None and len(keyframe_xyz):
        keyframe_xyz = np.asarray(keyframe_xyz, dtype=np.float64)
        ax.scatter(keyframe_xyz[:, 0], keyframe_xyz[:, 2], s=6, color="tab:orange", label="keyframes", zorder=3)
    if len(est_xyz):
        ax.scatter(est_xyz[:1, 0], est_xyz[:1, 2], s=60, marker="*", color="tab:green", label="start", zorder=4)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.legend(loc="best")
    if title:
        ax.set_title(title)
    with replacing(path) as tmp:
        fig.savefig(tmp, bbox_inches="tight")


def plot_trajectory_panels(path: str | Path, panels: list[tuple[str, np.ndarray, np.ndarray | None]]) -> None:
    """One picture of several runs: a top view per ``(title, est_xyz [N, 3], gt_xyz [N, 3] or None)``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    columns = min(4, len(panels))
    rows = -(-len(panels) // columns)
    fig = Figure(figsize=(3.6 * columns, 3.6 * rows), dpi=100)
    FigureCanvasAgg(fig)
    for i, (title, est_xyz, gt_xyz) in enumerate(panels):
        ax = fig.add_subplot(rows, columns, i + 1)
        _top_view(ax, est_xyz, gt_xyz, linewidth=1.0)
        ax.set_title(title, fontsize="small")
        if i == 0:
            ax.legend(loc="best", fontsize="x-small")
    fig.tight_layout()
    with replacing(path) as tmp:
        fig.savefig(tmp)


def _top_view(ax, est_xyz: np.ndarray, gt_xyz: np.ndarray | None, linewidth: float) -> None:
    """The estimate (and the ground truth, dashed) seen from above: x against z, equal scales."""
    if gt_xyz is not None:
        gt_xyz = np.asarray(gt_xyz, dtype=np.float64)
        ax.plot(gt_xyz[:, 0], gt_xyz[:, 2], color="0.55", linestyle="--", linewidth=linewidth, label="ground truth")
    ax.plot(est_xyz[:, 0], est_xyz[:, 2], color="tab:blue", linewidth=linewidth, label="estimate")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, linewidth=0.3)
