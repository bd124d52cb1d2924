"""Batched Sim(3) operations for the pose graph: [B, 4, 4] matrices, [B, 7] tangents.

Same conventions as ``giga.geometry`` (which works on one matrix at a time): tangent
``(rho[3], phi[3], sigma)``, scale ``exp(sigma)`` folded into the rotation block. Vectorised
because a KITTI-length graph has thousands of edges per solver iteration.
"""

from __future__ import annotations

import numpy as np

from giga.geometry import hat


def det3(M: np.ndarray) -> np.ndarray:
    """[B] determinants of [B, 3, 3] matrices (several times faster than numpy's batched LU)."""
    return _triple(M[:, :, 0], M[:, :, 1], M[:, :, 2])


def decompose(S: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R [B, 3, 3], t [B, 3], s [B]) of [B, 4, 4] Sim(3) matrices."""
    s = np.cbrt(det3(S[:, :3, :3]))
    return S[:, :3, :3] / s[:, None, None], S[:, :3, 3], s


def _polynomial(a: np.ndarray, b: np.ndarray, c: np.ndarray, phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """[B, 3, 3] ``a I + b hat(phi) + c hat(phi)^2``, with ``hat(phi)^2 = phi phi^T - theta^2 I``
    (no batched matrix product)."""
    out = (c[:, None, None] * phi[:, :, None]) * phi[:, None, :]
    out += b[:, None, None] * hat(phi)
    diagonal = a - c * theta**2
    for k in range(3):
        out[:, k, k] += diagonal
    return out


def project(S: np.ndarray) -> np.ndarray:
    """[B, 4, 4] nearest Sim(3) matrices: rotation blocks made orthonormal, scale kept.

    Poses integrated over thousands of steps, or read from text files (KITTI's ground truth is
    off by ~1e-6 per pose), drift off the group; every formula here assumes they are on it (off by
    1e-3 at KITTI 00's end, the analytic gradient was wrong by 10x and LM crawled). Newton-Schulz
    iterations ``X <- X (3 I - X^T X) / 2`` converge quadratically to the polar factor of a nearly
    orthonormal block (far cheaper than an SVD per matrix); blocks further off get the SVD.
    """
    s = np.cbrt(np.abs(det3(S[:, :3, :3])))
    X = S[:, :3, :3] / s[:, None, None]
    for _ in range(3):
        X = X @ (3.0 * np.eye(3) - np.swapaxes(X, 1, 2) @ X) / 2.0
    off = np.abs(np.swapaxes(X, 1, 2) @ X - np.eye(3)).max(axis=(1, 2)) > 1e-12
    if off.any():
        U, _, Vt = np.linalg.svd(S[off, :3, :3])
        X[off] = U @ Vt
    out = np.array(S, dtype=np.float64)
    out[:, :3, :3] = s[:, None, None] * X
    out[:, 3] = [0.0, 0.0, 0.0, 1.0]
    return out


def inverse(S: np.ndarray) -> np.ndarray:
    R, t, s = decompose(S)
    out = np.zeros_like(S)
    Rt = np.swapaxes(R, 1, 2)
    out[:, :3, :3] = Rt / s[:, None, None]
    out[:, :3, 3] = -np.einsum("bij,bj->bi", Rt, t) / s[:, None]
    out[:, 3, 3] = 1.0
    return out


def _so3_log(R: np.ndarray) -> np.ndarray:
    cos = np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arccos(cos)
    w = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)
    sin = np.sin(theta)
    small = theta < 1e-6
    factor = np.where(small, 0.5 + theta**2 / 12.0, theta / (2.0 * np.where(small, 1.0, sin)))
    near_pi = np.pi - theta < 1e-4
    phi = factor[:, None] * w
    if near_pi.any():  # the pose graph never sees these in practice; do it exactly anyway
        from giga.geometry import so3_log

        phi[near_pi] = np.stack([so3_log(r) for r in R[near_pi]])
    return phi


def _coefficients(phi: np.ndarray, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) with V = A I + B hat(phi) + C hat(phi)^2, as in ``giga.geometry._sim3_V``."""
    theta = np.linalg.norm(phi, axis=1)
    s = np.exp(sigma)
    sig_small = np.abs(sigma) < 1e-8
    th_small = theta < 1e-6
    sg = np.where(sig_small, 1.0, sigma)
    th = np.where(th_small, 1.0, theta)
    A = np.where(sig_small, 1.0, (s - 1.0) / sg)
    # theta -> 0 limits (with and without scale)
    B0 = np.where(sig_small, 0.5, ((sigma - 1.0) * s + 1.0) / sg**2)
    C0 = np.where(sig_small, 1.0 / 6.0, (s * (sigma**2 - 2 * sigma + 2) - 2) / (2 * sg**3))
    # general case
    a, b = s * np.sin(th), s * np.cos(th)
    c = th**2 + sigma**2
    B1 = np.where(sig_small, (1.0 - np.cos(th)) / th**2, (a * sigma + (1.0 - b) * th) / (th * c))
    C1 = np.where(sig_small, (th - np.sin(th)) / th**3, (A - ((b - 1.0) * sigma + a * th) / c) / th**2)
    return A, np.where(th_small, B0, B1), np.where(th_small, C0, C1)


def _V(phi: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    A, B, C = _coefficients(phi, sigma)
    return _polynomial(A, B, C, phi, np.linalg.norm(phi, axis=1))


def _so3_exp(phi: np.ndarray) -> np.ndarray:
    theta = np.linalg.norm(phi, axis=1)
    small = theta < 1e-6
    th = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(th) / th)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(th)) / th**2)
    return _polynomial(np.ones_like(theta), a, b, phi, theta)


def exp(xi: np.ndarray) -> np.ndarray:
    """[B, 7] -> [B, 4, 4]."""
    rho, phi, sigma = xi[:, :3], xi[:, 3:6], xi[:, 6]
    out = np.zeros((len(xi), 4, 4))
    out[:, :3, :3] = np.exp(sigma)[:, None, None] * _so3_exp(phi)
    out[:, :3, 3] = np.einsum("bij,bj->bi", _V(phi, sigma), rho)
    out[:, 3, 3] = 1.0
    return out


def log(S: np.ndarray) -> np.ndarray:
    """[B, 4, 4] -> [B, 7]."""
    R, t, s = decompose(S)
    phi = _so3_log(R)
    sigma = np.log(s)
    rho = solve3(_V(phi, sigma), t)
    return np.concatenate([rho, phi, sigma[:, None]], axis=1)


def solve3(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """[B, 3] solutions x of ``M x = v`` for [B, 3, 3] ``M``, by Cramer's rule (V is well
    conditioned: near the identity for the small residuals of a pose graph)."""
    c0, c1, c2 = M[:, :, 0], M[:, :, 1], M[:, :, 2]
    x = np.stack([_triple(v, c1, c2), _triple(c0, v, c2), _triple(c0, c1, v)], axis=1)
    return x / _triple(c0, c1, c2)[:, None]


def _triple(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """[B] ``a . (b x c)``."""
    return (a[:, 0] * (b[:, 1] * c[:, 2] - b[:, 2] * c[:, 1]) + a[:, 1] * (b[:, 2] * c[:, 0] - b[:, 0] * c[:, 2])
            + a[:, 2] * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0]))


def adjoint(S: np.ndarray) -> np.ndarray:
    """[B, 7, 7] with S exp(xi) S^-1 = exp(Ad(S) xi)."""
    R, t, s = decompose(S)
    out = np.zeros((len(S), 7, 7))
    out[:, :3, :3] = s[:, None, None] * R
    out[:, :3, 3:6] = hat(t) @ R
    out[:, :3, 6] = -t
    out[:, 3:6, 3:6] = R
    out[:, 6, 6] = 1.0
    return out


def ad(xi: np.ndarray) -> np.ndarray:
    """[B, 7, 7] Lie-bracket matrix: ad(a) b = [a, b]."""
    rho, phi, sigma = xi[:, :3], xi[:, 3:6], xi[:, 6]
    out = np.zeros((len(xi), 7, 7))
    out[:, :3, :3] = hat(phi) + sigma[:, None, None] * np.eye(3)
    out[:, :3, 3:6] = hat(rho)
    out[:, :3, 6] = -rho
    out[:, 3:6, 3:6] = hat(phi)
    return out
