"""``central``: one optimal controller for all fingers (the minimal-intervention rival account).

One Kalman filter over the team's state z = [y, ydot] (2N) from all N
measured forces, with the agents' model and noise (`controllers.estimation`)
but joint. The fingers' noises are independent and identical and P0 is the
same for each, so the joint covariance stays block diagonal and the joint
gain is K_k = I_N (x) k_k, k_k the agents' gain sequence (`LawParams.gains`).

An LQR on that estimate regulates the task variables r = J y to their
targets r_t (total force, or force and moment: `task.jacobian`). In the
coordinates x = T y, T = [J; V^T] (V an orthonormal basis of null(J)), every
coordinate is a double integrator x'' = (T u), and the cost

    sum_k dt [ sum_j q_j (x_j - x_j*)^2 + qr_j xdot_j^2 + rho (T u)_j^2 ]

decouples them; it is solved as one discrete Riccati equation on the joint
2N state. The goal y* = J^+ r_t + P y_t s (P = I - J^+ J) puts the null
space where the paper's law puts it for the trial's shares (model.md
section 5: for the total, finger i at y_t + y_t (s_i - 1/N)). The weights'
rule (`Settings`):

- task row j: q_j = rho wn_j^4, qr_j = rho (4 zeta_j^2 - 2) wn_j^2 (clipped
  at 0), wn_j, zeta_j of the row's desired response A_d (model.md section 4,
  `task.moment_bandwidth_ratio` for the moment): the continuous LQR's closed
  loop is then exactly that response, so the team's mean step response is
  the paper's desired one (to O(dt^2) in discrete time, tests/test_law_central.py);
- null(J) (the regularisation that makes the Riccati equation well posed:
  without it those double integrators are neither penalised nor stable):
  the same rule with the desired damping and wn = 4 / (zeta settle_s), the
  loosest hold that settles the shares (2 %) by `null_settle_s`.

The law ignores the beam. State of a trial: prior (2N), then the command's
offset K_y y* (N).
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
import scipy.linalg

from controllers import checks
from controllers.law import LawParams
from controllers.linear import Linear, kalman_feedback
from controllers.protocol import Built, Law, Offer, Signal

SIGNALS = (
    Signal("estimate", "N", "posterior force estimate yhat, N"),
    Signal("estimate_rate", "N", "posterior rate estimate ydothat, N/s"),
)
_HEAD = 3  # const[0:3] = [N, nstep, dt_s]; then gains (nstep, 2), then K (N, 2N)


@dataclasses.dataclass(frozen=True)
class Settings:
    """The central LQR's weights (module docstring: the rule that sets the defaults).

    Attributes:
      effort_weight: rho, the cost of each coordinate's command (T u)_j, per
        (N/s^2)^2 (only the other weights' ratios to it matter).
      null_settle_s: the 2 % settling time of null(J)'s coordinates towards
        the shares, s; default: the steady window's start (model.md section 1).
    """

    SECTION = "law.central"
    effort_weight: float = 1.0
    null_settle_s: float = 16.0

    def __post_init__(self):
        if not self.effort_weight > 0.0:
            checks.fail("effort_weight", "> 0", self.effort_weight, section=self.SECTION)
        if not self.null_settle_s > 0.0:
            checks.fail("null_settle_s", "> 0", self.null_settle_s, section=self.SECTION)


def _row_weights(alpha_d: np.ndarray, rho: float) -> tuple[float, float]:
    """(q, qr) whose continuous LQR gives the response yddot = alpha_d . [e, edot]."""
    wn2, two_zeta_wn = -alpha_d[0], -alpha_d[1]
    return rho * wn2 * wn2, rho * max(two_zeta_wn * two_zeta_wn - 2.0 * wn2, 0.0)


def weights(params: LawParams, settings: Settings) -> tuple[np.ndarray, np.ndarray]:
    """Per coordinate of x = [J y; V^T y]: the force (q) and rate (qr) weights of the rule."""
    rho = settings.effort_weight
    rows = [_row_weights(task.alpha_d, rho) for task in params.tasks]
    alpha = params.tasks[0].alpha_d
    zeta = -alpha[1] / (2.0 * np.sqrt(-alpha[0]))
    wn = 4.0 / (zeta * settings.null_settle_s)
    null = _row_weights(np.array([-wn * wn, -2.0 * zeta * wn]), rho)
    nnull = params.nagent - params.jacobian.shape[0]
    q, qr = np.array(rows + [null] * nnull).T
    return q, qr


def coordinates(jacobian: np.ndarray) -> np.ndarray:
    """(N, N) T = [J; V^T], V an orthonormal basis of null(J)."""
    return np.vstack([jacobian, scipy.linalg.null_space(jacobian).T])


def gain(params: LawParams, settings: Settings) -> np.ndarray:
    """(N, 2N) K of u = -K (zhat - z*): the joint discrete LQR's gain."""
    n, dt = params.nagent, params.dt_s
    t = coordinates(params.jacobian)
    q, qr = weights(params, settings)
    eye, zero = np.eye(n), np.zeros((n, n))
    f = np.block([[eye, dt * eye], [zero, eye]])
    b = np.vstack([0.5 * dt * dt * eye, dt * eye])
    cost = dt * scipy.linalg.block_diag(t.T @ np.diag(q) @ t, t.T @ np.diag(qr) @ t)
    effort = dt * settings.effort_weight * t.T @ t
    try:
        p = scipy.linalg.solve_discrete_are(f, b, cost, effort)
        k = np.linalg.solve(effort + b.T @ p @ b, b.T @ p @ f)
    except (np.linalg.LinAlgError, ValueError) as err:
        raise checks.ConfigError(
            "law.kind: 'central' has no stabilising discrete LQR for this desired response "
            "(task.zeta, task.omega_n_rad_s or task.desired_form's matrices, "
            f"task.moment_bandwidth_ratio) at trial.control_rate_hz ({err})") from None
    if not np.isfinite(k).all():
        raise checks.ConfigError("law.kind: 'central''s LQR gain is not finite for this desired "
                                 "response (task.zeta, task.omega_n_rad_s) and control rate")
    return k


def goal(params: LawParams, shares: np.ndarray) -> np.ndarray:
    """(ntrial, N) y* = J^+ r_t + P y_t s of shares (ntrial, N), N."""
    jac = params.jacobian
    pinv = np.linalg.pinv(jac)
    task = pinv @ params.targets
    null = np.eye(params.nagent) - pinv @ jac
    return task + (params.target_force_n * shares) @ null.T


@numba.njit(cache=True)
def step(k, measured, beam, const, state, u, out):  # noqa: ARG001, PLR0913, PLR0917 (the protocol's)
    """The joint filter's update, the LQR's command, the prediction, for one trial."""
    n, nstep, dt_s = int(const[0]), int(const[1]), const[2]
    gain0, gain1 = const[_HEAD + 2 * k], const[_HEAD + 2 * k + 1]
    lqr = _HEAD + 2 * nstep
    for i in range(n):
        innovation = measured[i] - state[i]
        out[i] = state[i] + gain0 * innovation
        out[n + i] = state[n + i] + gain1 * innovation
    half_dt2 = 0.5 * dt_s * dt_s
    for i in range(n):
        acc = state[2 * n + i]
        row = lqr + 2 * n * i
        for j in range(2 * n):
            acc -= const[row + j] * out[j]
        u[i] = acc
        state[i] = out[i] + dt_s * out[n + i] + half_dt2 * acc
        state[n + i] = out[n + i] + dt_s * acc


def build(params: LawParams, settings: Settings, offer: Offer) -> Built:  # noqa: ARG001 (no beam)
    """The joint filter and LQR of `params` and `settings`."""
    n = params.nagent
    k = gain(params, settings)
    const = np.concatenate([[n, params.nstep, params.dt_s], params.gains.ravel(), k.ravel()])

    def initial(shares: np.ndarray) -> np.ndarray:
        """zhat(0) = 0 and each trial's command offset K_y y*."""
        return np.hstack([np.zeros((shares.shape[0], 2 * n)), goal(params, shares) @ k[:, :n].T])

    return Built(np.ascontiguousarray(const, dtype=float), 3 * n, initial, SIGNALS)


def linear(params: LawParams, settings: Settings) -> Linear:
    """The commands u = K_y y* - K [yhat, ydothat] on the joint filter (`controllers.linear`)."""
    n, k = params.nagent, gain(params, settings)
    return kalman_feedback(params, -k[:, :n], -k[:, n:], lambda shares: np.broadcast_to(
        goal(params, shares[None])[0] @ k[:, :n].T, (params.nstep, n)))


LAW = Law("central", Settings, SIGNALS, build, step,
          "one Kalman filter over all fingers and one LQR on the task variables J y", linear)
