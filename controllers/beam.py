"""The beam the agents see: a PD on its measured angle sets the moment's target.

On a free seesaw a moment error integrates into tilt. With beam feedback the
moment's target is

    M_t(t) = r_t - (kp theta_m + kd thetadot_m)     (N m; theta > 0: B's end down)

r_t the moment's configured target (default 0), theta_m, thetadot_m the
measured angle and rate (each with its own noise).
The moment follows M_t through its own desired response (the task law of its
row), so the loop is beam <- moment loop <- PD. Gains from an argument, not a
fit: the beam, of inertia I about the fulcrum, closed by the PD alone is
I theta'' + kd theta' + kp theta = 0; with the moment loop (natural frequency
wn_m) taken as unity below its bandwidth, place this outer loop a factor
`BANDWIDTH_SEPARATION` below it, omega_b = wn_m / 5, with damping ratio
zeta_b = `DAMPING_RATIO` = 0.7 (the moment loop's phase lag at omega_b is then
17 degrees):

    kp = I omega_b^2,   kd = 2 zeta_b omega_b I.

The inertia that moves with the beam is the beam's plus the fingers', which
follow their pads through the stiff contact: I = I_beam + sum_i m_f l_i^2.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.task_level import TaskLaw, desired_step

BANDWIDTH_SEPARATION = 5.0
"""The moment loop's natural frequency over the beam loop's."""
DAMPING_RATIO = 0.7
"""Damping ratio of the beam loop."""


def pd_gains(inertia_kg_m2: float, moment_omega_n_rad_s: float) -> tuple[float, float]:
    """(kp N m/rad, kd N m s/rad) of the argument in the module docstring."""
    omega = moment_omega_n_rad_s / BANDWIDTH_SEPARATION
    return inertia_kg_m2 * omega * omega, 2.0 * DAMPING_RATIO * omega * inertia_kg_m2


def moving_inertia(beam_inertia_kg_m2: float, finger_mass_kg: float,
                   lever_arms_m: np.ndarray) -> float:
    """I = I_beam + m_f sum_i l_i^2, kg m^2: the beam and the fingers riding on its pads."""
    return float(beam_inertia_kg_m2 + finger_mass_kg * np.sum(np.square(lever_arms_m)))


@dataclasses.dataclass(frozen=True)
class BeamFeedback:
    """The PD and the moment row's desired response, for the compiled loop.

    Attributes:
      row: the moment's row of the task Jacobian.
      kp_n_m_per_rad: proportional gain.
      kd_n_m_s_per_rad: derivative gain.
      angle_sd_rad: SD of the measured angle's noise, per sample.
      rate_sd_rad_s: SD of the measured rate's noise, per sample.
      observer_intensity: q of the beam observer's disturbance, N^2 m^2 / s
        (`controllers.beam_observer`), or None: no observer (the PD on the
        raw measurements, the moment's estimate the forces' alone).
      packed: (13,) [row, kp, kd, Phi (4, row-major), Gamma (2), gamma_d,
        (1/2) B^T P_c (2), r_t] (`controllers.kernels.beam_target_trial`).
    """

    row: int
    kp_n_m_per_rad: float
    kd_n_m_s_per_rad: float
    angle_sd_rad: float
    rate_sd_rad_s: float
    observer_intensity: float | None
    packed: np.ndarray

    @classmethod
    def build(cls, row: int, law: TaskLaw, a_d: np.ndarray, b_d: np.ndarray, dt_s: float, *,  # noqa: PLR0913
              target: float, kp: float, kd: float, angle_sd_rad: float,
              rate_sd_rad_s: float, observer_intensity: float | None = None) -> BeamFeedback:
        """The feedback onto row `row` (its task law, desired (A_d, B_d) and target r_t)."""
        phi, gamma = desired_step(a_d, b_d, dt_s)
        packed = np.concatenate([[row, kp, kd], phi.ravel(), gamma, [law.gamma_d],
                                 0.5 * law.p_c[1], [target]])
        return cls(row, kp, kd, angle_sd_rad, rate_sd_rad_s, observer_intensity, packed)
