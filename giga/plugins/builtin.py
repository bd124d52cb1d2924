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
        ComponentSpec("tracker", "giga.tracking.dfvo.tracker.DFVOTracker",
                      "DF-VO: E/H by GRIC, depth scale fit, PnP fallback (the paper's front end)"),
        ComponentSpec("tracker", "giga.tracking.photometric.tracker.PhotometricTracker",
                      "MonoGS-style pose optimisation against the rendered map"),
        ComponentSpec("depth", "giga.depth.ground_truth.GroundTruthDepth",
                      "the dataset's own depth (synthetic, TUM, KITTI depth)"),
        ComponentSpec("depth", "giga.depth.unidepth.UniDepth", "UniDepth V1/V2 metric depth (pinned revisions)"),
        ComponentSpec("depth", "giga.depth.depth_anything.DepthAnythingV2",
                      "Depth Anything V2 metric depth through transformers"),
        ComponentSpec("map", "giga.mapping.hash_lod.HashLoDMap", "the paper's hierarchical hash LoD anchor map"),
        ComponentSpec("map", "giga.mapping.gaussians.GaussianMap", "plain explicit 3D Gaussians (MonoGS-like)"),
        ComponentSpec("renderer", "giga.render.renderers.CpuRenderer", "native OpenMP rasteriser, forward+backward"),
        ComponentSpec("renderer", "giga.render.renderers.TorchRenderer", "pure-torch reference rasteriser (slow)"),
        ComponentSpec("renderer", "giga.render.renderers.GsplatRenderer", "gsplat CUDA rasterisation"),
        ComponentSpec("loop", "giga.loop.dbow.DBoWLoopDetector",
                      "ORB bag of words (DBoW2 scoring), geometric verification, background thread"),
        ComponentSpec("loop", "giga.loop.gt_proximity.GroundTruthProximity",
                      "loops from ground-truth poses (an oracle for ablations)"),
        ComponentSpec("backend", "giga.backend.sim3.Sim3Backend", "Sim(3) pose graph, giga's own LM"),
        ComponentSpec("backend", "giga.backend.gtsam_backend.GtsamBackend",
                      "the same Sim(3) pose graph through gtsam's Similarity3 factors and LM"),
    ]
