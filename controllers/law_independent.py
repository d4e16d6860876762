"""``independent``: each finger tracks its share of the target alone (the no-synergy null model).

Finger i knows its own measured force only: its own Kalman filter (the
paper's per-finger filter and gains, `controllers.estimation`) and its own
LQR, the task-level law of the total (`controllers.task_level`) applied to
its own estimate with its share of the team's target, where the paper's
law puts finger i for the shares s (model.md section 5, theorem 2; the
central law's goal too), c_i y_t with c_i = 1 + s_i - 1/N:

    u_i = c_i offset_k + feedback . [yhat_i, ydothat_i]

(the task law is linear in its target: offset_k = gamma_d y_t + (1/2)
B_c^T P_c zd_k, zd proportional to y_t). No finger sees another's estimate
or command, so with fixed shares the fingers' forces are independent: no
covariation in the UCM's sense, dV = 0 in expectation. The moment and the
beam are not tracked (this law knows the total's task only).

State of a trial: prior [force N, rate N/s] (2N), then c_i (N).
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np

from controllers.law import LawParams
from controllers.linear import Linear, kalman_feedback
from controllers.protocol import Built, Law, Offer, Signal

SIGNALS = (
    Signal("estimate", "N", "posterior force estimate yhat, N"),
    Signal("estimate_rate", "N", "posterior rate estimate ydothat, N/s"),
)
_HEAD = 5  # const[0:5] = [N, nstep, dt_s, feedback on force (1/s^2), feedback on rate (1/s)]


@dataclasses.dataclass(frozen=True)
class Settings:
    """The law's own settings: none (the task, noise and estimation sections set it)."""


@numba.njit(cache=True)
def step(k, measured, beam, const, state, u, out):  # noqa: ARG001, PLR0913, PLR0917 (the protocol's)
    """One step of every finger's own filter and LQR, for one trial (`controllers.protocol`)."""
    n, nstep, dt_s = int(const[0]), int(const[1]), const[2]
    gain0, gain1 = const[_HEAD + 2 * k], const[_HEAD + 2 * k + 1]
    offset = const[_HEAD + 2 * nstep + k]
    half_dt2 = 0.5 * dt_s * dt_s
    for i in range(n):
        innovation = measured[i] - state[i]
        force = state[i] + gain0 * innovation
        rate = state[n + i] + gain1 * innovation
        u[i] = state[2 * n + i] * offset + (const[3] * force + const[4] * rate)
        out[i], out[n + i] = force, rate
        state[i] = force + dt_s * rate + half_dt2 * u[i]
        state[n + i] = rate + dt_s * u[i]


def build(params: LawParams, settings: Settings, offer: Offer) -> Built:  # noqa: ARG001 (none)
    """Every finger's filter and LQR of `params` (the plant's beam is not used)."""
    n, task = params.nagent, params.task
    const = np.concatenate([[n, params.nstep, params.dt_s, *task.feedback],
                            params.gains.ravel(), task.offset])

    def initial(shares: np.ndarray) -> np.ndarray:
        """zhat(0) = 0 and each finger's target in units of y_t, c_i = 1 + s_i - 1/N."""
        return np.hstack([np.zeros((shares.shape[0], 2 * n)), _target_scale(shares)])

    return Built(np.ascontiguousarray(const, dtype=float), 3 * n, initial, SIGNALS)


def _target_scale(shares: np.ndarray) -> np.ndarray:
    """Each finger's target over y_t, c = 1 + s - 1/N: (..., N) from shares (..., N)."""
    return 1.0 + shares - 1.0 / shares.shape[-1]


def linear(params: LawParams, settings: Settings) -> Linear:  # noqa: ARG001 (none)
    """The commands u = f0 yhat + f1 ydothat + c offset_k, finger by finger (`linear`)."""
    task = params.task
    eye = np.eye(params.nagent)
    return kalman_feedback(params, task.feedback[0] * eye, task.feedback[1] * eye,
                           lambda shares: np.outer(task.offset, _target_scale(shares)))


LAW = Law("independent", Settings, SIGNALS, build, step,
          "each finger's own Kalman filter and LQR on its share of the target; no coordination",
          linear)
