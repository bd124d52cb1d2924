"""The pure-torch reference rasteriser: the 3DGS math written plainly, differentiated by autograd.

Slow, runs on any device and in any float dtype; the fast rasterisers are tested against it.

Forward (Kerbl et al., with gsplat's conventions):

* cull Gaussians nearer than ``NEAR_PLANE``; project the mean with the pinhole model (pixel (u, v)
  has its centre at (u, v));
* 2D covariance by EWA, ``cov = J W Sigma W^T J^T + EPS2D I`` with ``Sigma = R S S^T R^T`` and the
  Jacobian evaluated at x/z, y/z clamped to the view widened by 30 %;
* each Gaussian's pixel box is the bounding box of the ellipse where ``opacity * exp(-sigma) >=
  1/255``, so it only saves work: outside it the skip rule below would drop the Gaussian anyway;
* sort by view-space depth (ties by index); per pixel, front to back, ``alpha_i = min(0.99,
  opacity_i exp(-sigma_i))``, skip ``alpha_i < 1/255``, and stop before the transmittance would
  drop below ``1e-4`` (that Gaussian is left out);
* ``color = sum c_i alpha_i T_i + T_final background``, ``depth = sum z_i alpha_i T_i`` (alpha-weighted
  view-space z, *not* divided by alpha), ``alpha = 1 - T_final``.

The stop rule needs no loop: transmittance only falls, so a Gaussian takes part exactly when the
transmittance after it is still >= 1e-4, a mask on the cumulative product.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from giga.renderer.inputs import ALPHA_MAX, ALPHA_MIN, EPS2D, NEAR_PLANE, T_MIN, View, check_inputs
from giga.renderer.quaternions import quat_to_rotmat

BLOCK = 16  # pixels per side of a compositing block: bounds memory, does not change the result


@dataclass(frozen=True)
class Projection:
    """The visible Gaussians in depth order, projected; differentiable except ``rect``."""

    index: torch.Tensor  # [M] long, into the input Gaussians
    uv: torch.Tensor  # [M, 2] pixel position of the mean
    conic: torch.Tensor  # [M, 3] (a, b, c) of the inverse 2D covariance
    z: torch.Tensor  # [M] view-space depth
    rect: torch.Tensor  # [M, 4] long, inclusive pixel box x0, y0, x1, y1 clipped to the image


def rasterize_torch(
    means: torch.Tensor,  # [N, 3] world
    quats: torch.Tensor,  # [N, 4] (w, x, y, z), normalised here
    scales: torch.Tensor,  # [N, 3] metres
    opacities: torch.Tensor,  # [N] in (0, 1]
    colors: torch.Tensor,  # [N, 3]
    world_T_cam,  # [4, 4] numpy or torch; no gradient flows to it
    K,  # [3, 3] pinhole camera matrix
    width: int,
    height: int,
    background=(0.0, 0.0, 0.0),  # [3]
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Render colour [H, W, 3], depth [H, W] (alpha-weighted z) and alpha [H, W]."""
    view, bg = check_inputs(means, quats, scales, opacities, colors, world_T_cam, K, width, height, background)
    proj = project(means, quats, scales, opacities, view)
    return composite(proj, opacities[proj.index], colors[proj.index], bg, view)


def _geometry(means, quats, scales, view: View):
    """View-space mean [N, 3], pixel position [N, 2] and 2D covariance (a, b, c) [N, 3]."""
    viewmat = torch.as_tensor(view.viewmat, dtype=means.dtype, device=means.device)
    W, t = viewmat[:3, :3], viewmat[:3, 3]
    p = means @ W.T + t
    x, y, z = p.unbind(-1)
    rz = 1 / z.clamp(min=NEAR_PLANE)  # culled ones only; keeps their (unused) values finite
    R = quat_to_rotmat(torch.nn.functional.normalize(quats, dim=-1))
    M = R * scales[:, None, :]
    cov3 = W @ (M @ M.transpose(1, 2)) @ W.T
    fx, fy, cx, cy, w, h = view.fx, view.fy, view.cx, view.cy, view.width, view.height
    tx = (x * rz).clamp(-(cx + 0.5) / fx - 0.15 * w / fx, (w - 0.5 - cx) / fx + 0.15 * w / fx)
    ty = (y * rz).clamp(-(cy + 0.5) / fy - 0.15 * h / fy, (h - 0.5 - cy) / fy + 0.15 * h / fy)
    zero = torch.zeros_like(rz)
    J = torch.stack([fx * rz, zero, -fx * tx * rz, zero, fy * rz, -fy * ty * rz], -1).reshape(-1, 2, 3)
    cov = J @ cov3 @ J.transpose(1, 2)
    abc = torch.stack([cov[:, 0, 0] + EPS2D, cov[:, 0, 1], cov[:, 1, 1] + EPS2D], -1)
    uv = torch.stack([fx * x * rz + cx, fy * y * rz + cy], -1)
    return p, uv, abc


def project(means, quats, scales, opacities, view: View) -> Projection:
    """Cull, project and depth-sort; the culling is decided without gradients, then recomputed with."""
    with torch.no_grad():
        p, uv, abc = _geometry(means, quats, scales, view)
        a, b, c = abc.unbind(-1)
        det = a * c - b * b
        extent = torch.sqrt(2 * torch.log((opacities * 255).clamp(min=1)))
        r = extent[:, None] * torch.stack([a, c], -1).clamp(min=0).sqrt()
        lo, hi = torch.floor(uv - r), torch.ceil(uv + r)
        size = torch.tensor([view.width - 1, view.height - 1], dtype=uv.dtype, device=uv.device)
        keep = (p[:, 2] >= NEAR_PLANE) & (det > 0) & (opacities * 255 >= 1)
        keep &= (hi >= 0).all(-1) & (lo <= size).all(-1)
        index = torch.nonzero(keep).squeeze(1)
        rect = torch.cat([torch.maximum(lo[index], torch.zeros_like(size)),
                          torch.minimum(hi[index], size)], -1).long()
    p, uv, abc = _geometry(means[index], quats[index], scales[index], view)
    a, b, c = abc.unbind(-1)
    det = a * c - b * b
    conic = torch.stack([c / det, -b / det, a / det], -1)
    order = torch.sort(p[:, 2].detach(), stable=True).indices
    return Projection(index[order], uv[order], conic[order], p[order, 2], rect[order])


def composite(proj: Projection, opacities, colors, background, view: View):
    """Blend the sorted Gaussians (``opacities`` [M], ``colors`` [M, 3] in ``proj`` order) per block."""
    rows = []
    for y0 in range(0, view.height, BLOCK):
        row = [_composite_block(proj, opacities, colors, background, x0, y0,
                                min(x0 + BLOCK, view.width), min(y0 + BLOCK, view.height))
               for x0 in range(0, view.width, BLOCK)]
        rows.append([torch.cat(parts, dim=1) for parts in zip(*row, strict=True)])
    color, depth, alpha = (torch.cat(parts, dim=0) for parts in zip(*rows, strict=True))
    return color, depth, alpha


def _composite_block(proj: Projection, opacities, colors, background, x0, y0, x1, y1):
    """Colour [h, w, 3], depth [h, w] and alpha [h, w] of the pixels [y0, y1) x [x0, x1)."""
    h, w = y1 - y0, x1 - x0
    r = proj.rect
    ids = torch.nonzero((r[:, 0] < x1) & (r[:, 2] >= x0) & (r[:, 1] < y1) & (r[:, 3] >= y0)).squeeze(1)
    ys, xs = torch.meshgrid(torch.arange(y0, y1, device=ids.device), torch.arange(x0, x1, device=ids.device),
                            indexing="ij")
    pix = torch.stack([xs.reshape(-1), ys.reshape(-1)], -1).to(proj.uv.dtype)  # [P, 2]
    ids = ids[: _reach(proj, opacities, ids, pix)]
    alpha = _alphas(proj, opacities, ids, pix)
    after = torch.cumprod(1 - alpha, dim=1)  # transmittance behind each Gaussian
    before = torch.cat([torch.ones_like(after[:, :1]), after[:, :-1]], dim=1)
    wts = torch.where(after.detach() >= T_MIN, alpha * before, torch.zeros_like(alpha))  # [P, n]
    color = wts @ colors[ids]
    depth = wts @ proj.z[ids]
    alpha = wts.sum(1)
    color = color + (1 - alpha)[:, None] * background
    return color.reshape(h, w, 3), depth.reshape(h, w), alpha.reshape(h, w)


def _alphas(proj: Projection, opacities, ids, pix):
    """[P, len(ids)] alpha of each Gaussian at each pixel [P, 2]; zero where the 1/255 rule skips it."""
    d = proj.uv[ids][None] - pix[:, None]  # [P, n, 2]
    a, b, c = proj.conic[ids].unbind(-1)
    sigma = 0.5 * (a * d[..., 0] ** 2 + c * d[..., 1] ** 2) + b * d[..., 0] * d[..., 1]
    alpha = (opacities[ids] * torch.exp(-sigma)).clamp(max=ALPHA_MAX)
    return torch.where((sigma >= 0) & (alpha >= ALPHA_MIN), alpha, torch.zeros_like(alpha))


@torch.no_grad()
def _reach(proj: Projection, opacities, ids, pix, chunk: int = 256) -> int:
    """How many of the sorted ``ids`` some pixel blends before it stops: the rest change nothing."""
    t = torch.ones(len(pix), dtype=proj.uv.dtype, device=pix.device)
    end = 0
    for start in range(0, len(ids), chunk):
        alpha = _alphas(proj, opacities, ids[start:start + chunk], pix)
        after = t[:, None] * torch.cumprod(1 - alpha, dim=1)
        used = ((after >= T_MIN) & (alpha > 0)).any(0)
        if bool(used.any()):
            end = start + int(torch.nonzero(used).max()) + 1
        t = after[:, -1]
        if bool((t < T_MIN).all()):
            break
    return end
