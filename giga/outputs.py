"""Writing a run folder: trajectories, metrics, plot, map. Called once, whatever the outcome.

Trajectory metrics and the plot come from ``giga.eval.run_folder.evaluate_run``, the same code that
``giga-eval RUN_DIR`` runs later, so a live run and a re-evaluation cannot disagree.
"""

from __future__ import annotations

import json
import logging
import resource
import sys
from pathlib import Path

from giga import __version__
from giga.eval.run_folder import evaluate_run, write_trajectories
from giga.eval.views import evaluate_views

log = logging.getLogger("giga")


def peak_rss_mb() -> float:
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / (1024 * 1024) if sys.platform == "darwin" else rss / 1024


def write_run(run_dir: Path, result, dataset, components, fallbacks, cfg) -> dict:
    """Write every output file for ``result`` into ``run_dir``; return the metrics."""
    run_dir.mkdir(parents=True, exist_ok=True)
    n = len(result.frames)
    metrics: dict = {
        "status": "completed" if result.completed else "failed",
        "error": result.error,
        "n_frames": n,
        "n_keyframes": len(result.keyframes),
        "n_loops": len(result.loops),
        "skipped_frames": len(dataset.skipped_frames),
        "wall_s": round(result.wall_s, 3),
        "fps": round(n / result.wall_s, 3) if result.wall_s > 0 else None,
        "peak_rss_mb": round(peak_rss_mb(), 1),
        "components": components.describe(),
        "fallbacks": {f.group: f.as_dict() for f in fallbacks},
        "dataset": dataset.describe(),
        "giga_version": __version__,
    }
    if dataset.skipped_frames:
        metrics["skipped_files"] = dataset.skipped_frames
    if result.map_stats:
        metrics.update({k: v for k, v in result.map_stats[-1].items() if k != "keyframe"})
    if n:
        write_trajectories(run_dir, result.timestamps(), result.poses(), result.keyframe_mask(), result.gt_poses())
    if cfg.eval.image_metrics:
        metrics.update(_image_metrics(result, components, cfg, run_dir / "renders"))
    if result.loops:
        _loop_pictures(run_dir / "loops", result, components)
    if components.map is not None and cfg.output.save_map and n:
        metrics["map_file"] = _save_map(components.map, run_dir)
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    if n:
        metrics = evaluate_run(run_dir, alignment=cfg.eval.alignment)
    return metrics


def _image_metrics(result, components, cfg, renders_dir: Path) -> dict:
    try:
        return evaluate_views(components.map, components.renderer, result.keyframes, result.keyframe_poses,
                              result.heldout_views(), render_width=cfg.eval.render_width,
                              use_lpips=cfg.eval.lpips, save_dir=renders_dir)
    except Exception as exc:  # evaluation must not lose the trajectory
        log.exception("image evaluation failed")
        return {"psnr": None, "ssim": None, "lpips": None, "image_metrics_note": f"failed: {exc}"}


def _loop_pictures(folder: Path, result, components) -> None:
    from giga.loop.pictures import write_loop_pictures

    try:
        write_loop_pictures(folder, result.keyframes, result.loops, getattr(components.loop, "loop_matches", None))
    except Exception:  # a picture must not lose the run's outputs
        log.exception("writing the loop pictures failed")


def _save_map(map_, run_dir: Path) -> str | None:
    path = run_dir / "map.ply"
    try:
        map_.save(str(path))
    except NotImplementedError:
        return None
    except Exception:
        log.exception("saving the map failed")
        return None
    return path.name
