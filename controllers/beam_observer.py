"""The team's beam observer: the moment its force estimates miss, seen through the beam.

The agents hold their estimated moment M_hat = l . y_hat at its target, but
the beam turns with the true moment M = M_hat + e, e the moment of the
force-estimation error: the beam integrates e twice. The observer estimates
the beam's angle and rate and d = e from the measured angle and rate, with
M_hat (known to the team) as its input:

    theta' = omega,   I omega' = M_hat + d - c omega - k theta,   d' = w,

I the inertia the pad forces turn, c and k the pivot's damping and
stiffness, d a random walk driven by white w of intensity q (N^2 m^2 / s).
Measurements theta_m, omega_m, per sample, with the beam sensor's noise.
The model is discretised exactly (zero-order hold on M_hat, Van Loan for q,
`scipy.linalg.expm`), and the steady Kalman gain comes from the discrete
Riccati equation (`scipy.linalg.solve_discrete_are`).

The law then uses M_hat + d_hat as the moment's estimate, and the PD the
observer's theta_hat, omega_hat (`controllers.kernels.beam_observe_trial`).
(An integrated random walk for d, which also corrects the moment's rate,
was tried: with its intensity from the same kind of argument its bandwidth
is ~20 rad/s instead of ~90 and on the apparatus it held the beam worse,
docs/moving.md section 1.4.)

Intensity, from an argument (`moment_error_intensity`): e is the moment of
the agents' steady Kalman errors, a process of variance s^2 and
low-frequency spectrum S_0 (both exact from the force filter), near a
first-order Markov process d' = -a d + w of corner a = 2 s^2 / S_0 driven by
white w of intensity 2 a s^2 = (2 s^2)^2 / S_0. The observer's bandwidth
(~90 rad/s with the default beam noise) is far above a (~7 rad/s), where the
Markov process and the random walk of the same w coincide: q =
(2 s^2)^2 / S_0. A random walk also removes a constant moment bias exactly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

NSTATE = 3
"""[theta, omega, d]."""
PACKED = 1 + NSTATE * NSTATE + NSTATE + 2 * NSTATE + 2
"""`Observer.packed`'s length before the lever arms."""
H = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""Measured: the angle and the rate."""


def moment_error_intensity(dt_s: float, q_d: np.ndarray, measurement_var: float,
                           arms_m: np.ndarray) -> float:
    """The observer's intensity q = (2 s^2)^2 / S_0, N^2 m^2 / s (module docstring).

    Args:
      dt_s: control period, s.
      q_d: (2, 2) per-step process-noise covariance of a finger.
      measurement_var: R, N^2.
      arms_m: (N,) lever arms l, m.

    Returns:
      q of the moment of the steady force-estimation errors: s^2 = l.l P+_00
      their posterior variance, S_0 = dt l.l |G(1)|^2 their two-sided
      spectrum at zero frequency (N^2 m^2 s), G the posterior error's
      response to the process and measurement noise.
    """
    f = np.array([[1.0, dt_s], [0.0, 1.0]])
    h = np.array([[1.0, 0.0]])
    prior = scipy.linalg.solve_discrete_are(f.T, h.T, q_d, np.array([[measurement_var]]))
    gain = prior @ h.T / (h @ prior @ h.T + measurement_var)
    keep = np.eye(2) - gain @ h
    post_var = (keep @ prior)[0, 0]
    # posterior error at DC: keep (I - F keep)^-1 (w - F K v) - K v
    dc = keep @ np.linalg.inv(np.eye(2) - f @ keep)
    from_v = -(dc @ f @ gain + gain)[0, 0]
    spectrum = dt_s * (dc[0] @ q_d @ dc[0] + from_v * from_v * measurement_var)
    arms2 = float(np.sum(np.square(arms_m)))
    return float((2.0 * arms2 * post_var) ** 2 / (arms2 * spectrum))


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
      phi: (3, 3) step of [theta (rad), omega (rad/s), d (N m)].
      gamma: (3,) step's input column (M_hat held over the step).
      q_d: (3, 3) per-step covariance of d's random walk.
      r: (2, 2) measurement noise covariance [rad^2, rad^2/s^2].
      prior: (3, 3) steady prior covariance (the DARE's solution).
      gain: (3, 2) posterior gain L = P H^T (H P H^T + R)^-1.
      packed: (PACKED + N,) [g0, Phi (9), Gamma (3), L (6), lo, hi, arms (N)],
        row-major, g0 (1/s^2) the moment row's feedback on its estimate,
        [lo, hi] the free band (rad, `build`); for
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
              rate_sd_rad_s: float, intensity: float, feedback_gain: float,
              arms_m: np.ndarray,
              stops_rad: tuple[float, float] = (-np.inf, np.inf)) -> Observer:
        """The observer of the model in the module docstring.

        Args:
          inertia_kg_m2: I, kg m^2.
          damping_n_m_s_per_rad: c, N m s/rad.
          stiffness_n_m_per_rad: k, N m/rad.
          dt_s: control period, s.
          angle_sd_rad: measured angle's noise SD per sample, rad (> 0).
          rate_sd_rad_s: measured rate's noise SD per sample, rad/s (> 0).
          intensity: q of d's random walk, N^2 m^2 / s (> 0).
          feedback_gain: g0, the moment row's feedback on its estimate, 1/s^2
            (`controllers.task_level.TaskLaw.feedback`[0]).
          arms_m: (N,) lever arms l (M_hat = l . y_hat), m.
          stops_rad: (lo, hi) the beam's stops, rad. At a stop the beam's
            reaction is a moment the model lacks, which d would take up
            (and the law then chase: wind-up); so outside the free band
            [lo + 3 sd, hi - 3 sd] of the observer's angle (sd the angle
            noise: a beam at a stop reads inside it in 0.1 % of samples) d is
            held.
        """
        inv = 1.0 / inertia_kg_m2
        a_c = np.array([[0.0, 1.0, 0.0],
                        [-stiffness_n_m_per_rad * inv, -damping_n_m_s_per_rad * inv, inv],
                        [0.0, 0.0, 0.0]])
        phi, gamma, q_unit = discretise(a_c, np.array([0.0, inv, 0.0]),
                                        np.array([0.0, 0.0, 1.0]), dt_s)
        q_d = intensity * q_unit
        r = np.diag([angle_sd_rad ** 2, rate_sd_rad_s ** 2])
        prior = scipy.linalg.solve_discrete_are(phi.T, H.T, q_d, r)
        gain = prior @ H.T @ np.linalg.inv(H @ prior @ H.T + r)
        band = [stops_rad[0] + 3.0 * angle_sd_rad, stops_rad[1] - 3.0 * angle_sd_rad]
        packed = np.concatenate([[feedback_gain], phi.ravel(), gamma, gain.ravel(), band,
                                 np.asarray(arms_m, dtype=float)])
        return cls(phi, gamma, q_d, r, prior, gain, packed)

    def error_step(self) -> np.ndarray:
        """(3, 3) Phi (I - L H): the prior estimation error's step (stable: radius < 1)."""
        return self.phi @ (np.eye(3) - self.gain @ H)
