"""Task-level law: the team average follows a desired 2nd-order response (model.md 4-5).

    a_task = alpha_d zbar + gamma_d y_t - (1/2) B_c^T P_c (zbar - zd)

with P_c the stabilising solution of P A + A^T P - P B_c B_c^T P + Q_task = 0,
A = A_c + B_c alpha_d. The error e = zbar - zd then obeys
e' = (A_d - (1/2) B_c B_c^T P_c) e, which is Hurwitz (theorem 1).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from controllers.estimation import A_C, B_C

C_D = np.array([1.0, 0.0])


def normal_form(a_d: np.ndarray, b_d: np.ndarray) -> tuple[np.ndarray, float]:
    """Normal form yddot_d = alpha_d zd + gamma_d y_t of the desired response.

    Args:
      a_d: (2, 2) desired A_d.
      b_d: (2,) desired B_d.

    Returns:
      alpha_d = C_d A_d^2 (2,) and gamma_d = C_d A_d B_d.
    """
    return C_D @ a_d @ a_d, float(C_D @ a_d @ b_d)


def riccati(alpha_d: np.ndarray, q_task: np.ndarray) -> np.ndarray:
    """Stabilising P_c (2, 2) of P A + A^T P - P B_c B_c^T P + Q_task = 0, A = A_c + B_c alpha_d."""
    a = A_C + B_C @ alpha_d[None, :]
    return scipy.linalg.solve_continuous_are(a, B_C, q_task, np.eye(1))


def riccati_residual(p_c: np.ndarray, alpha_d: np.ndarray, q_task: np.ndarray) -> np.ndarray:
    """Left-hand side of the Riccati equation at p_c (zero at the solution)."""
    a = A_C + B_C @ alpha_d[None, :]
    return p_c @ a + a.T @ p_c - p_c @ B_C @ B_C.T @ p_c + q_task


def desired_step(a_d: np.ndarray, b_d: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact step zd <- Phi zd + Gamma y_t of dzd/dt = A_d zd + B_d y_t, y_t held over dt.

    Returns:
      Phi (2, 2) and Gamma (2,) per unit target (matrix exponential of the
      augmented system [zd, y_t]).
    """
    aug = np.zeros((3, 3))
    aug[:2, :2], aug[:2, 2] = a_d, b_d
    step = scipy.linalg.expm(aug * dt_s)
    return step[:2, :2], step[:2, 2]


def desired_response(
    a_d: np.ndarray, b_d: np.ndarray, target_force_n: float, dt_s: float, nstep: int
) -> np.ndarray:
    """Exact samples of dzd/dt = A_d zd + B_d y_t, zd(0) = 0, a step at t = 0.

    Sampled with the exact discretisation of the augmented system [zd, y_t]
    (matrix exponential), so there is no integration error.

    Returns:
      (nstep, 2) desired [force (N), rate (N/s)] at t = k dt.
    """
    phi, gamma = desired_step(a_d, b_d, dt_s)
    gamma = gamma * target_force_n
    out = np.zeros((nstep, 2))
    for k in range(1, nstep):
        out[k] = phi @ out[k - 1] + gamma
    return out


@dataclasses.dataclass(frozen=True)
class TaskLaw:
    """The task-level law, precomputed for one configuration.

    a_task = alpha_d zbar + gamma_d y_t - (1/2) B_c^T P_c (zbar - zd)
           = feedback . zbar + offset_k,
    feedback = alpha_d - (1/2) B_c^T P_c, offset_k = gamma_d y_t + (1/2) B_c^T P_c zd_k.

    Attributes:
      alpha_d: (2,) normal-form row, 1/s^2 and 1/s.
      gamma_d: normal-form gain, 1/s^2.
      p_c: (2, 2) Riccati solution.
      desired: (nstep, 2) desired [force, rate].
      feedback: (2,) gain on zbar.
      offset: (nstep,) the part of a_task not depending on zbar, N/s^2.
    """

    alpha_d: np.ndarray
    gamma_d: float
    p_c: np.ndarray
    desired: np.ndarray
    feedback: np.ndarray
    offset: np.ndarray

    @classmethod
    def build(cls, a_d, b_d, q_task, *, target_force_n: float, dt_s: float,
              nstep: int) -> TaskLaw:
        """Solve the Riccati equation and sample the desired response."""
        a_d, b_d = np.asarray(a_d, dtype=float), np.asarray(b_d, dtype=float)
        alpha_d, gamma_d = normal_form(a_d, b_d)
        p_c = riccati(alpha_d, np.asarray(q_task, dtype=float))
        desired = desired_response(a_d, b_d, target_force_n, dt_s, nstep)
        half_bp = 0.5 * p_c[1]
        offset = gamma_d * target_force_n + desired @ half_bp
        return cls(alpha_d, gamma_d, p_c, desired, alpha_d - half_bp, offset)

    def error_dynamics(self) -> np.ndarray:
        """(2, 2) A_d - (1/2) B_c B_c^T P_c (Hurwitz for a stabilising P_c)."""
        a = A_C + B_C @ self.alpha_d[None, :]
        return a - 0.5 * B_C @ B_C.T @ self.p_c
