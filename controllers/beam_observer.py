"""The team's beam observer: the moment its force estimates miss, seen through the beam.

The agents hold their estimated moment M_hat = l . y_hat at its target, but
the beam turns with the true moment M = M_hat + e, e the moment of the
force-estimation error: the beam integrates e twice. The observer estimates
the beam's angle and rate, and d = e and its rate, from the measured angle
and rate, with M_hat (known to the team) as its input:

    theta' = omega,   I omega' = M_hat + d - c omega - k theta,   d'' = w,

I the inertia the pad forces turn, c and k the pivot's damping and
stiffness, d an integrated random walk driven by white w of intensity q
(N^2 m^2 / s^3). Measurements theta_m, omega_m, per sample, with the beam
sensor's noise. The model is discretised exactly (zero-order hold on M_hat,
Van Loan for q, `scipy.linalg.expm`), and the steady Kalman gain comes from
the discrete Riccati equation (`scipy.linalg.solve_discrete_are`).

The law then uses [M_hat + d_hat, Mdot_hat + ddot_hat] as the moment's
estimate, so both its position and its rate feedback act on the true
moment's estimate (the rate matters: the moment loop's rate gain on the
forces' rate error alone passes e band-pass, with gain ~1 at its natural
frequency), and the PD the observer's theta_hat, omega_hat
(`controllers.kernels.beam_observe_trial`).

Intensity, from an argument (`moment_error_intensity`): the forces' steady
Kalman error of a finger has its rate driven, per sample, by the rate's
process noise w_1 and the rate gain's share of the measurement noise -K_1 v
(variance Q_d11 + K_1^2 R); above the filter's own bandwidth (a few rad/s,
where the observer works) its restoring terms are small and the moment's
error e = l . eps is an integrated random walk of intensity
q = l.l (Q_d11 + K_1^2 R) / dt. An integrated random walk also removes a
constant (or ramping) moment bias exactly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

NSTATE = 4
"""[theta, omega, d, ddot]."""
PACKED = 2 + NSTATE * NSTATE + NSTATE + 2 * NSTATE
"""`Observer.packed`'s length before the lever arms."""
H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
"""Measured: the angle and the rate."""


def moment_error_intensity(dt_s: float, q_d: np.ndarray, measurement_var: float,
                           arms_m: np.ndarray) -> float:
    """The observer's intensity q = l.l (Q_d11 + K_1^2 R) / dt, N^2 m^2 / s^3 (module docstring).

    Args:
      dt_s: control period, s.
      q_d: (2, 2) per-step process-noise covariance of a finger.
      measurement_var: R, N^2.
      arms_m: (N,) lever arms l, m.

    Returns:
      The intensity of the white noise driving the moment's steady
      estimation error's rate, K_1 the steady Kalman gain on the rate.
    """
    f = np.array([[1.0, dt_s], [0.0, 1.0]])
    h = np.array([[1.0, 0.0]])
    prior = scipy.linalg.solve_discrete_are(f.T, h.T, q_d, np.array([[measurement_var]]))
    gain_rate = prior[1, 0] / (prior[0, 0] + measurement_var)
    per_step = q_d[1, 1] + gain_rate * gain_rate * measurement_var
    return float(np.sum(np.square(arms_m)) * per_step / dt_s)


def discretise(a_c: np.ndarray, b_c: np.ndarray, g_c: np.ndarray,
               dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact step of x' = a_c x + b_c u + g_c w (u held, w white of unit intensity).

    Returns:
      Phi (n, n), Gamma (n,), Q_d (n, n) (Van Loan).
    """
    n = a_c.shape[0]
    hold = np.zeros((n + 1, n + 1))
    hold[:n, :n], hold[:n, n] = a_c, b_c
    step = scipy.linalg.expm(hold * dt_s)
    phi, gamma = step[:n, :n], step[:n, n]
    loan = np.zeros((2 * n, 2 * n))
    loan[:n, :n], loan[:n, n:], loan[n:, n:] = -a_c, np.outer(g_c, g_c), a_c.T
    vl = scipy.linalg.expm(loan * dt_s)
    q_d = phi @ vl[:n, n:]
    return phi, gamma, 0.5 * (q_d + q_d.T)


@dataclasses.dataclass(frozen=True)
class Observer:
    """The steady beam observer, for the compiled loop.

    Attributes:
      phi: (4, 4) step of [theta (rad), omega (rad/s), d (N m), ddot (N m/s)].
      gamma: (4,) step's input column (M_hat held over the step).
      q_d: (4, 4) per-step covariance of d's integrated random walk.
      r: (2, 2) measurement noise covariance [rad^2, rad^2/s^2].
      prior: (4, 4) steady prior covariance (the DARE's solution).
      gain: (4, 2) posterior gain L = P H^T (H P H^T + R)^-1.
      packed: (PACKED + N,) [g0, g1, Phi (16), Gamma (4), L (8), arms (N)],
        row-major, g0 (1/s^2) and g1 (1/s) the moment row's feedback on its
        estimate and its rate; for
        `controllers.kernels.beam_observe_trial` and `beam_predict_trial`.
    """

    phi: np.ndarray
    gamma: np.ndarray
    q_d: np.ndarray
    r: np.ndarray
    prior: np.ndarray
    gain: np.ndarray
    packed: np.ndarray

    @classmethod
    def build(cls, *, inertia_kg_m2: float, damping_n_m_s_per_rad: float,  # noqa: PLR0913
              stiffness_n_m_per_rad: float, dt_s: float, angle_sd_rad: float,
              rate_sd_rad_s: float, intensity: float, feedback: np.ndarray,
              arms_m: np.ndarray) -> Observer:
        """The observer of the model in the module docstring.

        Args:
          inertia_kg_m2: I, kg m^2.
          damping_n_m_s_per_rad: c, N m s/rad.
          stiffness_n_m_per_rad: k, N m/rad.
          dt_s: control period, s.
          angle_sd_rad: measured angle's noise SD per sample, rad (> 0).
          rate_sd_rad_s: measured rate's noise SD per sample, rad/s (> 0).
          intensity: q of d's integrated random walk, N^2 m^2 / s^3 (> 0).
          feedback: (2,) (g0 1/s^2, g1 1/s), the moment row's feedback on its
            estimate and rate (`controllers.task_level.TaskLaw.feedback`).
          arms_m: (N,) lever arms l (M_hat = l . y_hat), m.
        """
        inv = 1.0 / inertia_kg_m2
        a_c = np.array([[0.0, 1.0, 0.0, 0.0],
                        [-stiffness_n_m_per_rad * inv, -damping_n_m_s_per_rad * inv, inv, 0.0],
                        [0.0, 0.0, 0.0, 1.0],
                        [0.0, 0.0, 0.0, 0.0]])
        phi, gamma, q_unit = discretise(a_c, np.array([0.0, inv, 0.0, 0.0]),
                                        np.array([0.0, 0.0, 0.0, 1.0]), dt_s)
        q_d = intensity * q_unit
        r = np.diag([angle_sd_rad ** 2, rate_sd_rad_s ** 2])
        prior = scipy.linalg.solve_discrete_are(phi.T, H.T, q_d, r)
        gain = prior @ H.T @ np.linalg.inv(H @ prior @ H.T + r)
        packed = np.concatenate([feedback, phi.ravel(), gamma, gain.ravel(),
                                 np.asarray(arms_m, dtype=float)])
        return cls(phi, gamma, q_d, r, prior, gain, packed)

    def error_step(self) -> np.ndarray:
        """(4, 4) Phi (I - L H): the prior estimation error's step (stable: radius < 1)."""
        return self.phi @ (np.eye(4) - self.gain @ H)
