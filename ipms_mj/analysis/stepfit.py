"""Least-squares fit of a second-order step response to each trial's average force.

Model, a step at t = 0 through a unit-gain 2nd-order system with damping ratio
zeta and natural frequency omega_n, scaled by a gain g (the final value, N):

    y(t) = g s(t),   s'' + 2 zeta omega_n s' + omega_n^2 s = omega_n^2,  s(0) = s'(0) = 0.

The gain is fitted too, so a team that settles off the target does not bias
zeta and omega_n.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import optimize

from ipms_mj.analysis.errors import AnalysisError

_GRID_ZETA = np.array([0.2, 0.4, 0.6, 0.8, 1.0, 1.4, 2.0, 3.0])
_GRID_OMEGA_N_RAD_S = np.geomspace(1.0, 60.0, 16)
_FD_STEP = np.sqrt(np.finfo(np.float64).eps)


def step_response(t: np.ndarray, zeta: np.ndarray | float,
                  omega_n: np.ndarray | float) -> np.ndarray:
    """Unit step response s(t) of the 2nd-order system (s = 0 for t <= 0).

    Args:
      t: (nsample,) time since the step, s.
      zeta: damping ratio(s), > 0; any shape that broadcasts with `t`, e.g. (n, 1).
      omega_n: natural frequency(ies), rad/s, > 0; broadcasts like `zeta`.

    Returns:
      s(t), unitless, of the broadcast shape.
    """
    t = np.maximum(t, 0.0)
    zeta, omega_n = np.asarray(zeta, dtype=np.float64), np.asarray(omega_n, dtype=np.float64)
    under = zeta < 1.0
    if under.all():
        return _underdamped(t, zeta, omega_n)
    if not under.any():
        return _overdamped(t, zeta, omega_n)
    # Each branch gets a harmless in-range zeta where the other one is used.
    return np.where(under, _underdamped(t, np.where(under, zeta, 0.5), omega_n),
                    _overdamped(t, np.where(under, 1.0, zeta), omega_n))


def _underdamped(t: np.ndarray, zeta: np.ndarray, omega_n: np.ndarray) -> np.ndarray:
    """Step response for zeta < 1: s = 1 - e^(-sigma t) (cos(w_d t) + sigma sin(w_d t) / w_d).

    sigma = zeta omega_n, w_d = omega_n sqrt(1 - zeta^2) > 0; sin(w_d t) / w_d
    stays accurate as w_d -> 0.
    """
    sigma = zeta * omega_n
    w_d = omega_n * np.sqrt(1.0 - zeta**2)
    return 1.0 - np.exp(-sigma * t) * (np.cos(w_d * t) + sigma * np.sin(w_d * t) / w_d)


def _overdamped(t: np.ndarray, zeta: np.ndarray, omega_n: np.ndarray) -> np.ndarray:
    """Step response for zeta >= 1: s = 1 - e^(-sigma t) (cosh(a t) + sigma sinh(a t) / a).

    a = omega_n sqrt(zeta^2 - 1) (0 when critically damped), written with the
    decaying exponentials e^(-(sigma -+ a) t) so that nothing overflows, and
    e^(-sigma t) sinh(a t) / a as t e^(-sigma t) sinh(a t) / (a t) where a t < 1
    so that nothing cancels.
    """
    sigma = zeta * omega_n
    root = np.sqrt(zeta**2 - 1.0)
    a = omega_n * root
    e_slow = np.exp(-omega_n / (zeta + root) * t)  # e^(-(sigma - a) t), without cancellation
    e_fast = np.exp(-(sigma + a) * t)
    at = a * t
    at_small = np.minimum(at, 1.0)
    sinhc = np.divide(np.sinh(at_small), at_small, out=np.ones_like(at), where=at_small > 0)
    sinh_part = np.where(
        at < 1.0, np.exp(-sigma * t) * t * sinhc,
        np.divide(e_slow - e_fast, 2.0 * a, out=np.zeros_like(at), where=at >= 1.0))
    return 1.0 - 0.5 * (e_slow + e_fast) - sigma * sinh_part


@dataclasses.dataclass(frozen=True)
class StepFit:
    """Fitted step responses, one per trial.

    Attributes:
      zeta: (ntrial,) damping ratio, unitless.
      omega_n: (ntrial,) natural frequency, rad/s.
      gain_n: (ntrial,) final value g, N.
      r2: (ntrial,) coefficient of determination of the fit, 1 - SS_res / SS_tot.
      rmse_n: (ntrial,) root-mean-square residual of the fit, N.
      converged: (ntrial,) True where the optimiser met its tolerance.
    """

    zeta: np.ndarray
    omega_n: np.ndarray
    gain_n: np.ndarray
    r2: np.ndarray
    rmse_n: np.ndarray
    converged: np.ndarray


def _initial_guess(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Best (g, zeta, omega_n) per trial on a coarse grid, the gain in closed form.

    For a fixed s, min_g |y - g s|^2 gives g = <y, s> / <s, s> and residual
    |y|^2 - <y, s>^2 / <s, s>, so the whole grid is one matrix-vector product
    per trial (per trial, so that a trial's start, and hence its fit, does not
    depend on which trials share the call: a matrix product's rounding can).

    Returns:
      (ntrial, 3) starting points.
    """
    zeta, omega_n = (g.reshape(-1, 1) for g in np.meshgrid(_GRID_ZETA, _GRID_OMEGA_N_RAD_S))
    basis = step_response(t, zeta, omega_n)  # (ngrid, nsample)
    ys = np.stack([basis @ y_k for y_k in y])  # (ntrial, ngrid)
    ss = np.einsum("gs,gs->g", basis, basis)
    best = np.argmax(ys**2 / ss, axis=1)
    gain = ys[np.arange(len(y)), best] / ss[best]
    return np.column_stack([gain, zeta[best, 0], omega_n[best, 0]])


def _model(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The model g s(t; zeta, omega_n) for q = (g, ln zeta, ln omega_n)."""
    return q[0] * step_response(t, np.exp(q[1]), np.exp(q[2]))


def _jacobian(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """d(g s(t; zeta, omega_n))/dq for q = (g, ln zeta, ln omega_n), (nsample, 3).

    d/dg = s exactly; the other two by forward differences in q with step
    sqrt(eps) max(1, |q|), all three responses in one vectorised call.
    """
    h = _FD_STEP * np.maximum(1.0, np.abs(q[1:]))
    zeta = np.exp(np.array([[q[1]], [q[1] + h[0]], [q[1]]]))
    omega_n = np.exp(np.array([[q[2]], [q[2]], [q[2] + h[1]]]))
    s = step_response(t, zeta, omega_n)
    return np.column_stack([s[0], q[0] * (s[1] - s[0]) / h[0], q[0] * (s[2] - s[0]) / h[1]])


def fit_step(t: np.ndarray, y: np.ndarray, *, fit_rate_hz: float = 200.0) -> StepFit:
    """Fit g, zeta and omega_n to each trial by least squares.

    Each trial is fitted by `scipy.optimize.least_squares` (Levenberg-Marquardt,
    in q = (g, ln zeta, ln omega_n) so that zeta, omega_n > 0 without bounds;
    LM is used because per call it costs about half of the bounded
    trust-region method, and the fit runs once per trial) from the best point of
    a coarse grid, on every m-th sample, m = max(1, floor(fs / fit_rate_hz)).
    Decimating a signal already low-passed well below fit_rate_hz / 2 loses
    nothing the 2nd-order model can fit; it makes the fit faster.

    Args:
      t: (nstep,) uniform time since the step, s.
      y: (ntrial, nstep) each trial's average force, N.
      fit_rate_hz: rate of the samples the fit uses, Hz.

    Returns:
      The fits, with R^2 and residual RMSE on the samples used.

    Raises:
      AnalysisError: if a trial's force is constant (nothing to fit).
    """
    fs_hz = (len(t) - 1) / (t[-1] - t[0])
    stride = max(1, int(np.floor(fs_hz / fit_rate_hz + 1e-6)))
    t, y = t[::stride], y[:, ::stride]
    ss_tot = ((y - y.mean(axis=1, keepdims=True)) ** 2).sum(axis=1)
    if not (ss_tot > 0).all():
        k = int(np.flatnonzero(ss_tot <= 0)[0])
        raise AnalysisError(f"step fit: trial {k} has a constant average force, nothing to fit")
    start = _initial_guess(t, y)
    start[:, 1:] = np.log(start[:, 1:])
    fitted = np.empty_like(start)
    ss_res = np.empty(len(y))
    converged = np.empty(len(y), dtype=bool)
    for k, y_k in enumerate(y):
        res = optimize.least_squares(
            lambda q, y_k=y_k: _model(t, q) - y_k, start[k],
            jac=lambda q: _jacobian(t, q), method="lm", x_scale="jac",
        )
        fitted[k], ss_res[k], converged[k] = res.x, 2.0 * res.cost, res.status > 0
    return StepFit(
        zeta=np.exp(fitted[:, 1]), omega_n=np.exp(fitted[:, 2]), gain_n=fitted[:, 0],
        r2=1.0 - ss_res / ss_tot, rmse_n=np.sqrt(ss_res / len(t)), converged=converged,
    )
