"""Image metrics of a finished map: render views, compare with the frames (PSNR, SSIM, LPIPS)."""

from __future__ import annotations

import numpy as np

from giga.types import Camera

NO_MAP = "no map in this run (map=none or renderer=none)"


def evaluate_views(map_, renderer, keyframes, poses, use_lpips: bool = True) -> dict:
    """Mean PSNR/SSIM/LPIPS over ``keyframes`` rendered at their optimised ``poses``.

    Keys are None with ``image_metrics_note`` saying why when nothing can be rendered.
    """
    if map_ is None or renderer is None or not keyframes:
        return {"psnr": None, "ssim": None, "lpips": None, "image_metrics_note": NO_MAP}
    import torch

    from giga.eval.image_metrics import lpips_or_reason, psnr, ssim

    lpips_fn, lpips_reason = lpips_or_reason() if use_lpips else (None, "disabled (eval.lpips=false)")
    scores: dict[str, list[float]] = {"psnr": [], "ssim": [], "lpips": []}
    with torch.no_grad():
        for kf, pose in zip(keyframes, poses, strict=True):
            camera = Camera(pose, kf.frame.intrinsics)
            out = renderer.render(map_.gaussians_for(camera), camera)
            pred = out.color.clamp(0, 1).float()
            gt = torch.from_numpy(kf.frame.image).float() / 255.0
            scores["psnr"].append(float(psnr(pred, gt)))
            scores["ssim"].append(float(ssim(pred, gt)))
            if lpips_fn is not None:
                scores["lpips"].append(float(lpips_fn(pred, gt)))
    out = {k: (float(np.mean(v)) if v else None) for k, v in scores.items()}
    if lpips_fn is None:
        out["lpips_note"] = lpips_reason
    return out
