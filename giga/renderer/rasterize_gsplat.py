"""gsplat's CUDA rasteriser with giga's conventions, same signature as the other entry points.

Three conventions differ and are adapted here: gsplat puts pixel centres at +0.5 (so cx, cy are
shifted by 0.5), takes ``cam_T_world`` view matrices, and returns alpha separately from colour and
depth (``render_mode="RGB+D"`` gives the alpha-weighted z, like giga's depth). The background is
blended here as ``T_final * background``, which is what gsplat's ``backgrounds`` does, without
depending on how each gsplat version pads it for the depth channel.

Known differences from the reference (reported by ``experiments/gpu/check_gsplat.py``): gsplat
clamps alpha at 0.999 rather than 0.99, and depending on its version bounds each Gaussian at
3 sigma instead of the 1/255 ellipse.
"""

from __future__ import annotations

import torch

from giga.renderer.inputs import EPS2D, NEAR_PLANE, check_inputs


def rasterize_gsplat(
    means: torch.Tensor,  # [N, 3] world, float32 on CUDA
    quats: torch.Tensor,  # [N, 4] (w, x, y, z)
    scales: torch.Tensor,  # [N, 3] metres
    opacities: torch.Tensor,  # [N] in (0, 1]
    colors: torch.Tensor,  # [N, 3]
    world_T_cam,  # [4, 4] numpy or torch; no gradient flows to it
    K,  # [3, 3] pinhole camera matrix, OpenCV pixel centres
    width: int,
    height: int,
    background=(0.0, 0.0, 0.0),  # [3]
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Render colour [H, W, 3], depth [H, W] (alpha-weighted z) and alpha [H, W] with gsplat."""
    view, bg = check_inputs(means, quats, scales, opacities, colors, world_T_cam, K, width, height, background)
    if means.device.type != "cuda" or means.dtype != torch.float32:
        raise ValueError(f"rasterize_gsplat needs float32 CUDA tensors, got means {means.dtype} on {means.device}")
    from gsplat import rasterization

    viewmats = torch.as_tensor(view.viewmat, dtype=means.dtype, device=means.device)[None]  # [1, 4, 4]
    Ks = torch.tensor([[view.fx, 0.0, view.cx + 0.5], [0.0, view.fy, view.cy + 0.5], [0.0, 0.0, 1.0]],
                      dtype=means.dtype, device=means.device)[None]  # [1, 3, 3]
    renders, alphas, _ = rasterization(
        means, quats, scales, opacities, colors, viewmats, Ks, view.width, view.height,
        near_plane=NEAR_PLANE, eps2d=EPS2D, packed=False, render_mode="RGB+D", rasterize_mode="classic",
    )
    alpha = alphas[0, ..., 0]  # [H, W]
    color = renders[0, ..., :3] + (1 - alpha)[..., None] * bg
    return color, renders[0, ..., 3], alpha
