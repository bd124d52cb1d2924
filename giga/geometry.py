"""SE(3) and Sim(3) on the host: 4x4 float64 numpy matrices, one convention.

A pose is ``world_T_cam``: it maps points from the camera frame to the world frame,
``p_world = T[:3, :3] @ p_cam + T[:3, 3]``. A Sim(3) element is stored the same way with the
scale folded into the rotation block, ``[[s R, t], [0, 1]]``, so composition and point transfer are
plain matrix products for both groups. Tangent vectors are ordered ``(rho[3], phi[3])`` for SE(3)
and ``(rho[3], phi[3], sigma)`` for Sim(3), with ``s = exp(sigma)``.
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-10
ROTATION_TOLERANCE = 1e-3  # on |R^T R - I|: loose enough for poses printed with 6 digits (KITTI)


def hat(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric matrices of 3-vectors, [..., 3] -> [..., 3, 3]: ``hat(a) @ b == cross(a, b)``."""
    v = np.asarray(v, dtype=np.float64)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def make_pose(rotation: np.ndarray, translation: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """4x4 matrix from a rotation [3, 3], a translation [3] and an optional scale."""
    T = np.eye(4)
    T[:3, :3] = scale * np.asarray(rotation, dtype=np.float64)
    T[:3, 3] = np.asarray(translation, dtype=np.float64)
    return T


def sim3_scale(T: np.ndarray) -> float:
    """The scale of a Sim(3) matrix (1 for SE(3))."""
    return float(np.cbrt(np.linalg.det(T[:3, :3])))


def decompose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(rotation [3, 3], translation [3], scale) of an SE(3) or Sim(3) matrix."""
    s = sim3_scale(T)
    return T[:3, :3] / s, T[:3, 3].copy(), s


def inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of an SE(3) or Sim(3) matrix, without a general matrix inverse."""
    R, t, s = decompose(T)
    Ti = np.eye(4)
    Ti[:3, :3] = R.T / s
    Ti[:3, 3] = -(R.T @ t) / s
    return Ti


def relative(T_a: np.ndarray, T_b: np.ndarray) -> np.ndarray:
    """``a_T_b`` from two world poses: the motion that takes frame b into frame a."""
    return inverse(T_a) @ T_b


def transform_points(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to points [N, 3]."""
    return points @ T[:3, :3].T + T[:3, 3]


def so3_exp(phi: np.ndarray) -> np.ndarray:
    """Rotation matrix of an axis-angle vector (Rodrigues)."""
    theta = float(np.linalg.norm(phi))
    K = hat(phi)
    if theta < _EPS:
        return np.eye(3) + K + 0.5 * K @ K
    return (
        np.eye(3)
        + np.sin(theta) / theta * K
        + (1.0 - np.cos(theta)) / theta**2 * K @ K
    )


def so3_log(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector of a rotation matrix, robust near 0 and pi."""
    cos = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    theta = float(np.arccos(cos))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta < 1e-6:
        return 0.5 * w
    if np.pi - theta < 1e-4:
        # Near pi the antisymmetric part vanishes: read the axis off the symmetric part.
        B = (R + np.eye(3)) / 2.0
        axis = np.sqrt(np.clip(np.diag(B), 0.0, None))
        i = int(np.argmax(axis))
        axis = B[i] / max(axis[i], _EPS)
        axis /= np.linalg.norm(axis)
        if np.dot(axis, w) < 0:
            axis = -axis
        return theta * axis
    return theta / (2.0 * np.sin(theta)) * w


def rotation_angle_deg(R: np.ndarray) -> float:
    """Geodesic angle of a rotation matrix, in degrees."""
    return float(np.degrees(np.linalg.norm(so3_log(R))))


def _so3_left_jacobian(phi: np.ndarray) -> np.ndarray:
    theta = float(np.linalg.norm(phi))
    K = hat(phi)
    if theta < 1e-6:
        return np.eye(3) + 0.5 * K + K @ K / 6.0
    return (
        np.eye(3)
        + (1.0 - np.cos(theta)) / theta**2 * K
        + (theta - np.sin(theta)) / theta**3 * K @ K
    )


def se3_exp(xi: np.ndarray) -> np.ndarray:
    """SE(3) matrix of a tangent vector (rho, phi)."""
    rho, phi = xi[:3], xi[3:6]
    return make_pose(so3_exp(phi), _so3_left_jacobian(phi) @ rho)


def se3_log(T: np.ndarray) -> np.ndarray:
    """Tangent vector (rho, phi) of an SE(3) matrix."""
    phi = so3_log(T[:3, :3])
    rho = np.linalg.solve(_so3_left_jacobian(phi), T[:3, 3])
    return np.concatenate([rho, phi])


def _sim3_V(phi: np.ndarray, sigma: float) -> np.ndarray:
    """The matrix V with t = V rho in the Sim(3) exponential (Strasdat 2012)."""
    theta = float(np.linalg.norm(phi))
    K = hat(phi)
    I = np.eye(3)
    if abs(sigma) < 1e-8:
        A, C = 1.0, 1.0
    else:
        A = (np.exp(sigma) - 1.0) / sigma
        C = A
    if theta < 1e-6:
        if abs(sigma) < 1e-8:
            return I + 0.5 * K + K @ K / 6.0
        s = np.exp(sigma)
        B = ((sigma - 1.0) * s + 1.0) / sigma**2
        Cq = (s * (sigma**2 - 2 * sigma + 2) - 2) / (2 * sigma**3)
        return C * I + B * K + Cq * K @ K
    s = np.exp(sigma)
    a = s * np.sin(theta)
    b = s * np.cos(theta)
    c = theta**2 + sigma**2
    if abs(sigma) < 1e-8:
        B = (1.0 - np.cos(theta)) / theta**2
        Cq = (theta - np.sin(theta)) / theta**3
    else:
        B = (a * sigma + (1.0 - b) * theta) / (theta * c)
        Cq = (C - ((b - 1.0) * sigma + a * theta) / c) / theta**2
    return C * I + B * K + Cq * K @ K


def sim3_exp(xi: np.ndarray) -> np.ndarray:
    """Sim(3) matrix of a tangent vector (rho, phi, sigma)."""
    rho, phi, sigma = xi[:3], xi[3:6], float(xi[6])
    return make_pose(so3_exp(phi), _sim3_V(phi, sigma) @ rho, np.exp(sigma))


def sim3_log(T: np.ndarray) -> np.ndarray:
    """Tangent vector (rho, phi, sigma) of a Sim(3) matrix."""
    R, t, s = decompose(T)
    phi = so3_log(R)
    sigma = float(np.log(s))
    rho = np.linalg.solve(_sim3_V(phi, sigma), t)
    return np.concatenate([rho, phi, [sigma]])


def is_finite_pose(T: np.ndarray) -> bool:
    """True when a 4x4 pose has only finite entries and a non-degenerate rotation block."""
    T = np.asarray(T)
    return bool(T.shape == (4, 4) and np.all(np.isfinite(T)) and abs(np.linalg.det(T[:3, :3])) > 1e-12)


def _pose_errors(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per pose of [N, 4, 4]: (finite [N] bool, largest |last row - [0, 0, 0, 1]| [N], largest entry of
    |R^T R - I| [N], det R [N]); the three numbers are those of the pose with non-finite entries zeroed."""
    poses = np.asarray(poses, dtype=np.float64)
    finite = np.all(np.isfinite(poses), axis=(1, 2))
    poses = np.where(np.isfinite(poses), poses, 0.0)
    R = poses[:, :3, :3]
    with np.errstate(over="ignore", invalid="ignore"):  # entries of 1e200 give inf errors: invalid, as they should
        last_row = np.max(np.abs(poses[:, 3] - [0.0, 0.0, 0.0, 1.0]), axis=1)
        ortho = np.max(np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)), axis=(1, 2))
        det = np.linalg.det(R)
    return finite, last_row, ortho, det


def invalid_poses(poses: np.ndarray, tol: float = ROTATION_TOLERANCE) -> np.ndarray:
    """[N] bool: which of poses [N, 4, 4] are not finite SE(3) poses (orthonormal rotation with det 1,
    last row [0, 0, 0, 1], all within ``tol``)."""
    finite, last_row, ortho, det = _pose_errors(poses)
    return ~finite | (last_row > tol) | (ortho > tol) | (det <= 0.0)  # orthonormal and det > 0: det 1


def pose_problem(T: np.ndarray, tol: float = ROTATION_TOLERANCE) -> str | None:
    """Why the 4x4 ``T`` is not a finite SE(3) pose (``invalid_poses``), as a phrase for a message;
    None when it is one."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4):
        return f"the pose has shape {T.shape}, not 4x4"
    (finite,), (last_row,), (ortho,), (det,) = _pose_errors(T[None])
    if not finite:
        return "the pose holds non-finite values"
    if last_row > tol:
        return f"the last row is {np.round(T[3], 6).tolist()}, not [0, 0, 0, 1]"
    if ortho > tol:
        return f"the rotation is not orthonormal (|R^T R - I| = {ortho:.2g})"
    if det <= 0.0:
        return f"the rotation has determinant {det:.3g}, not 1 (a reflection)"
    return None


def is_valid_pose(T: np.ndarray, tol: float = ROTATION_TOLERANCE) -> bool:
    """True for a finite SE(3) pose: orthonormal rotation with det 1 and last row [0, 0, 0, 1]."""
    return pose_problem(T, tol) is None


def project_to_se3(poses: np.ndarray) -> np.ndarray:
    """[..., 4, 4] copies of finite poses with each rotation block replaced by its nearest rotation (SVD).

    Divides out a Sim(3) scale and any drift from orthonormality; a reflection becomes the nearest
    proper rotation. The last row is reset to [0, 0, 0, 1].
    """
    poses = np.array(poses, dtype=np.float64)
    U, _, Vt = np.linalg.svd(poses[..., :3, :3])
    flip = np.linalg.det(U @ Vt) < 0
    U[flip, :, 2] *= -1.0  # keep det +1
    poses[..., :3, :3] = U @ Vt
    poses[..., 3, :] = [0.0, 0.0, 0.0, 1.0]
    return poses
