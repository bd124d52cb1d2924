"""Bundle adjustment of a window of keyframes and the points they see, by Levenberg-Marquardt.

The monocular scale lives in the structure: a pair of views fixes the direction of travel, never
its length, so the length handed from pair to pair drifts with every noisy triangulation. Refining
recent keyframes and every point they share at once lets a point seen from five viewpoints carry
the scale, as ORB-SLAM's local BA and DSO's window do. Keyframes outside the active part are held
fixed: they fix the gauge (position, rotation and the scale) to what was already decided.

The solver is the standard sparse one: per-observation Jacobians in closed form, a Huber-weighted
Gauss-Newton system reduced to the cameras by the Schur complement (each point's 3x3 block is
inverted on its own), so a window of ten keyframes and a few thousand points costs a dense 60x60
solve per iteration. Everything is vectorised over observations.

Optionally the focal length is refined too (``focal_sigma``): one multiplier of ``fx`` and ``fy``
shared by every view, with a Gaussian prior around the given one. A calibration off by a percent
leaves part of a turn's rotation in the rotation-compensated flow, so every pair's triangulation
in a turn is biased and the scale handed from pair to pair drifts (docs/benchmarks.md); a turn's
views constrain the focal length, straight driving hardly does, and there the prior holds it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse

from giga.geometry import hat, se3_exp


@dataclass(frozen=True)
class BundleResult:
    cam_T_world: np.ndarray  # [C, 4, 4] refined (fixed ones unchanged)
    points: np.ndarray  # [P, 3] refined, world frame
    errors_px: np.ndarray  # [O] reprojection error of each observation after the refinement (inf behind a camera)
    cost_before: float  # robust cost (px^2) at the start and the end
    cost_after: float
    iterations: int
    focal: float = 1.0  # the refined multiplier of K's focal lengths (1 when not refined)


def _project(cam_T_world, points, cam, pt, K, focal=1.0):
    """Camera-frame points [O, 3] and pixels [O, 2] of each observation."""
    R, t = cam_T_world[cam, :3, :3], cam_T_world[cam, :3, 3]
    Xc = np.einsum("oij,oj->oi", R, points[pt]) + t
    z = Xc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.stack([focal * K[0, 0] * Xc[:, 0] / z + K[0, 2], focal * K[1, 1] * Xc[:, 1] / z + K[1, 2]], axis=1)
    return Xc, uv


def robust(residuals, in_front, huber_px):
    """Huber weights [O] and the robust cost of residuals [O, 2]; observations behind a camera weigh 0."""
    err = np.linalg.norm(residuals, axis=1)
    w = np.where(err <= huber_px, 1.0, huber_px / np.maximum(err, 1e-12))
    w = np.where(in_front, w, 0.0)
    rho = np.where(err <= huber_px, err**2, 2 * huber_px * err - huber_px**2)
    return w, float(np.sum(np.where(in_front, rho, 0.0))), err


def bundle_adjust(
    cam_T_world: np.ndarray,
    points: np.ndarray,
    cam: np.ndarray,
    pt: np.ndarray,
    pixels: np.ndarray,
    K: np.ndarray,
    fixed: np.ndarray,
    iterations: int = 10,
    huber_px: float = 1.5,
    min_depth: float = 1e-6,
    focal: float = 1.0,
    focal_sigma: float = 0.0,
) -> BundleResult:
    """Refine the free cameras [C, 4, 4] (``cam_T_world``) and the points [P, 3] seen at ``pixels`` [O, 2].

    Observation ``o`` is point ``pt[o]`` seen by camera ``cam[o]``; ``fixed`` [C] bool marks the
    cameras held still (at least one must be, and two to hold the scale). Camera updates are left
    perturbations ``exp(xi) cam_T_world``. ``focal`` multiplies K's focal lengths; with
    ``focal_sigma`` > 0 it is refined as well, under a prior of that standard deviation around 1.
    """
    cam_T_world, points = np.array(cam_T_world, np.float64), np.array(points, np.float64)
    cam, pt = np.asarray(cam, np.int64), np.asarray(pt, np.int64)
    pixels = np.asarray(pixels, np.float64)
    free = np.flatnonzero(~np.asarray(fixed, bool))
    slot = np.full(len(cam_T_world), -1)
    slot[free] = np.arange(len(free))
    n_c, n_p = len(free), len(points)
    refine_focal = focal_sigma > 0

    def evaluate(T, X, g):
        Xc, uv = _project(T, X, cam, pt, K, g)
        r = uv - pixels
        in_front = (Xc[:, 2] > min_depth) & np.isfinite(r).all(axis=1)
        r = np.where(in_front[:, None], r, 0.0)
        w, cost, err = robust(r, in_front, huber_px)
        if refine_focal:
            cost += ((g - 1.0) / focal_sigma) ** 2
        return Xc, r, w, cost, np.where(in_front, err, np.inf)

    Xc, r, w, cost, err = evaluate(cam_T_world, points, focal)
    cost0, lam, done = cost, 1e-4, 0
    if n_c == 0 and n_p == 0:
        return BundleResult(cam_T_world, points, err, cost0, cost0, 0, focal)
    obs_free = slot[cam] >= 0
    for _ in range(iterations):
        done += 1
        z = Xc[:, 2]
        fx, fy = focal * K[0, 0], focal * K[1, 1]
        dproj = np.zeros((len(z), 2, 3))  # d(uv)/d(Xc)
        dproj[:, 0, 0] = fx / z
        dproj[:, 0, 2] = -fx * Xc[:, 0] / z**2
        dproj[:, 1, 1] = fy / z
        dproj[:, 1, 2] = -fy * Xc[:, 1] / z**2
        dproj[~np.isfinite(dproj)] = 0.0
        dX_dxi = np.concatenate([np.broadcast_to(np.eye(3), (len(z), 3, 3)), -hat(Xc)], axis=2)  # [O, 3, 6]
        Jc = dproj @ dX_dxi  # [O, 2, 6]
        Jp = dproj @ cam_T_world[cam, :3, :3]  # [O, 2, 3]
        Jc_w, Jp_w = Jc * w[:, None, None], Jp * w[:, None, None]
        Hcc_o = np.einsum("oki,okj->oij", Jc_w, Jc)  # [O, 6, 6]
        Hcp_o = np.einsum("oki,okj->oij", Jc_w, Jp)  # [O, 6, 3]
        bc_o = -np.einsum("oki,ok->oi", Jc_w, r)
        bp_o = -np.einsum("oki,ok->oi", Jp_w, r)
        Hpp = _sum_by(pt, np.einsum("oki,okj->oij", Jp_w, Jp), n_p)
        bp = _sum_by(pt, bp_o, n_p)
        Hcc = _sum_by(slot[cam[obs_free]], Hcc_o[obs_free], n_c)
        bc = _sum_by(slot[cam[obs_free]], bc_o[obs_free], n_c)
        focal_terms = _focal_terms(Xc, K, w, r, Jc_w, Jp_w, obs_free, slot[cam], n_c, focal, focal_sigma) \
            if refine_focal else None
        improvement = 0.0
        while lam <= 1e8:  # raise the damping until a step lowers the cost
            step = _solve(Hcc, bc, Hpp, bp, Hcp_o, slot[cam], pt, obs_free, lam, focal_terms)
            if step is None:
                lam *= 10.0
                continue
            T_new = cam_T_world.copy()
            for i, c in enumerate(free):
                T_new[c] = se3_exp(step[0][i]) @ cam_T_world[c]
            X_new = points + step[1]
            g_new = focal + step[2]
            Xc_n, r_n, w_n, cost_n, err_n = evaluate(T_new, X_new, g_new)
            if cost_n < cost:
                improvement = (cost - cost_n) / max(cost, 1e-12)
                cam_T_world, points, Xc, r, w, cost, err = T_new, X_new, Xc_n, r_n, w_n, cost_n, err_n
                focal = g_new
                lam = max(lam / 3.0, 1e-9)
                break
            lam *= 4.0
        if improvement < 1e-6:
            break
    return BundleResult(cam_T_world, points, err, cost0, cost, done, focal)


def _sum_by(index: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """[n, ...] sums of ``values`` [O, ...] grouped by ``index`` [O] (np.add.at, by bincount's speed)."""
    flat = values.reshape(len(values), -1)
    sums = [np.bincount(index, weights=flat[:, k], minlength=n) for k in range(flat.shape[1])]
    return np.stack(sums, axis=1).reshape((n, *values.shape[1:])) if sums else np.zeros((n, *values.shape[1:]))


def _focal_terms(Xc, K, w, r, Jc_w, Jp_w, obs_free, slot_o, n_c, focal, focal_sigma):
    """The focal multiplier's rows of the system: (H_cam_focal [C, 6], H_focal_points per observation
    [O, 3], H_focal_focal, b_focal), its prior included."""
    with np.errstate(divide="ignore", invalid="ignore"):
        Jg = np.stack([K[0, 0] * Xc[:, 0] / Xc[:, 2], K[1, 1] * Xc[:, 1] / Xc[:, 2]], axis=1)  # [O, 2] d(uv)/d(focal)
    Jg = np.where(np.isfinite(Jg), Jg, 0.0)
    Hcg = _sum_by(slot_o[obs_free], np.einsum("oki,ok->oi", Jc_w[obs_free], Jg[obs_free]), n_c)
    Hgp_o = np.einsum("ok,okj->oj", Jg, Jp_w)
    prior = 1.0 / focal_sigma**2
    Hgg = float(np.sum(w * np.sum(Jg**2, axis=1))) + prior
    bg = -float(np.sum(w * np.sum(Jg * r, axis=1))) - prior * (focal - 1.0)
    return Hcg, Hgp_o, Hgg, bg


def _solve(Hcc, bc, Hpp, bp, Hcp_o, slot_o, pt, obs_free, lam, focal_terms=None):
    """(camera steps [C_free, 6], point steps [P, 3], focal step) of the damped system, or None when singular.

    The point blocks are eliminated: ``S = Hcc - Hcp Hpp^-1 Hpc`` with the coupling as a sparse
    [6 C (+1), 3 P] matrix, so the cost grows with the observations, not with cameras x points. The
    focal multiplier, when refined, is one more row beside the cameras', coupled to every point.
    """
    n_c, n_p = len(Hcc), len(Hpp)
    n_x = 6 * n_c + (focal_terms is not None)
    eye3 = np.eye(3)
    Hpp_d = Hpp + lam * np.einsum("pii->pi", Hpp)[:, :, None] * eye3 + 1e-9 * eye3
    det = np.linalg.det(Hpp_d)
    if not np.all(np.isfinite(det)) or np.any(np.abs(det) < 1e-300):
        return None
    Hpp_inv = np.linalg.inv(Hpp_d)  # [P, 3, 3]
    if n_x == 0:
        return np.zeros((0, 6)), np.einsum("pij,pj->pi", Hpp_inv, bp), 0.0
    free_o = np.flatnonzero(obs_free)
    rows = (slot_o[free_o, None, None] * 6 + np.arange(6)[None, :, None]).repeat(3, axis=2).ravel()
    cols = (pt[free_o, None, None] * 3 + np.arange(3)[None, None, :]).repeat(6, axis=1).ravel()
    values = Hcp_o[free_o].ravel()
    H_x = np.zeros((n_x, n_x))
    for c in range(n_c):
        H_x[6 * c:6 * c + 6, 6 * c:6 * c + 6] = Hcc[c] + lam * np.diag(np.diag(Hcc[c])) + 1e-9 * np.eye(6)
    b_x = bc.reshape(-1)
    if focal_terms is not None:
        Hcg, Hgp_o, Hgg, bg = focal_terms
        g = n_x - 1
        rows = np.concatenate([rows, np.full(3 * len(pt), g)])
        cols = np.concatenate([cols, (pt[:, None] * 3 + np.arange(3)).ravel()])
        values = np.concatenate([values, Hgp_o.ravel()])
        H_x[:g, g] = H_x[g, :g] = Hcg.reshape(-1)
        H_x[g, g] = Hgg * (1.0 + lam) + 1e-9
        b_x = np.append(b_x, bg)
    Hcp = sparse.csr_matrix((values, (rows, cols)), shape=(n_x, 3 * n_p))
    p_rows = (np.arange(n_p)[:, None, None] * 3 + np.arange(3)[None, :, None]).repeat(3, axis=2)
    p_cols = (np.arange(n_p)[:, None, None] * 3 + np.arange(3)[None, None, :]).repeat(3, axis=1)
    inv_blocks = sparse.csr_matrix((Hpp_inv.ravel(), (p_rows.ravel(), p_cols.ravel())), shape=(3 * n_p, 3 * n_p))
    Y = Hcp @ inv_blocks  # [n_x, 3 P]
    S = H_x - (Y @ Hcp.T).toarray()
    rhs = b_x - Y @ bp.reshape(-1)
    try:
        d_x = np.linalg.solve(S, rhs)
    except np.linalg.LinAlgError:
        return None
    if not np.isfinite(d_x).all():
        return None
    d_pt = np.einsum("pij,pj->pi", Hpp_inv, bp - (Hcp.T @ d_x).reshape(n_p, 3))
    if not np.isfinite(d_pt).all():
        return None
    d_focal = float(d_x[-1]) if focal_terms is not None else 0.0
    return d_x[:6 * n_c].reshape(n_c, 6), d_pt, d_focal
