"""Relative pose from 2D-2D matches as DF-VO estimates it: essential matrix vs homography by GRIC.

Points are pixels of the original image, ``ref`` the earlier view and ``cur`` the new one. The motion
is ``ref_T_cur`` (``X_ref = R X_cur + t``) with a unit translation: two views fix the direction
of travel, never its length, which ``scale.py`` and the tracker supply.

Why GRIC: a homography explains the matches just as well as an essential matrix when the camera
only turns, barely moves, or sees a single plane; E is then ill-conditioned and its translation a
random direction. Torr's Geometric Robust Information Criterion compares the two fits while
charging each model for its parameters (k) and for the structure it leaves free per match (d: a
depth for E, nothing off the plane for H), so E wins only when the parallax it explains is worth a
free depth per point. When H wins, the caller reads the motion as a rotation (``R`` fitted to H's
inliers, ``t = 0``) or turns to PnP.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from giga.geometry import hat, make_pose

#: A correspondence is one point of R^4 (two pixels): the "r" of GRIC.
GRIC_R = 4
#: (d, k) of each model: the dimension of the structure it leaves (a 3D point for E and F, a
#: plane coordinate for H) and its degrees of freedom, as in Torr (1998) and DF-VO.
GRIC_MODELS = {"E": (3, 5), "F": (3, 7), "H": (2, 8)}
#: Floor of the estimated match noise: keeps GRIC finite on noise-free (synthetic) matches.
MIN_SIGMA_PX = 0.1
#: Robust estimators (E, H): OpenCV's plain RANSAC (the reference), or USAC, whose local
#: optimisation and final polish over the inliers give E 2-3x lower trajectory error on KITTI, and
#: whose fast variant finds H in a tenth of RANSAC's time.
ESTIMATORS = {"ransac": (cv2.RANSAC, cv2.RANSAC), "usac": (cv2.USAC_ACCURATE, cv2.USAC_FAST)}
#: recoverPose's cheirality test counts only points nearer than 50 baselines (its default). At
#: walking speed or a slow start most of the scene lies further, so the decomposition is chosen by
#: every point in front of both cameras (any distance), while E is judged and its inliers kept on
#: the near points alone, whose depth the baseline can resolve.
CHOICE_DISTANCE_BASELINES = 1e6
NEAR_BASELINES = 50.0


@dataclass(frozen=True)
class TwoViewSettings:
    """E against H by GRIC (``tracker.two_view``)."""

    estimator: str = "usac"  # E and H: ransac (OpenCV RANSAC, the reference) | usac (LO-RANSAC with a final polish)
    e_threshold_px: float = 0.2  # E inlier threshold (Sampson distance, px)
    e_prob: float = 0.999  # RANSAC confidence of E
    h_threshold_px: float = 1.0  # homography RANSAC threshold (px)
    gric_sigma_px: float = 0.8  # match noise assumed by GRIC
    # never | monocular | always: GRIC uses the matches' own noise (MAD of E's residuals) when below
    # gric_sigma_px. Monocular: H there means PnP on the tracker's own, noisier structure, so H must
    # win only on real degeneracy
    gric_adaptive_sigma: str = "monocular"
    # more than this share of the matches must lie in front of both cameras, within 50 baselines
    min_cheirality_ratio: float = 0.1

    def __post_init__(self) -> None:
        if self.estimator not in ESTIMATORS:
            raise ValueError(f"estimator must be one of {sorted(ESTIMATORS)}, got {self.estimator!r}")
        if self.gric_adaptive_sigma not in ("never", "monocular", "always"):
            raise ValueError(f"gric_adaptive_sigma must be never, monocular or always, got "
                             f"{self.gric_adaptive_sigma!r}")

    def arguments(self) -> dict:
        """Keyword arguments of ``estimate_two_view`` (all but ``adaptive_sigma``)."""
        return dict(estimator=self.estimator, e_threshold_px=self.e_threshold_px, prob=self.e_prob,
                    h_threshold_px=self.h_threshold_px, sigma_px=self.gric_sigma_px,
                    min_cheirality_ratio=self.min_cheirality_ratio)


@dataclass(frozen=True)
class StructureSettings:
    """Which matches of a pair become points (``tracker.structure``)."""

    threshold_px: float = 1.0  # matches within this of the final epipolar geometry are triangulated
    min_parallax_deg: float = 0.3  # points seen under a smaller angle are not used (their depth is mostly noise)

def _homogeneous(pts: np.ndarray) -> np.ndarray:
    return np.hstack([pts, np.ones((len(pts), 1))])


def epipolar_residuals(F: np.ndarray, pts_cur: np.ndarray, pts_ref: np.ndarray) -> np.ndarray:
    """[M] squared Sampson distances (px^2) of matches to ``x_ref^T F x_cur = 0``."""
    x1, x2 = _homogeneous(pts_cur), _homogeneous(pts_ref)  # [M, 3]
    Fx1 = x1 @ F.T  # [M, 3] epipolar lines in ref
    Ftx2 = x2 @ F  # [M, 3] epipolar lines in cur
    algebraic = np.sum(x2 * Fx1, axis=1)
    norm = Fx1[:, 0] ** 2 + Fx1[:, 1] ** 2 + Ftx2[:, 0] ** 2 + Ftx2[:, 1] ** 2
    return algebraic**2 / np.maximum(norm, 1e-300)


def homography_residuals(H: np.ndarray, pts_cur: np.ndarray, pts_ref: np.ndarray) -> np.ndarray:
    """[M] squared Sampson distances (px^2) of matches to ``x_ref ~ H x_cur``.

    The first-order distance in the joint 4D space, the same measure as ``epipolar_residuals``,
    so the two GRIC scores compare like with like.
    """
    u2, v2 = pts_ref[:, 0], pts_ref[:, 1]
    x1 = _homogeneous(pts_cur)
    h1, h2, h3 = x1 @ H[0], x1 @ H[1], x1 @ H[2]  # [M] each
    e = np.stack([u2 * h3 - h1, v2 * h3 - h2], axis=1)  # [M, 2] algebraic errors
    # Jacobian [M, 2, 4] of e with respect to (u1, v1, u2, v2).
    J = np.zeros((len(x1), 2, 4))
    J[:, 0, 0], J[:, 0, 1], J[:, 0, 2] = u2 * H[2, 0] - H[0, 0], u2 * H[2, 1] - H[0, 1], h3
    J[:, 1, 0], J[:, 1, 1], J[:, 1, 3] = v2 * H[2, 0] - H[1, 0], v2 * H[2, 1] - H[1, 1], h3
    JJt = J @ J.transpose(0, 2, 1)  # [M, 2, 2]
    a, b, d = JJt[:, 0, 0], JJt[:, 0, 1], JJt[:, 1, 1]
    det = np.maximum(a * d - b * b, 1e-300)
    return (d * e[:, 0] ** 2 - 2 * b * e[:, 0] * e[:, 1] + a * e[:, 1] ** 2) / det


def gric(residuals_sq: np.ndarray, sigma: float, model: str) -> float:
    """Torr's GRIC of a model fitted to ``n`` matches (lower is better).

    ``sum(min(e^2 / sigma^2, lambda3 (r - d))) + lambda1 d n + lambda2 k`` with lambda1 = log r,
    lambda2 = log(r n) and lambda3 = 2: residuals beyond the cap count as outliers at a fixed cost.
    """
    d, k = GRIC_MODELS[model]
    n = len(residuals_sq)
    rho = np.minimum(residuals_sq / sigma**2, 2.0 * (GRIC_R - d))
    return float(rho.sum() + np.log(GRIC_R) * d * n + np.log(GRIC_R * n) * k)


def rotation_from_bearings(pts_ref: np.ndarray, pts_cur: np.ndarray, K: np.ndarray) -> np.ndarray:
    """ref_R_cur of a camera turning on the spot, fitted to matches [M, 2] (Kabsch on unit rays).

    Fitting the 3 rotation parameters directly is far more precise than reading them off the
    fitted homography, whose 5 extra degrees of freedom soak up noise (0.25 deg vs 0.003 deg at
    0.3 px on a KITTI-sized image).
    """
    K_inv = np.linalg.inv(K)
    b_ref, b_cur = _homogeneous(pts_ref) @ K_inv.T, _homogeneous(pts_cur) @ K_inv.T
    b_ref /= np.linalg.norm(b_ref, axis=1, keepdims=True)
    b_cur /= np.linalg.norm(b_cur, axis=1, keepdims=True)
    U, _, Vt = np.linalg.svd(b_ref.T @ b_cur)  # maximise sum b_ref . (R b_cur)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    return U @ D @ Vt


def rotation_free_flow(pts_ref: np.ndarray, pts_cur: np.ndarray, K: np.ndarray, ref_R_cur: np.ndarray) -> np.ndarray:
    """[M] px the matches moved once the rotation is taken out: what translation alone did (parallax).

    A camera that only turns moves every pixel by the homography ``K R K^-1``; what remains is
    the parallax that makes depth (and the length of the translation) measurable.
    """
    x = _homogeneous(pts_cur) @ (K @ ref_R_cur @ np.linalg.inv(K)).T
    with np.errstate(divide="ignore", invalid="ignore"):
        rotated = x[:, :2] / x[:, 2:3]
    return np.nan_to_num(np.linalg.norm(pts_ref - rotated, axis=1), nan=np.inf)


@dataclass(frozen=True)
class TwoView:
    """The outcome of the model selection for one pair of views."""

    model: str  # "E": a valid essential matrix; "H": the homography won; "fail": E won but failed cheirality
    R: np.ndarray  # [3, 3] ref_R_cur (from E, or the rotation-only fit to H's inliers)
    t: np.ndarray  # [3] unit ref_t_cur (zeros unless model == "E")
    inliers: np.ndarray  # [M] bool: E inliers in front of both cameras (H inliers under "H")
    gric_e: float
    gric_h: float

    @property
    def ref_T_cur(self) -> np.ndarray:
        return make_pose(self.R, self.t)


def _ransac(p_cur, p_ref, K, estimator, e_threshold_px, h_threshold_px, prob, tries: int = 3):
    """(E, E inlier mask, H, H inlier mask) by OpenCV's RANSAC, or None.

    OpenCV's minimal solvers raise on some degenerate samples (repeated points, as ORB's pyramid
    produces); RANSAC's sampling follows the point order, so a shuffled retry draws other samples.
    """
    e_method, h_method = ESTIMATORS[estimator]
    order = np.arange(len(p_cur))
    rng = np.random.default_rng(0)
    for _ in range(tries):
        try:
            H, h_mask = cv2.findHomography(p_cur[order], p_ref[order], h_method, h_threshold_px, confidence=0.99)
            E, e_mask = cv2.findEssentialMat(p_cur[order], p_ref[order], K, e_method, prob, e_threshold_px)
        except cv2.error:
            order = rng.permutation(len(p_cur))
            continue
        if E is None or H is None or E.shape[0] < 3 or not (np.isfinite(E).all() and np.isfinite(H).all()):
            return None
        back = np.argsort(order)
        return E[:3], e_mask[back], H, h_mask[back]  # E: the best of several solutions comes first
    return None


def _mad(residuals_sq: np.ndarray) -> float:
    """Robust standard deviation (px) of matches from their squared Sampson distances to E."""
    return float(1.4826 * np.median(np.sqrt(residuals_sq)))


def match_noise_px(pts_ref: np.ndarray, pts_cur: np.ndarray, K: np.ndarray) -> float:
    """The matches' localisation noise (px): MAD of their distances to a USAC essential matrix; inf if none."""
    if len(pts_ref) < 8:
        return float("inf")
    try:
        E, _ = cv2.findEssentialMat(pts_cur, pts_ref, K, cv2.USAC_ACCURATE, 0.999, 1.0)
    except cv2.error:
        return float("inf")
    if E is None or E.shape[0] < 3:
        return float("inf")
    K_inv = np.linalg.inv(K)
    return _mad(epipolar_residuals(K_inv.T @ E[:3] @ K_inv, pts_cur, pts_ref))


def estimate_two_view(
    pts_ref: np.ndarray,
    pts_cur: np.ndarray,
    K: np.ndarray,
    estimator: str = "usac",
    e_threshold_px: float = 0.2,
    h_threshold_px: float = 1.0,
    prob: float = 0.999,
    sigma_px: float = 0.8,
    adaptive_sigma: bool = False,
    min_cheirality_ratio: float = 0.1,
) -> TwoView | None:
    """E vs H on matches ``pts_ref[i] <-> pts_cur[i]`` ([M, 2] px each); None when neither fits."""
    m = len(pts_ref)
    if m < 8:
        return None
    p_ref, p_cur = np.ascontiguousarray(pts_ref, np.float64), np.ascontiguousarray(pts_cur, np.float64)
    found = _ransac(p_cur, p_ref, K, estimator, e_threshold_px, h_threshold_px, prob)
    if found is None:
        return None
    E, e_mask, H, h_mask = found
    K_inv = np.linalg.inv(K)
    F = K_inv.T @ E @ K_inv
    res_e = epipolar_residuals(F, p_cur, p_ref)
    if adaptive_sigma:  # the matches' own noise, never above sigma_px
        sigma_px = float(np.clip(_mad(res_e), MIN_SIGMA_PX, sigma_px))
    gric_e = gric(res_e, sigma_px, "E")
    gric_h = gric(homography_residuals(H, p_cur, p_ref), sigma_px, "H")
    if gric_h <= gric_e:
        h_inliers = h_mask.ravel() > 0
        R = rotation_from_bearings(p_ref[h_inliers], p_cur[h_inliers], K)
        return TwoView("H", R, np.zeros(3), h_inliers, gric_e, gric_h)
    inliers = e_mask.ravel() > 0
    try:  # cheirality of E's inliers only: half the cost of passing all matches with a mask
        _, R, t, front, X = cv2.recoverPose(
            E, p_cur[inliers], p_ref[inliers], K, distanceThresh=CHOICE_DISTANCE_BASELINES)
    except cv2.error:
        return None
    with np.errstate(divide="ignore", invalid="ignore"):  # points at infinity have X[3] = 0
        X = X[:3] / X[3]
        near = (front.ravel() > 0) & (X[2] < NEAR_BASELINES) & ((R @ X + t)[2] < NEAR_BASELINES)
    inliers[inliers] = near
    model = "E" if near.sum() > min_cheirality_ratio * m else "fail"
    return TwoView(model, R, t.ravel() / max(np.linalg.norm(t), 1e-12), inliers, gric_e, gric_h)


def epipolar_inliers(
    pts_ref: np.ndarray, pts_cur: np.ndarray, K: np.ndarray, ref_T_cur: np.ndarray, threshold_px: float
) -> np.ndarray:
    """[M] bool: matches within ``threshold_px`` (Sampson) of the epipolar geometry of a known motion."""
    R, t = ref_T_cur[:3, :3], ref_T_cur[:3, 3]
    E = hat(t / max(np.linalg.norm(t), 1e-12)) @ R  # x_ref^T E x_cur = 0
    K_inv = np.linalg.inv(K)
    return epipolar_residuals(K_inv.T @ E @ K_inv, pts_cur, pts_ref) < threshold_px**2


def triangulate(
    pts_ref: np.ndarray, pts_cur: np.ndarray, K: np.ndarray, ref_T_cur: np.ndarray, min_parallax_deg: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Points [M, 3] in the ref camera frame from matches [M, 2] and the motion, and their parallax [M] (rad).

    Points that are not finite, not in front of both cameras or seen under less than
    ``min_parallax_deg`` (their depth is mostly noise) are nan, with parallax 0.
    """
    if len(pts_ref) == 0:
        return np.zeros((0, 3)), np.zeros(0)
    K_inv = np.linalg.inv(K)
    ray_ref = _homogeneous(pts_ref) @ K_inv.T  # [M, 3] normalised coordinates
    ray_cur = _homogeneous(pts_cur) @ K_inv.T
    R, t = ref_T_cur[:3, :3], ref_T_cur[:3, 3]
    P_ref = np.hstack([np.eye(3), np.zeros((3, 1))])
    P_cur = np.hstack([R.T, -(R.T @ t)[:, None]])  # cur_T_ref
    Xh = cv2.triangulatePoints(P_ref, P_cur, ray_ref[:, :2].T, ray_cur[:, :2].T)  # [4, M]
    with np.errstate(divide="ignore", invalid="ignore"):
        X = (Xh[:3] / Xh[3]).T  # [M, 3]
        to_cur = X - t  # rays from both centres to the point, in the ref frame
        cos = np.sum(X * to_cur, axis=1) / (np.linalg.norm(X, axis=1) * np.linalg.norm(to_cur, axis=1))
    parallax = np.arccos(np.clip(np.nan_to_num(cos, nan=1.0), -1.0, 1.0))
    X_cur = to_cur @ R  # R^T (X - t), row-wise
    valid = np.all(np.isfinite(X), axis=1) & (X[:, 2] > 0) & (X_cur[:, 2] > 0)
    valid &= parallax >= np.radians(min_parallax_deg)
    X[~valid] = np.nan
    return X, np.where(valid, parallax, 0.0)
