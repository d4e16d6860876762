"""Per-agent Kalman estimation of [force, rate], batched over agents and trials.

Every agent runs the same model (model.md sections 2-3):

    z_{k+1} = F z_k + B u_k + w_k,   w_k ~ N(0, Q_d)      F = e^{A_c dt}
    m_k     = H z_k + v_k,           v_k ~ N(0, R)         H = [1, 0]

The covariance and gain recursion does not depend on the data, so it is run
once per configuration with filterpy's `KalmanFilter` (the oracle) and the
resulting gain sequence is applied to every agent and trial with numpy.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

A_C = np.array([[0.0, 1.0], [0.0, 0.0]])
"""Continuous double integrator A_c."""
B_C = np.array([[0.0], [1.0]])
"""Continuous input matrix B_c."""
H = np.array([[1.0, 0.0]])
"""Measurement matrix C_c: the sensor reads force."""


def discrete_plant(dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of the double integrator.

    Returns:
      F (2, 2) = [[1, dt], [0, 1]] and B (2,) = [dt^2/2, dt].
    """
    return np.array([[1.0, dt_s], [0.0, 1.0]]), np.array([0.5 * dt_s * dt_s, dt_s])


def process_noise_cov(dt_s: float, process_var: float, *, van_loan: bool = True) -> np.ndarray:
    """Per-step covariance Q_d (2, 2) of continuous white noise Q = process_var I_2.

    Van Loan: Q_d = int_0^dt e^{A_c s} Q e^{A_c^T s} ds
            = q [[dt + dt^3/3, dt^2/2], [dt^2/2, dt]];  otherwise Q_d = Q dt.
    """
    if not van_loan:
        return process_var * dt_s * np.eye(2)
    from filterpy.common import van_loan_discretization  # noqa: PLC0415 (0.8 s import)

    _, q_d = van_loan_discretization(A_C, np.sqrt(process_var) * np.eye(2), dt_s)
    return 0.5 * (q_d + q_d.T)


@dataclasses.dataclass(frozen=True)
class GainSequence:
    """Kalman gains K_k = P_k^- H^T (H P_k^- H^T + R)^-1 for k = 0, 1, ...

    Attributes:
      gains: (nstored, 2) gains for force and rate; the recursion stopped at
        an exact floating-point fixed point, so gain k >= nstored equals the
        last row.
    """

    gains: np.ndarray

    def table(self, nstep: int) -> np.ndarray:
        """(nstep, 2) gains for steps 0 .. nstep-1."""
        idx = np.minimum(np.arange(nstep), len(self.gains) - 1)
        return self.gains[idx]


def gain_sequence(
    dt_s: float, q_d: np.ndarray, measurement_var: float, p0: np.ndarray, nstep: int
) -> GainSequence:
    """Run filterpy's covariance recursion (update, then predict) for up to nstep steps.

    The recursion is stopped early when the prior covariance repeats exactly,
    because every later gain is then bit-identical (here after about 16,000
    steps at 1 kHz: the covariance's last bits settle slowly).

    Args:
      dt_s: control period, s.
      q_d: (2, 2) per-step process-noise covariance.
      measurement_var: R, N^2.
      p0: (2, 2) prior covariance at step 0.
      nstep: number of steps needed.

    Returns:
      The gain sequence (cached by these inputs: configurations that differ only
      in the laws' other parameters, as a fit's evaluations do, share it).
    """
    q_d, p0 = np.array(q_d, dtype=float), np.array(p0, dtype=float)
    return _gain_sequence(float(dt_s), q_d.tobytes(), float(measurement_var), p0.tobytes(),
                          int(nstep))


@functools.lru_cache(maxsize=8)
def _gain_sequence(dt_s: float, q_d: bytes, measurement_var: float, p0: bytes,
                   nstep: int) -> GainSequence:
    """`gain_sequence` with the (2, 2) matrices as the bytes of float64 arrays (hashable)."""
    from filterpy.kalman import KalmanFilter  # noqa: PLC0415 (0.8 s import, every CLI call)

    kf = KalmanFilter(dim_x=2, dim_z=1)
    kf.F, _ = discrete_plant(dt_s)
    kf.H, kf.R = H.copy(), np.array([[measurement_var]])
    kf.Q = np.frombuffer(q_d, dtype=np.float64).reshape(2, 2).copy()
    kf.P = np.frombuffer(p0, dtype=np.float64).reshape(2, 2).copy()
    gains = []
    seen: set[bytes] = set()
    for _ in range(nstep):
        prior = kf.P.tobytes()
        if prior in seen:
            break
        seen.add(prior)
        kf.update(np.zeros(1))
        gains.append(kf.K[:, 0].copy())
        kf.predict()
    table = np.array(gains)
    table.flags.writeable = False  # shared by every caller of the cache
    return GainSequence(table)
