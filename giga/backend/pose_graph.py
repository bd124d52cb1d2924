"""Sim(3) pose-graph optimisation: Levenberg-Marquardt with analytic Jacobians, sparse solve.

The paper's objective: for every edge (i, j) with measured relative similarity ``D_ij``,
``r_ij = log(D_ij^-1 S_i^-1 S_j)``, summed squared over consecutive-keyframe (odometry) and loop
edges. Poses are perturbed on the right, ``S <- S exp(d)``, giving for ``P = S_i^-1 S_j``::

    J_j = Jr^-1(r),   J_i = -Jr^-1(r) Ad(P^-1),   Jr^-1(r) ~ I + ad(r) / 2 + ad(r)^2 / 12

(the right Jacobian inverse to second order: a pipeline's graph keeps residuals of 0.1-0.3 at its
optimum, metric loops against scale-drifted odometry, where the first-order form alone moves the
converged poses by ~7 mm). With
``M = Jr^-T W Jr^-1`` and ``A = Ad(P^-1)`` an edge adds ``M`` to H_jj, ``-A^T M`` to H_ij and
``A^T M A`` to H_ii: three batched 7x7 products per iteration. The normal equations are assembled
into a fixed sparsity pattern and solved by sparse LDL^T (QDLDL, the symbolic analysis done once);
the first pose is held fixed (gauge). Poses and measurements are first projected onto Sim(3)
(``lie.project``): off the group, these Jacobians are wrong. On the drifting KITTI 00 graph (4541
poses, 77 loops) LM then converges quadratically, in 4 iterations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from giga.backend import lie
from giga.errors import ConfigError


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


#: Default sigmas (translation m, rotation deg, log scale) of an odometry and of a loop edge
#: (``PoseGraphBackend``'s defaults; ``giga-plugins --settings backend/sim3`` lists them).
ODOMETRY_SIGMA = (0.02, 0.05, 0.002)
LOOP_SIGMA = (0.05, 0.1, 0.01)


def information(sigma_translation_m: float, sigma_rotation_deg: float, sigma_log_scale: float) -> np.ndarray:
    """[7] diagonal information (1 / sigma^2) of a Sim(3) residual (rho, phi, sigma)."""
    sigmas = [sigma_translation_m] * 3 + [np.radians(sigma_rotation_deg)] * 3 + [sigma_log_scale]
    if min(sigmas) <= 0:
        raise ConfigError(f"backend.odometry_sigma and backend.loop_sigma must be > 0 (translation m, rotation "
                          f"deg, log scale), got {sigma_translation_m, sigma_rotation_deg, sigma_log_scale}")
    return 1.0 / np.square(sigmas)


@dataclass(frozen=True)
class SolveReport:
    iterations: int
    cost_before: float
    cost_after: float
    rejected: int = 0  # steps that raised the cost (and were undone), of ``iterations``


def on_the_group(poses: np.ndarray, edges: Edges) -> tuple[np.ndarray, Edges]:
    """``poses`` and the edges' measurements projected onto Sim(3) (``lie.project``): what every
    solver starts from."""
    return lie.project(poses), Edges(edges.i, edges.j, lie.project(edges.measured), edges.weight)


def residuals(poses: np.ndarray, edges: Edges) -> np.ndarray:
    """[E, 7] ``log(D^-1 S_i^-1 S_j)``."""
    P = lie.inverse(poses[edges.i]) @ poses[edges.j]
    return lie.log(lie.inverse(edges.measured) @ P)


def cost(poses: np.ndarray, edges: Edges) -> float:
    r = residuals(poses, edges)
    return float(np.sum(edges.weight * r * r))


class _Structure:
    """The fixed sparsity of the upper triangle of the normal equations, computed once and reused
    by every iteration (only the values change).

    Each edge gives three 7x7 blocks, ``[H_ii, H_jj, H_ij]`` stacked kind-major [3, E, 7, 7] (each
    kind contiguous, which numpy's batched products need to be fast). ``assembly`` is a 0/1 sparse matrix
    that sums, from all edges' blocks flattened, the entries landing in the upper triangle (an edge
    whose ``i`` comes after its ``j`` contributes ``H_ij`` transposed) into the CSC data of H: one
    sparse product per iteration. The layout is worked out per 7x7 block (a few thousand) rather
    than per entry (half a million), since every block of H is dense.
    """

    def __init__(self, edges: Edges, free_index: np.ndarray, n_free: int):
        fi, fj = free_index[edges.i], free_index[edges.j]
        self.fi, self.fj, self.size = fi, fj, 7 * n_free
        if np.any((fi == fj) & (fi >= 0)):
            raise ValueError("an edge joins a pose to itself")
        if np.any(np.bincount(np.concatenate([fi[fi >= 0], fj[fj >= 0]]), minlength=n_free) == 0):
            raise ValueError("every free pose needs an edge: the graph is disconnected")
        # source blocks (edge, kind) and the upper-triangle block (brow, bcol) each adds to
        edge = np.arange(len(fi))
        both = (fi >= 0) & (fj >= 0)
        E = len(fi)
        source = np.concatenate([edge[fi >= 0], E + edge[fj >= 0], 2 * E + edge[both]])  # kind-major
        brow = np.concatenate([fi[fi >= 0], fj[fj >= 0], np.minimum(fi, fj)[both]])
        bcol = np.concatenate([fi[fi >= 0], fj[fj >= 0], np.maximum(fi, fj)[both]])
        swap = np.concatenate([np.zeros(int((fi >= 0).sum() + (fj >= 0).sum()), bool), (fi > fj)[both]])
        keys, block_of = np.unique(bcol * n_free + brow, return_inverse=True)  # column-major
        ucol, urow = keys // n_free, keys % n_free
        rank = np.arange(len(keys)) - np.searchsorted(ucol, ucol)  # place in its block column
        off_diagonal = np.bincount(ucol[urow < ucol], minlength=n_free)
        k = np.arange(7)
        counts = (7 * off_diagonal[:, None] + k + 1).ravel()  # column 7 b + kc: blocks above, then kc + 1
        self.indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
        kr, kc = k[:, None], k[None, :]
        position = self.indptr[7 * ucol[:, None, None] + kc] + 7 * rank[:, None, None] + kr  # [U, 7, 7]
        kept = (urow[:, None, None] < ucol[:, None, None]) | (kr <= kc)  # diagonal blocks: upper half
        self.indices = np.empty(self.indptr[-1], dtype=np.int32)
        self.indices[position[kept]] = np.broadcast_to(7 * urow[:, None, None] + kr, position.shape)[kept]
        diagonal_blocks = np.flatnonzero(urow == ucol)
        self.diagonal = position[diagonal_blocks][:, k, k].ravel()
        # every source entry (kr, kc) reads blocks[kind, e, kr, kc], or [kc, kr] when transposed
        within = np.where(swap[:, None, None], kc * 7 + kr, kr * 7 + kc)
        # each source entry adds to one CSC entry (or none): one stored value per column of a CSC
        # assembly matrix, laid out in source order without sorting
        mask = kept[block_of]
        destination = np.full(len(fi) * 3 * 49, -1, dtype=np.int32)
        destination[(source[:, None, None] * 49 + within)[mask]] = position[block_of][mask]
        used = destination >= 0
        self.assembly = sp.csc_matrix(
            (np.ones(int(used.sum())), destination[used], np.concatenate([[0], np.cumsum(used)]).astype(np.int32)),
            shape=(len(self.indices), len(destination)))
        # gradient scatter: entries of b_i (edges with a free i) then b_j
        self.b_i, self.b_j = fi >= 0, fj >= 0
        self.b_index = np.concatenate([(7 * fi[self.b_i, None] + k).ravel(), (7 * fj[self.b_j, None] + k).ravel()])

    def upper(self, blocks: np.ndarray) -> sp.csc_matrix:
        """The upper triangle of H from the [3, E, 7, 7] edge blocks."""
        data = self.assembly @ blocks.ravel()
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))

    def gradient(self, g_i: np.ndarray, g_j: np.ndarray) -> np.ndarray:
        weights = np.concatenate([g_i[self.b_i].ravel(), g_j[self.b_j].ravel()])
        return np.bincount(self.b_index, weights=weights, minlength=self.size)


@dataclass
class _State:
    """The graph evaluated at some poses: what the cost and the linearisation both need."""

    poses: np.ndarray  # [N, 4, 4]
    inverse: np.ndarray  # [N, 4, 4] the poses' inverses
    r: np.ndarray  # [E, 7] residuals
    cost: float

    @classmethod
    def at(cls, poses: np.ndarray, edges: Edges, measured_inverse: np.ndarray) -> _State:
        inverse = lie.inverse(poses)
        r = lie.log(measured_inverse @ (inverse[edges.i] @ poses[edges.j]))
        return cls(poses, inverse, r, float(np.sum(edges.weight * r * r)))



#: Edges linearised per batch: the temporaries of a batch stay well under a few hundred kB, so
#: they are recycled by malloc instead of being mapped and page-faulted afresh (which doubled the
#: time of a whole-graph linearisation on KITTI 00).
BATCH = 512


def _linearise(state: _State, edges: Edges, structure: _Structure,
               blocks: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Edge blocks [3, E, 7, 7] of H (see ``_Structure``; written into ``blocks`` when given) and
    the gradient b [7F] at ``state``."""
    E = len(state.r)
    blocks = np.empty((3, E, 7, 7)) if blocks is None else blocks
    g_i, g_j = np.empty((E, 7)), np.empty((E, 7))
    for lo in range(0, E, BATCH):
        sl = slice(lo, min(lo + BATCH, E))
        r, w = state.r[sl], edges.weight[sl]
        ad = lie.ad(r)
        Jr_inv = np.eye(7) + 0.5 * ad + (ad @ ad) / 12.0  # J_j; J_i = -J_j Ad(P^-1)
        JtW = np.swapaxes(Jr_inv, 1, 2) * w[:, None, :]
        A = lie.adjoint(state.inverse[edges.j[sl]] @ state.poses[edges.i[sl]])  # Ad(P^-1)
        At = np.swapaxes(A, 1, 2)
        np.matmul(JtW, Jr_inv, out=blocks[1, sl])  # H_jj
        np.matmul(-At, blocks[1, sl], out=blocks[2, sl])  # H_ij
        np.matmul(-blocks[2, sl], A, out=blocks[0, sl])  # H_ii
        g_j[sl] = (JtW @ r[:, :, None])[..., 0]
        g_i[sl] = -(At @ g_j[sl, :, None])[..., 0]
    return blocks, structure.gradient(g_i, g_j)


class _Solver:
    """Sparse symmetric solve: QDLDL (LDL^T; AMD ordering and symbolic analysis once, numeric
    refactorisation in place each iteration) when installed, else SciPy's SuperLU."""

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
            self._factor = self._qdldl.Solver(upper, upper=True)
        else:
            self._factor.update(upper, upper=True)
        return self._factor.solve(rhs)


def optimize(poses: np.ndarray, edges: Edges, fixed: tuple[int, ...] = (0,), iterations: int = 30,
             lambda_init: float = 1e-6, tolerance: float = 1e-6) -> tuple[np.ndarray, SolveReport]:
    """Optimised [N, 4, 4] Sim(3) poses, starting from ``poses``; ``fixed`` poses do not move.

    Levenberg-Marquardt on ``H + lambda I`` (the damping gtsam uses too). Marquardt's
    ``lambda diag(H)`` is not used: this graph's soft modes (a 4541-node chain bending between
    loops) have eigenvalues far below 1e-6 of the diagonal, so even lambda = 1e-6 cut each step
    short (14 iterations on KITTI 00 against 4). lambda follows Nielsen's rule: a step is accepted
    when it lowers the cost, lambda then shrinks by up to 3x as the gain ratio ``rho`` (actual
    over predicted decrease) nears 1; after a rejected step it grows by a factor that doubles on
    each further rejection, so bad steps are not repeated at near-unchanged damping.

    Stops after ``iterations``, when a step lowers the cost by less than ``tolerance`` of it, or
    when a rejected step changes it by less than that (converged to rounding); ``rejected`` in the
    report counts the undone steps.
    """
    poses, edges = on_the_group(poses, edges)
    n = len(poses)
    free = np.ones(n, dtype=bool)
    free[list(fixed)] = False
    free_index = np.full(n, -1)
    free_index[free] = np.arange(int(free.sum()))
    structure = _Structure(edges, free_index, int(free.sum()))
    solver = _Solver()
    measured_inverse = lie.inverse(edges.measured)
    state = _State.at(poses, edges, measured_inverse)
    start, lam, grow, done, rejected = state.cost, lambda_init, 2.0, 0, 0
    blocks, b = _linearise(state, edges, structure)
    for done in range(1, iterations + 1):  # noqa: B007 - the count is reported
        H = structure.upper(blocks)
        H.data[structure.diagonal] += lam
        step = solver.solve(H, -b)
        candidate = state.poses.copy()
        candidate[free] = state.poses[free] @ lie.exp(step.reshape(-1, 7))
        new = _State.at(candidate, edges, measured_inverse)
        # relative to the cost, floored where the cost itself is rounding noise (an exact graph)
        small = abs(state.cost - new.cost) <= tolerance * max(state.cost, 1e-12 * start)
        if new.cost < state.cost:
            predicted = float(step @ (lam * step - b))  # decrease of the damped quadratic model
            rho = (state.cost - new.cost) / predicted if predicted > 0 else 1.0
            state, lam, grow = new, lam * max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), 2.0
            if small:
                break
            blocks, b = _linearise(state, edges, structure, blocks)
        elif small:
            break
        else:
            lam, grow, rejected = lam * grow, grow * 2.0, rejected + 1
    return state.poses, SolveReport(done, start, state.cost, rejected)
