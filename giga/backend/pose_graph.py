"""Sim(3) pose-graph optimisation: Levenberg-Marquardt with analytic Jacobians, sparse solve.

The paper's objective: for every edge (i, j) with measured relative similarity ``D_ij``,
``r_ij = log(D_ij^-1 S_i^-1 S_j)``, summed squared over consecutive-keyframe (odometry) and loop
edges. Poses are perturbed on the right, ``S <- S exp(d)``, giving for ``P = S_i^-1 S_j``::

    J_j = Jr^-1(r),   J_i = -Jr^-1(r) Ad(P^-1),   Jr^-1(r) ~ I + ad(r) / 2

(the right Jacobian inverse to first order, exact at the optimum where r -> 0). The normal
equations are assembled block-wise in numpy and solved with SciPy's sparse LU; the first pose is
held fixed (gauge).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from giga.backend import lie


@dataclass(frozen=True)
class Edges:
    """Relative constraints ``i_T_j`` (Sim(3)) between pose indices, with a weight each."""

    i: np.ndarray  # [E] int
    j: np.ndarray  # [E] int
    measured: np.ndarray  # [E, 4, 4] i_T_j
    weight: np.ndarray  # [E, 7] diagonal information (1 / sigma^2) of each residual component

    def __post_init__(self) -> None:
        n = len(self.i)
        if not (len(self.j) == len(self.measured) == len(self.weight) == n) or self.weight.shape[1:] != (7,):
            raise ValueError("edge arrays must have one entry per edge, weights [E, 7]")


@dataclass(frozen=True)
class SolveReport:
    iterations: int
    cost_before: float
    cost_after: float


def residuals(poses: np.ndarray, edges: Edges) -> np.ndarray:
    """[E, 7] ``log(D^-1 S_i^-1 S_j)``."""
    P = lie.inverse(poses[edges.i]) @ poses[edges.j]
    return lie.log(lie.inverse(edges.measured) @ P)


def cost(poses: np.ndarray, edges: Edges) -> float:
    r = residuals(poses, edges)
    return float(np.sum(edges.weight * r * r))


class _Structure:
    """The fixed sparsity of the upper triangle of the normal equations, computed once and reused
    by every iteration (only the values change)."""

    def __init__(self, edges: Edges, free_index: np.ndarray, n_free: int):
        fi, fj = free_index[edges.i], free_index[edges.j]
        self.fi, self.fj, self.size = fi, fj, 7 * n_free
        self.pairs = []  # (row Jacobian, column Jacobian, edge mask): the H blocks in the upper triangle
        rows, cols = [], []
        for a, b in ((0, 0), (1, 1), (0, 1), (1, 0)):
            fa, fb = (fi, fj)[a], (fi, fj)[b]
            both = (fa >= 0) & (fb >= 0) & (fa <= fb) if a != b else (fa >= 0)
            self.pairs.append((a, b, both))
            rows.append(fa[both])
            cols.append(fb[both])
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        k = np.arange(7)
        R = 7 * rows[:, None, None] + k[None, :, None]
        C = 7 * cols[:, None, None] + k[None, None, :]
        R, C = np.broadcast_arrays(R, C)
        upper = (R <= C).ravel()  # diagonal blocks contribute their upper half only
        self.keep = upper
        linear = (C.ravel() * self.size + R.ravel())[upper]  # column-major: CSC order
        unique, self.entry_of = np.unique(linear, return_inverse=True)
        self.indices = (unique % self.size).astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(unique // self.size, minlength=self.size))])
        self.indptr = self.indptr.astype(np.int32)
        self.n_data = len(unique)
        column = np.repeat(np.arange(self.size), np.diff(self.indptr))
        self.diagonal = np.flatnonzero(self.indices == column)

    def upper(self, blocks: np.ndarray) -> sp.csc_matrix:
        data = np.bincount(self.entry_of, weights=blocks.ravel()[self.keep], minlength=self.n_data)
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))


def _linearise(poses, edges, structure: _Structure):
    """Block data of H (upper triangle) and the gradient b [7F] at ``poses``."""
    P = lie.inverse(poses[edges.i]) @ poses[edges.j]
    r = lie.log(lie.inverse(edges.measured) @ P)  # [E, 7]
    Jr_inv = np.eye(7) + 0.5 * lie.ad(r)
    J = (-Jr_inv @ lie.adjoint(lie.inverse(P)), Jr_inv)  # (J_i, J_j)
    w = edges.weight  # [E, 7]
    JtW = [np.swapaxes(Jk, 1, 2) * w[:, None, :] for Jk in J]  # [E, 7, 7] J^T W
    b = np.zeros((structure.size // 7, 7))
    for f, jtw in ((structure.fi, JtW[0]), (structure.fj, JtW[1])):
        ok = f >= 0
        np.add.at(b, f[ok], (jtw[ok] @ r[ok, :, None])[..., 0])
    blocks = np.concatenate([JtW[a][m] @ J[bb][m] for a, bb, m in structure.pairs])
    return blocks, b.ravel()


class _Solver:
    """Sparse symmetric solve: QDLDL (LDL^T, refactorised in place each iteration) when installed,
    else SciPy's SuperLU."""

    def __init__(self):
        try:
            import qdldl
        except ImportError:
            qdldl = None
        self._qdldl, self._factor = qdldl, None

    def solve(self, upper: sp.csc_matrix, rhs: np.ndarray) -> np.ndarray:
        if self._qdldl is None:
            full = upper + sp.triu(upper, k=1).T
            return spsolve(full.tocsc(), rhs, permc_spec="MMD_AT_PLUS_A")
        if self._factor is None:
            self._factor = self._qdldl.Solver(upper)
        else:
            self._factor.update(upper)
        return self._factor.solve(rhs)


def optimize(poses: np.ndarray, edges: Edges, fixed: tuple[int, ...] = (0,), iterations: int = 30,
             lambda_init: float = 1e-6, tolerance: float = 1e-6) -> tuple[np.ndarray, SolveReport]:
    """Optimised [N, 4, 4] Sim(3) poses, starting from ``poses``; ``fixed`` poses do not move.

    Stops after ``iterations``, or when a step lowers the cost by less than ``tolerance`` of it.
    lambda is halved after a successful step and doubled after a rejected one (the reference's
    schedule), damping the diagonal (Marquardt).
    """
    poses = np.array(poses, dtype=np.float64)
    n = len(poses)
    free = np.ones(n, dtype=bool)
    free[list(fixed)] = False
    free_index = np.full(n, -1)
    free_index[free] = np.arange(int(free.sum()))
    structure = _Structure(edges, free_index, int(free.sum()))
    solver = _Solver()
    current = cost(poses, edges)
    start, lam, done = current, lambda_init, 0
    blocks, b = _linearise(poses, edges, structure)
    for done in range(1, iterations + 1):  # noqa: B007 - the count is reported
        H = structure.upper(blocks)
        H.data[structure.diagonal] *= 1.0 + lam
        step = solver.solve(H, -b).reshape(-1, 7)
        candidate = poses.copy()
        candidate[free] = poses[free] @ lie.exp(step)
        new = cost(candidate, edges)
        if new < current:
            converged = (current - new) <= tolerance * current
            poses, current, lam = candidate, new, lam / 2.0
            if converged:
                break
            blocks, b = _linearise(poses, edges, structure)
        else:
            lam *= 2.0
    return poses, SolveReport(done, start, current)
