"""giga's own components, registered through the same hooks as any third-party plugin."""

from __future__ import annotations

from giga.plugins import ComponentSpec, hookimpl


@hookimpl
def giga_config_search_paths() -> list[str]:
    return ["pkg://giga.conf"]


@hookimpl
def giga_components() -> list[ComponentSpec]:
    return [
        ComponentSpec("tracker", "giga.tracking.ground_truth.GroundTruthTracker",
                      "poses from the dataset's ground truth (mapping-only experiments)"),
        ComponentSpec("depth", "giga.depth.ground_truth.GroundTruthDepth",
                      "the dataset's own depth (synthetic, TUM, KITTI depth)"),
    ]
