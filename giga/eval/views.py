"""Image metrics of a finished map: render views, compare with the frames (PSNR, SSIM, LPIPS).

Views are rendered at the map's working resolution (``render_width`` pixels wide, the paper's 480)
and upsampled bicubically to the frame's resolution before comparison, as the paper evaluates.
Keyframes are training views; held-out non-keyframes are novel views (the reference reports
training views only). A few renders are saved beside the metrics for a person to look at.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from giga.heartbeat import Heartbeat
from giga.keyframe_store import KeyframeStore, OnDemand
from giga.types import Camera, Frame

NO_MAP = "no map in this run (map=none or renderer=none)"


def _render_scaled(map_, renderer, frame: Frame, pose: np.ndarray, render_width: int):
    """(upsampled colour [H, W, 3] in [0, 1], n_gaussians, map stats after selection)."""
    import torch.nn.functional as F

    K = frame.intrinsics
    width = min(render_width, K.width)
    height = max(1, round(K.height * width / K.width))
    camera = Camera(pose, K.scaled(width, height))
    out = renderer.render(map_.gaussians_for(camera), camera)
    color = out.color.detach().float().clamp(0, 1)
    if (height, width) != (frame.height, frame.width):
        color = F.interpolate(color.permute(2, 0, 1)[None], size=(frame.height, frame.width), mode="bicubic",
                              align_corners=False)[0].permute(1, 2, 0).clamp(0, 1)
    return color, out.n_gaussians, map_.stats()


def _score(views, map_, renderer, render_width, lpips_fn, save_dir: Path | None, prefix: str, max_saved: int):
    import torch

    from giga.eval.image_metrics import psnr, ssim

    scores: dict[str, list] = {"psnr": [], "ssim": [], "lpips": [], "n_gaussians": [], "frustum": []}
    every = max(1, len(views) // max(1, max_saved))
    heartbeat = Heartbeat(f"evaluating the {prefix} views", len(views))
    for i, (frame, pose) in enumerate(views):
        heartbeat.tick(i)
        pred, n_gaussians, stats = _render_scaled(map_, renderer, frame, pose, render_width)
        gt = torch.from_numpy(frame.image).float() / 255.0
        scores["psnr"].append(float(psnr(pred, gt)))
        scores["ssim"].append(float(ssim(pred, gt)))
        if lpips_fn is not None:
            scores["lpips"].append(float(lpips_fn(pred, gt)))
        scores["n_gaussians"].append(n_gaussians)
        if "frustum_anchors" in stats:
            scores["frustum"].append(np.asarray(stats["frustum_anchors"], dtype=np.float64))
        if save_dir is not None and i % every == 0:
            _save_pair(save_dir / f"{prefix}_{frame.index:06d}.png", pred, gt)
    return scores


def _save_pair(path: Path, pred, gt) -> None:
    """The render above the frame, one PNG."""
    import cv2

    path.parent.mkdir(parents=True, exist_ok=True)
    stacked = np.concatenate([pred.numpy(), gt.numpy()], axis=0)
    cv2.imwrite(str(path), cv2.cvtColor((stacked * 255 + 0.5).astype(np.uint8), cv2.COLOR_RGB2BGR))


def _mean(values) -> float | None:
    return float(np.mean(values)) if len(values) else None


def no_image_metrics(why: str) -> dict:
    """The image metric keys, all None, and why (``image_metrics_note``)."""
    keys = ("psnr", "ssim", "lpips", "psnr_novel", "ssim_novel", "lpips_novel")
    return {**dict.fromkeys(keys), "image_metrics_note": why}


def evaluate_views(map_, renderer, keyframes: KeyframeStore, heldout=(), render_width: int = 480,
                   use_lpips: bool = True, save_dir: Path | None = None, max_saved: int = 8) -> dict:
    """Mean PSNR/SSIM/LPIPS over keyframes (training views, at their current poses) and ``heldout``
    (frame, pose) pairs (novel views). Keys are None with ``image_metrics_note`` saying why when
    nothing can be rendered."""
    if map_ is None or renderer is None or not keyframes:
        return no_image_metrics(NO_MAP)
    import torch

    from giga.eval.image_metrics import lpips_or_reason

    lpips_fn, lpips_reason = lpips_or_reason() if use_lpips else (None, "disabled (eval.lpips=false)")
    train = OnDemand(len(keyframes), lambda i: (keyframes[i].frame, keyframes.pose(i)))  # rebuilt one at a time
    with torch.no_grad():
        t = _score(train, map_, renderer, render_width, lpips_fn, save_dir, "train", max_saved)
        n = _score(heldout, map_, renderer, render_width, lpips_fn, save_dir, "novel", max_saved)
    out = {
        "psnr": _mean(t["psnr"]), "ssim": _mean(t["ssim"]), "lpips": _mean(t["lpips"]),
        "psnr_novel": _mean(n["psnr"]), "ssim_novel": _mean(n["ssim"]), "lpips_novel": _mean(n["lpips"]),
        "n_eval_train": len(train), "n_eval_novel": len(heldout),
        "n_gaussians_rendered_mean": _mean(t["n_gaussians"] + n["n_gaussians"]),
    }
    frustum = t["frustum"] + n["frustum"]
    if frustum and len({f.shape for f in frustum}) == 1:
        out["frustum_anchors_mean"] = np.mean(frustum, axis=0).round(1).tolist()  # per level
        out["frustum_anchors_total"] = round(float(np.mean([f.sum() for f in frustum])), 1)  # all levels, per view
    if lpips_fn is None:
        out["lpips_note"] = lpips_reason
    return out
