"""Writing a run folder: trajectories, metrics, plot, map. Called once, whatever the outcome.

``status`` in metrics.json is ``running`` from the run's start (``claim_run_dir``) to here, then
``interrupted`` (Ctrl-C, SIGTERM), ``failed`` when an error stopped the run, ``degraded`` when no
frame was processed or more than ``eval.max_lost_fraction`` of them were lost, else ``completed``;
a run killed outright stays ``running`` until ``giga-eval`` finds its process gone (``interrupted``).

Trajectory metrics and the plot come from ``giga.eval.run_folder.evaluate_run``, the same code that
``giga-eval RUN_DIR`` runs later, so a live run and a re-evaluation cannot disagree.
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

from giga import __version__
from giga.atomic import replacing
from giga.errors import ConfigError
from giga.eval.metrics_file import METRICS, SCHEMA_VERSION, write_metrics
from giga.eval.run_folder import evaluate_run, write_trajectories
from giga.eval.trajectory import empty_metrics
from giga.eval.views import evaluate_views, no_image_metrics
from giga.geometry import project_to_se3
from giga.resources import peak_rss_mb
from giga.run_settings import EvalSettings

log = logging.getLogger("giga")

MAX_LOST_FRACTION = EvalSettings.max_lost_fraction


def write_run(run_dir: Path, result, dataset, components, fallbacks, cfg) -> dict:
    """Write every output file for ``result`` into ``run_dir``; return the metrics.

    metrics.json is written first and rewritten after each later step, so a step that fails (image
    metrics, loop pictures, the map, the trajectory evaluation) is recorded and never loses the
    files written before it.
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / METRICS
    n = len(result.frames)
    metrics = _run_metrics(result, dataset, components, fallbacks, max_lost_fraction(cfg))
    write_metrics(path, metrics)
    if n:
        _write_trajectories(run_dir, result, metrics)
    if cfg.eval.image_metrics:
        start = time.perf_counter()
        metrics.update(_image_metrics(result, components, cfg, run_dir / "renders"))
        metrics["stage_s"]["image_evaluation"] = round(time.perf_counter() - start, 3)
    else:
        metrics.update(no_image_metrics("eval.image_metrics=false"))
    if result.loops:
        _loop_pictures(run_dir / "loops", result, components)
    if components.map is not None and cfg.output.save_map and n:
        metrics["map_file"] = _save_map(components.map, run_dir)
    write_metrics(path, metrics)
    if n:  # what the trajectory files hold, however many of them were written
        metrics = _evaluate(run_dir, cfg.eval.alignment, metrics)
    return metrics


def _run_metrics(result, dataset, components, fallbacks, max_lost: float) -> dict:
    """Everything metrics.json says before the trajectory is evaluated."""
    n = len(result.frames)
    counts = frame_counts(result.frames)
    metrics: dict = {
        "schema_version": SCHEMA_VERSION,
        "status": run_status(result, counts, max_lost),
        "error": result.error,
        "n_frames": n,
        "n_keyframes": len(result.keyframes),
        "n_loops": len(result.loops),
        **counts,
        "skipped_frames": len(dataset.skipped_frames),
        "callback_errors": list(result.callback_errors),
        "wall_s": round(result.wall_s, 3),
        "stage_s": {stage: round(seconds, 3) for stage, seconds in result.stage_s.items()},
        "fps": round(n / result.wall_s, 3) if result.wall_s > 0 else None,
        "peak_rss_mb": round(peak_rss_mb(), 1),
        "components": components.describe(),
        "fallbacks": {f.group: f.as_dict() for f in fallbacks},
        "dataset": dataset.describe(),
        "giga_version": __version__,
    }
    if dataset.skipped_frames:
        metrics["skipped_files"] = dataset.skipped_frames
    if result.map_stats:  # the map's own figures (its last step's loss and PSNR), apart from the evaluation's
        metrics["map"] = {k: v for k, v in result.map_stats[-1].items() if k != "keyframe"}
    return metrics


def frame_counts(records) -> dict[str, int]:
    """``n_lost``, ``n_predicted`` and ``n_stationary`` of the frame records.

    Predicted: the pipeline replaced the tracker's pose (``predicted``), or the tracker itself
    reported the frame lost and extrapolated its pose (``model == "lost"``).
    """
    diagnostics = [r.diagnostics or {} for r in records]
    return {
        "n_lost": sum(bool(r.tracking_lost) for r in records),
        "n_predicted": sum(bool(d.get("predicted")) or d.get("model") == "lost" for d in diagnostics),
        "n_stationary": sum(d.get("model") == "stationary" for d in diagnostics),
    }


def run_status(result, counts: dict[str, int], max_lost: float = MAX_LOST_FRACTION) -> str:
    """``interrupted`` (Ctrl-C, SIGTERM), ``failed`` (an error stopped the run), ``degraded`` (no frame
    processed, or more than ``max_lost`` of the frames lost) or ``completed``."""
    if result.interrupted:
        return "interrupted"
    if not result.completed:
        return "failed"
    n = len(result.frames)
    if n == 0 or counts["n_lost"] > max_lost * n:
        return "degraded"
    return "completed"


def max_lost_fraction(cfg) -> float:
    """``eval.max_lost_fraction``, checked to lie in [0, 1]."""
    value = cfg.eval.max_lost_fraction
    if not 0.0 <= value <= 1.0:
        raise ConfigError(f"eval.max_lost_fraction={value!r} must be a fraction in [0, 1] "
                          f"(the share of lost frames above which a run is degraded; default {MAX_LOST_FRACTION})")
    return float(value)


def _failed(step: str) -> None:
    """One line for a failed output step (a full disk must not print five tracebacks); the traceback at debug level."""
    exc = sys.exc_info()[1]
    log.error("%s failed: %s: %s (the other outputs are written)", step, type(exc).__name__, exc)
    log.debug("%s failed", step, exc_info=True)


def _write_trajectories(run_dir: Path, result, metrics: dict) -> None:
    """The trajectory files, rotations projected onto SO(3) first: a pose that drifted off SO(3)
    (or a backend's Sim(3) scale) is written as the nearest rotation rather than refused by the
    quaternion conversion. A failure is recorded as ``trajectory_note`` in metrics.json."""
    try:
        write_trajectories(run_dir, result.timestamps(), project_to_se3(result.poses()), result.keyframe_mask(),
                           result.gt_poses())
    except Exception as exc:  # the metrics written so far stay
        _failed("writing the trajectories")
        metrics["trajectory_note"] = f"writing the trajectories failed: {type(exc).__name__}: {exc}"
        write_metrics(run_dir / METRICS, metrics)


def _evaluate(run_dir: Path, alignment: str, metrics: dict) -> dict:
    """``evaluate_run``; when it fails (evo, an alignment, a file it cannot read back), the metrics
    so far with every trajectory metric None and the error in ``eval_note``."""
    try:
        return evaluate_run(run_dir, alignment=alignment)
    except Exception as exc:
        _failed("evaluating the trajectory")
        note = f"trajectory evaluation failed: {type(exc).__name__}: {exc}"
        metrics = {**metrics, **empty_metrics(alignment, metrics["n_frames"], note)}
        write_metrics(run_dir / METRICS, metrics)
        return metrics


def _image_metrics(result, components, cfg, renders_dir: Path) -> dict:
    log.info("evaluating the map's views: %d keyframes, %d novel views", len(result.keyframes), len(result.heldout))
    try:
        return evaluate_views(components.map, components.renderer, result.keyframes,
                              result.heldout_views(), render_width=cfg.eval.render_width,
                              use_lpips=cfg.eval.lpips, save_dir=renders_dir)
    except Exception as exc:  # evaluation must not lose the trajectory
        _failed("the image evaluation")
        return no_image_metrics(f"failed: {exc}")


def _loop_pictures(folder: Path, result, components) -> None:
    from giga.loop.pictures import write_loop_pictures

    try:
        write_loop_pictures(folder, result.keyframes, result.loops, components.loop.matched_pixels)
    except Exception:  # a picture must not lose the run's outputs
        _failed("writing the loop pictures")


def _save_map(map_, run_dir: Path) -> str | None:
    path = run_dir / "map.ply"
    try:
        with replacing(path) as tmp:
            map_.save(str(tmp))
    except NotImplementedError:
        return None
    except Exception:
        _failed("saving the map")
        return None
    return path.name
