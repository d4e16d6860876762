"""Shares consistent with the task targets, and the projection of sampled shares onto them.

With the task Jacobian J, targets r_t and per-agent target y_t, the law's
noise-free steady state is y* = J^+ r_t + y_t P s, P = I - J^+ J
(`controllers.law`). The shares s are *feasible* when that is "at the
shares": y* = y_t s + c 1_N for some c, i.e. the disagreement on
y_i - y_t s_i vanishes as in the paper's theorem 2. Written out:

    y_t Q J s = Q r_t   and   1^T s = 1,
    Q = I_k - g g^T / (g^T g),  g = J 1_N      (if 1_N is in range(J^T); else Q = I_k)

(Q removes the total's direction, which the common c absorbs). For J = 1_N^T
every s summing to 1 is feasible; for force + moment with equal lever arms
l = a [-1, -1, 1, 1] and moment target 0, it is l^T s = 0: each person carries
half. These are the linear constraints C s = d of `ShareConstraints`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.optimize

from controllers import task_space

RANK_TOLERANCE = 1e-9
"""Singular values of C below this (relative to the largest) count as zero."""


@dataclasses.dataclass(frozen=True, eq=False)
class ShareConstraints:
    """The feasible shares {s : C s = d} (within [0, 1]^N for sampled and fixed shares).

    Attributes:
      matrix: (m, N) C, its rows orthonormal (redundant constraints dropped).
      rhs: (m,) d.
    """

    matrix: np.ndarray
    rhs: np.ndarray

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, ShareConstraints) and np.array_equal(self.matrix, other.matrix)
                and np.array_equal(self.rhs, other.rhs))

    def __hash__(self) -> int:
        return hash((self.matrix.tobytes(), self.rhs.tobytes()))

    @property
    def only_sum(self) -> bool:
        """Whether the only constraint is 1^T s = 1 (J = 1_N^T: every share vector is feasible)."""
        return len(self.rhs) == 1

    def residual(self, shares: np.ndarray) -> np.ndarray:
        """(..., m) C s - d of shares (..., N)."""
        return shares @ self.matrix.T - self.rhs

    def project(self, shares: np.ndarray, metric: np.ndarray) -> np.ndarray:
        """The feasible point nearest to each row of shares (..., N) in the metric's inverse.

        s' = s - M C^T (C M C^T)^-1 (C s - d): for s ~ N(mu, M) this is a draw
        of N(mu, M) conditioned on C s = d (the Gaussian conditional), and
        with M = I the Euclidean projection.
        """
        c = self.matrix
        gain = metric @ c.T @ np.linalg.inv(c @ metric @ c.T)
        return shares - self.residual(shares) @ gain.T

    def has_shares_in_unit_box(self) -> bool:
        """Whether some s in [0, 1]^N meets C s = d (a linear program)."""
        n = self.matrix.shape[1]
        result = scipy.optimize.linprog(np.zeros(n), A_eq=self.matrix, b_eq=self.rhs,
                                        bounds=[(0.0, 1.0)] * n, method="highs")
        return result.status == 0


def constraints(jacobian: np.ndarray, targets: np.ndarray,
                target_force_n: float) -> ShareConstraints | None:
    """The feasible set of `jacobian`'s targets (module docstring), or None if it is empty.

    Args:
      jacobian: (k, N) J.
      targets: (k,) r_t, in J's row units.
      target_force_n: y_t, N.
    """
    j, r = np.asarray(jacobian, dtype=float), np.asarray(targets, dtype=float)
    n, k = j.shape[1], j.shape[0]
    g = j @ np.ones(n)
    in_rows = np.allclose(task_space.null_projector(j) @ np.ones(n), 0.0, atol=1e-9)
    q = np.eye(k) - np.outer(g, g) / (g @ g) if in_rows else np.eye(k)
    aug = np.vstack([np.hstack([target_force_n * q @ j, (q @ r)[:, None]]),
                     np.append(np.ones(n), 1.0)])
    # C s = d as orthonormal rows: A = U S V^T, V^T s = S^-1 U^T b, consistent if A s0 = b
    u, sv, vt = np.linalg.svd(aug[:, :n], full_matrices=False)
    keep = sv > RANK_TOLERANCE * sv[0]
    basis, rhs = vt[keep], (u[:, keep].T @ aug[:, n]) / sv[keep]
    if not np.allclose(aug[:, :n] @ (basis.T @ rhs), aug[:, n],
                       atol=1e-9 * max(1.0, np.abs(aug).max())):
        return None
    return ShareConstraints(basis, rhs)


def defect(jacobian: np.ndarray, targets: np.ndarray, target_force_n: float,
           fixed_shares: np.ndarray, tolerance: float) -> tuple[str, str] | None:
    """(config key, what it must be) if the targets or the fixed shares cannot work, else None.

    Args:
      jacobian: (k, N) J.
      targets: (k,) r_t.
      target_force_n: y_t, N.
      fixed_shares: (N,) shares.fixed, or empty (sampled shares).
      tolerance: how far (max norm) fixed shares may lie from the feasible set
        before they are projected onto it (as their sum is normalised).
    """
    problem = task_space.targets_defect(jacobian, targets, target_force_n)
    if problem:
        return "targets", problem
    cons = constraints(jacobian, targets, target_force_n)
    if cons is None or not (cons.only_sum or cons.has_shares_in_unit_box()):
        return "targets", ("targets that shares s in [0, 1]^N summing to 1 can meet "
                           "(y_t J s + c J 1 = r_t, controllers/feasible.py)")
    fixed = np.asarray(fixed_shares, dtype=float)
    if fixed.size and not cons.only_sum:
        nearest = cons.project(fixed / fixed.sum(), np.eye(len(fixed)))
        if np.abs(nearest - fixed).max() > tolerance or np.any((nearest < 0) | (nearest > 1)):
            return "shares.fixed", (f"shares consistent with task.targets within {tolerance:g} "
                                    f"(the nearest are {np.round(nearest, 4).tolist()})")
    return None
