"""Fixed-lag smoothing of the frames between the window's keyframes.

A frame between two window keyframes takes its motion from one pair: E against the reference, or
PnP on the reference's points at a few pixels of parallax, where distant points hardly constrain
a step along the optical axis and the frames wander. Once the window has refined its keyframes and
the tracks they share, each run of frames between two anchors (window keyframes, which the window
holds, and stationary frames, which must not move) is re-estimated jointly: every frame's
reprojection of the refined tracks it matched, plus a constant-velocity prior tying it to its
neighbours, the anchors held. Where the points say little (the step along the axis) the prior
interpolates between the refined keyframes; where they say much (sideways, rotation) they decide.
The same prior on the camera's motion as in continuous-time and Gaussian-process smoothers
(Barfoot's "white-noise-on-acceleration" prior), on the frames' discrete poses.

Poses are ``odom_T_cam`` with the camera centre ``t`` and the rotation ``R`` (camera to odometry);
an update is ``t + dt``, ``exp(phi) R`` (a world-frame rotation).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.linalg import solveh_banded
from scipy.spatial.transform import Rotation

from giga.checkpoint import Stateful
from giga.geometry import hat, inverse, make_pose, se3_exp, se3_log
from giga.tracker.dfvo.bundle import robust

#: Gauss-Newton iterations per run of frames (the problem is nearly linear once started from the
#: keyframes' corrections spread over the frames between them).
ITERATIONS = 3
#: Observations further off than this after the first iteration leave the problem (px).
MAX_ERROR_PX = 4.0
#: The prior's standard deviation of the change of rotation per frame: the points fix the rotation
#: well, and the figures hardly move with it (docs/benchmarks.md).
ROTATION_SIGMA_DEG = 0.1
#: Bandwidth of the normal equations: the prior ties each frame's 6 unknowns to the frames up to two away.
BAND = 6 * 2 + 5


@dataclass
class SmoothedFrame:
    """One frame as the tracker reported it, and what the smoother needs of it."""

    index: int  # the frame's index in the sequence
    odom_T_cam: np.ndarray  # [4, 4] the current estimate
    pixels: np.ndarray  # [M, 2] its matched keypoints
    track_ids: np.ndarray  # [M] int64, the track each match continues (-1: none)
    anchor: bool  # held where it is (a stationary frame); window keyframes are anchors too


class FrameSmoother(Stateful):
    """The frames since the window's oldest keyframe, re-estimated after each window adjustment.

    ``acceleration`` is the prior's standard deviation of the change of velocity per frame,
    relative to the speed between the two anchors (0: off).
    """

    STATE = ("_frames",)

    def __init__(self, acceleration: float, huber_px: float, max_frames: int):
        self.acceleration = acceleration
        self.huber_px, self.max_frames = huber_px, max_frames
        self.reset()

    @property
    def enabled(self) -> bool:
        return self.acceleration > 0

    def reset(self) -> None:
        self._frames: deque[SmoothedFrame] = deque(maxlen=max(self.max_frames, 1))

    def add(self, index: int, odom_T_cam: np.ndarray, pixels: np.ndarray, track_ids: np.ndarray,
            anchor: bool = False) -> None:
        if self.enabled:
            self._frames.append(SmoothedFrame(index, odom_T_cam.copy(), pixels, track_ids, anchor))

    def smooth(self, keyframes: dict[int, np.ndarray], track_ids: np.ndarray, positions: np.ndarray,
               K: np.ndarray) -> dict[int, np.ndarray]:
        """Re-estimate the frames among ``keyframes`` (frame index -> refined ``odom_T_cam``, every
        keyframe of the window) against the refined tracks (``track_ids`` sorted, ``positions``
        [T, 3] in the odometry frame); the new ``odom_T_cam`` of every frame that moved."""
        if not self.enabled or len(keyframes) < 2:
            return {}
        while self._frames and self._frames[0].index < min(keyframes):
            self._frames.popleft()  # older than the window: nothing refines them any more
        frames = list(self._frames)
        before = [f.odom_T_cam for f in frames]
        self._move_anchors(frames, keyframes)
        anchor = np.array([f.index in keyframes or f.anchor for f in frames])
        self._solve(frames, anchor, track_ids, positions, K)
        return {f.index: f.odom_T_cam.copy() for f, old in zip(frames, before, strict=True)
                if not np.array_equal(f.odom_T_cam, old)}

    def _move_anchors(self, frames: list[SmoothedFrame], keyframes: dict[int, np.ndarray]) -> None:
        """Keyframes to their refined poses; every other frame carried along by the corrections of
        the keyframes around it, spread in proportion to the path travelled between them (the start
        of the solve, and where a stationary anchor ends up: frames at one place move as one)."""
        known = [(i, f.odom_T_cam, keyframes[f.index]) for i, f in enumerate(frames) if f.index in keyframes]
        corrections = [(i, new @ inverse(old)) for i, old, new in known]
        travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(
            np.stack([f.odom_T_cam[:3, 3] for f in frames]), axis=0), axis=1))])
        for (a, ca), (b, cb) in zip(corrections[:-1], corrections[1:], strict=True):
            step = se3_log(inverse(ca) @ cb)
            length = travelled[b] - travelled[a]
            for j in range(a + 1, b):
                part = (travelled[j] - travelled[a]) / length if length > 0 else (j - a) / (b - a)
                frames[j].odom_T_cam = ca @ se3_exp(step * part) @ frames[j].odom_T_cam
        last_index, last = corrections[-1]
        for j in range(last_index + 1, len(frames)):  # after the newest keyframe: its correction
            frames[j].odom_T_cam = last @ frames[j].odom_T_cam
        for i, _, new in known:
            frames[i].odom_T_cam = new.copy()

    def _solve(self, frames: list[SmoothedFrame], anchor: np.ndarray, track_ids: np.ndarray,
               positions: np.ndarray, K: np.ndarray) -> None:
        """Gauss-Newton over every frame between two anchors at once (a sparse system: each frame is
        tied to its neighbours only), the anchors held."""
        first, last = np.flatnonzero(anchor)[[0, -1]] if anchor.any() else (0, 0)
        free = ~anchor & (np.arange(len(frames)) > first) & (np.arange(len(frames)) < last)
        n = int(free.sum())
        if n == 0:
            return
        unknown = np.cumsum(free) - 1  # frame -> its unknowns' block (valid where free)
        R = np.stack([f.odom_T_cam[:3, :3] for f in frames])
        t = np.stack([f.odom_T_cam[:3, 3] for f in frames])
        prior = self._prior(free, unknown, anchor, t)
        if prior is None:
            return
        frame, X, uv = self._observations([frames[j] for j in np.flatnonzero(free)], track_ids, positions)
        where = np.flatnonzero(free)[frame]  # each observation's frame in ``frames``
        keep = np.ones(len(frame), bool)
        a, b = np.triu_indices(6)  # a frame's own 6x6 block, upper half, in the banded matrix
        block_rows, block_cols = np.tile(BAND + a - b, n), (6 * np.arange(n)[:, None] + b).ravel()
        for iteration in range(ITERATIONS):
            if iteration == 1:  # outliers leave once the first step has settled the frames
                err = _reproject(R[where[keep]], t[where[keep]], X[keep], uv[keep], K)[4]
                keep[np.flatnonzero(keep)[~(err <= MAX_ERROR_PX)]] = False
            f, j = frame[keep], where[keep]
            Xc, z, front, r, err = _reproject(R[j], t[j], X[keep], uv[keep], K)
            weight = robust(r, front, self.huber_px)[0]
            Jp = np.zeros((len(f), 2, 3))
            Jp[:, 0, 0], Jp[:, 0, 2] = K[0, 0] / z, -K[0, 0] * Xc[:, 0] / z**2
            Jp[:, 1, 1], Jp[:, 1, 2] = K[1, 1] / z, -K[1, 1] * Xc[:, 1] / z**2
            JR = Jp @ np.transpose(R[j], (0, 2, 1))
            J = np.concatenate([-JR, JR @ hat(X[keep] - t[j])], axis=2)  # [O, 2, 6]
            WJt = np.transpose(J, (0, 2, 1)) * weight[:, None, None]  # [O, 6, 2]
            blocks = _per_frame(WJt @ J, f, n)
            grads = _per_frame((WJt @ r[:, :, None])[:, :, 0], f, n)
            H, Ate = prior(R, t)  # H: A^T A in upper banded form, a copy
            H[block_rows, block_cols] += blocks[:, a, b].ravel()
            H[BAND] += 1e-6 * (1.0 + H[BAND])
            try:
                step = -solveh_banded(H, Ate + grads.ravel())
            except np.linalg.LinAlgError:
                return
            if not np.isfinite(step).all():
                return
            step = step.reshape(n, 6)
            t[free] += step[:, :3]
            R[free] = Rotation.from_rotvec(step[:, 3:]).as_matrix() @ R[free]
        for i in np.flatnonzero(free):
            frames[i].odom_T_cam = make_pose(R[i], t[i])

    def _prior(self, free: np.ndarray, unknown: np.ndarray, anchor: np.ndarray, t: np.ndarray):
        """The constant-velocity prior's normal equations, as ``prior(R, t) -> (A^T A, A^T e)``, of
        its residuals ``e`` [6n] (the second differences of positions and of rotation steps at each
        free frame, weighted) and their Jacobian ``A`` [6n, 6n], constant (``A^T A`` in upper banded
        form: a frame is tied to the frames up to two away). Each run between two
        anchors is weighted by its own speed along the path; None when the camera did not move."""
        follows = np.maximum(np.cumsum(anchor) - 1, 0)  # the anchor each frame follows: its run
        step = np.linalg.norm(np.diff(t, axis=0), axis=1)
        speed = np.bincount(follows[:-1], weights=step) / np.maximum(np.bincount(follows[:-1]), 1)
        if not speed.max() > 0:
            return None
        speed = np.maximum(speed, 1e-3 * speed.max())[follows[free]]  # per free frame
        w_t, w_r = 1.0 / (self.acceleration * speed), 1.0 / np.deg2rad(ROTATION_SIGMA_DEG)
        centre = np.flatnonzero(free)
        rows, cols, vals = [], [], []
        for offset, c in ((-1, 1.0), (0, -2.0), (1, 1.0)):
            neighbour = centre + offset
            ok = free[neighbour]
            for k in range(6):
                weight = w_t if k < 3 else np.full(len(centre), w_r)
                rows.append(6 * unknown[centre[ok]] + k)
                cols.append(6 * unknown[neighbour[ok]] + k)
                vals.append(c * weight[ok])
        n = len(centre)
        A = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                              shape=(6 * n, 6 * n))
        At = A.T.tocsr()
        AtA = (At @ A).tocoo()
        upper = AtA.row <= AtA.col
        banded = np.zeros((BAND + 1, 6 * n))
        banded[BAND + AtA.row[upper] - AtA.col[upper], AtA.col[upper]] = AtA.data[upper]

        def residuals(R: np.ndarray, t: np.ndarray):
            e_t = (t[centre - 1] - 2 * t[centre] + t[centre + 1]) * w_t[:, None]
            steps = Rotation.from_matrix(R[1:] @ np.transpose(R[:-1], (0, 2, 1))).as_rotvec()  # world-frame
            e_r = (steps[centre] - steps[centre - 1]) * w_r
            return banded.copy(), At @ np.concatenate([e_t, e_r], axis=1).ravel()

        return residuals

    @staticmethod
    def _observations(frames: list[SmoothedFrame], track_ids: np.ndarray, positions: np.ndarray):
        """(frame [O], point [O, 3], pixel [O, 2]) of every match of ``frames`` to a refined track."""
        frame, X, uv = [], [], []
        for k, f in enumerate(frames):
            pos = np.searchsorted(track_ids, f.track_ids)
            hit = (f.track_ids >= 0) & (pos < len(track_ids))
            hit[hit] = track_ids[pos[hit]] == f.track_ids[hit]
            frame.append(np.full(int(hit.sum()), k))
            X.append(positions[pos[hit]])
            uv.append(f.pixels[hit])
        if not frame:
            return np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 2))
        return np.concatenate(frame), np.concatenate(X), np.concatenate(uv)


def _per_frame(values: np.ndarray, f: np.ndarray, n: int) -> np.ndarray:
    """[n, ...] the sums of ``values`` [O, ...] over each frame (``f`` [O] sorted, 0..n-1)."""
    sums = np.zeros((n, *values.shape[1:]))
    if len(values):
        starts = np.searchsorted(f, np.arange(n))
        padded = np.concatenate([values, np.zeros((1, *values.shape[1:]))])  # a frame without any at the end
        sums = np.add.reduceat(padded, starts, axis=0)
        sums[np.bincount(f, minlength=n) == 0] = 0.0
    return sums


def _reproject(R, t, X, uv, K):
    """(camera-frame points [O, 3], depths [O] (1 behind the camera), in front [O], residuals [O, 2],
    errors [O] (inf behind)) of points ``X`` seen at ``uv`` by cameras ``R`` [O, 3, 3], ``t`` [O, 3]."""
    Xc = np.einsum("oji,oj->oi", R, X - t)  # R^T (X - t)
    front = Xc[:, 2] > 1e-6
    z = np.where(front, Xc[:, 2], 1.0)
    r = np.stack([K[0, 0] * Xc[:, 0] / z + K[0, 2], K[1, 1] * Xc[:, 1] / z + K[1, 2]], 1) - uv
    return Xc, z, front, r, np.where(front, np.linalg.norm(r, axis=1), np.inf)

