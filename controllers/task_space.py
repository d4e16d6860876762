"""Task Jacobians: the task variables r = J y (k, from N forces) the task-level law acts on.

The paper's law acts on one task variable, the team's force (J = 1_N^T, here
"total"). On a free seesaw the moment about the fulcrum is a second one:
J = [1_N^T; l^T] with l the pads' signed lever arms ("force_moment"). Rows are
in physical units: a total force row in N per N, a moment row in N m per N
(the lever arm, m).
"""

from __future__ import annotations

import numpy as np

TOTAL = "total"
FORCE_MOMENT = "force_moment"
NAMED = (TOTAL, FORCE_MOMENT)
"""The Jacobians known by name; anything else is a file holding a (k, N) matrix."""

RANK_TOLERANCE = 1e-9
"""Smallest singular value of J, relative to its largest, for full row rank."""


def total(nagent: int) -> np.ndarray:
    """(1, N) J of the team's total force, 1_N^T."""
    return np.ones((1, nagent))


def force_moment(lever_arms_m: np.ndarray) -> np.ndarray:
    """(2, N) J of [total force (N), moment about the fulcrum (N m)] from (N,) lever arms, m.

    Row 1 is M = sum_i l_i y_i, positive when it tilts the side with l_i > 0 down.
    """
    arms = np.asarray(lever_arms_m, dtype=float)
    return np.vstack([np.ones_like(arms), arms])


def defect(jacobian: np.ndarray, nagent: int) -> str | None:
    """Why `jacobian` cannot be a task Jacobian of N agents, or None if it can.

    A task Jacobian is a finite (k, N) matrix of full row rank k with
    1 <= k < N, so that the consensus has a null space null(J) to act in.
    """
    j = np.asarray(jacobian)
    if j.ndim != 2 or j.shape[1] != nagent:
        return f"a (k, {nagent}) matrix (one column per agent), not shape {j.shape}"
    if not 1 <= j.shape[0] < nagent:
        return f"1 <= k < {nagent} rows (the consensus needs null(J)), not {j.shape[0]}"
    if not np.all(np.isfinite(j)):
        return "finite entries"
    sv = np.linalg.svd(j, compute_uv=False)
    if sv[-1] <= RANK_TOLERANCE * sv[0]:
        return f"full row rank {j.shape[0]} (its singular values are {np.round(sv, 12).tolist()})"
    return None


def null_projector(jacobian: np.ndarray) -> np.ndarray:
    """(N, N) orthogonal projector I - J^+ J onto null(J)."""
    j = np.asarray(jacobian, dtype=float)
    return np.eye(j.shape[1]) - np.linalg.pinv(j) @ j
