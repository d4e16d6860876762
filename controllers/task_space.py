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


def is_total_row(row: np.ndarray) -> bool:
    """Whether a row of J weighs every agent alike (a team total force, c 1_N^T, c != 0)."""
    row = np.asarray(row, dtype=float)
    return bool(row[0] != 0.0 and np.all(row == row[0]))


def default_targets(jacobian: np.ndarray, name: str, target_force_n: float) -> np.ndarray:
    """(k,) targets r_t of the task variables when `task.targets` is empty.

    Those met with every agent at y_t: r_t = J (y_t 1_N) (the total N y_t),
    but the moment of "force_moment", whose target is 0 (a level beam).
    """
    j = np.asarray(jacobian, dtype=float)
    targets = j @ np.full(j.shape[1], float(target_force_n))
    if name == FORCE_MOMENT:
        targets[1] = 0.0
    return targets


def targets_defect(jacobian: np.ndarray, targets: np.ndarray, target_force_n: float) -> str | None:
    """Why `targets` cannot be the targets of J's task variables, or None if they can.

    One finite target per row; a total-force row c 1^T has c N y_t, the
    total set by task.target_force_n.
    """
    j, r = np.asarray(jacobian, dtype=float), np.asarray(targets, dtype=float)
    if r.shape != (j.shape[0],) or not np.all(np.isfinite(r)):
        return f"{j.shape[0]} finite numbers (one per row of task.jacobian), not {r.tolist()}"
    for i, row in enumerate(j):
        want = float(row[0] * j.shape[1] * target_force_n)
        if is_total_row(row) and r[i] != want:
            return (f"{want!r} at row {i} (a total-force row's target is c N task.target_force_n), "
                    f"not {float(r[i])!r}")
    return None


def law_rows(jacobian: np.ndarray, targets: np.ndarray,
             target_force_n: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The task variables as the law uses them: (rows (k, N), targets (k,), spread (N, k)).

    The law is unchanged by scaling a task variable and its target together,
    so a total-force row is used as the paper's average, (1/N) 1_N^T with
    target y_t (`targets_defect` ensures its target is c N y_t). `spread` is
    rows^+, which puts the task variables' commands on the agents
    (u_task = spread a_r, in range(J^T)); for J = 1_N^T it is exactly 1_N,
    so the paper's law keeps its arithmetic.
    """
    j = np.asarray(jacobian, dtype=float)
    n = j.shape[1]
    rows, goals = j.copy(), np.asarray(targets, dtype=float).copy()
    for i, row in enumerate(j):
        if is_total_row(row):
            rows[i], goals[i] = 1.0 / n, target_force_n
    if len(rows) == 1 and is_total_row(rows[0]):
        return rows, goals, np.ones((n, 1))
    return rows, goals, np.linalg.pinv(rows)


def consensus_laplacian(laplacian: np.ndarray, jacobian: np.ndarray) -> np.ndarray:
    """(N, N) Laplacian the consensus acts with: P L P, P = I - J^+ J (`null_projector`).

    It reads and moves only null(J), so the consensus and the task variables
    decouple. For J = 1_N^T, P L P = L exactly in real arithmetic (1^T L = 0):
    L itself is returned, keeping the paper's arithmetic.
    """
    lap = np.asarray(laplacian, dtype=float)
    if jacobian.shape[0] == 1 and is_total_row(jacobian[0]):
        return lap
    proj = null_projector(jacobian)
    out = proj @ lap @ proj
    return 0.5 * (out + out.T)


def scaled_response(a_d: np.ndarray, b_d: np.ndarray,
                    ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """The desired response (A_d, B_d) run `ratio` times faster: same damping and DC gain.

    A_d = [[0, 1], [-a0, -a1]], B_d = [0, b] become [[0, 1], [-a0 r^2, -a1 r]], [0, b r^2]
    (natural frequency times r); r = 1 returns them unchanged.
    """
    if ratio == 1.0:
        return a_d, b_d
    a = np.array(a_d, dtype=float)
    a[1] *= [ratio * ratio, ratio]
    return a, np.array(b_d, dtype=float) * [1.0, ratio * ratio]


def settings_defect(*, moment_bandwidth_ratio: float, beam_kp_n_m_per_rad: float,
                    beam_kd_n_m_s_per_rad: float, beam_angle_noise_rad: float,
                    beam_rate_noise_rad_s: float) -> tuple[str, str] | None:
    """(field, what it must be) of the first bad task-space setting of `task`, else None."""
    if not (np.isfinite(moment_bandwidth_ratio) and moment_bandwidth_ratio > 0):
        return "moment_bandwidth_ratio", "a finite number > 0"
    for name, value in (("beam_kp_n_m_per_rad", beam_kp_n_m_per_rad),
                        ("beam_kd_n_m_s_per_rad", beam_kd_n_m_s_per_rad),
                        ("beam_angle_noise_rad", beam_angle_noise_rad),
                        ("beam_rate_noise_rad_s", beam_rate_noise_rad_s)):
        if not (np.isfinite(value) and value >= 0):
            return name, "a finite number >= 0"
    return None
