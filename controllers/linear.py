"""A linear law's closed-loop matrices, for `predict`'s full-state path (`ipms_mj.theory`).

A law is linear when, with its own state x and the measured forces m (N),
each control step k is

    u_k     = G(k) x_k + H(k) m_k + c_k(s)       (the commands, N/s^2)
    x_{k+1} = A(k) x_k + E(k) m_k + d_k(s)

with c and d affine in the trial's shares s. A law declares it by a
``linear(params, settings) -> Linear`` on its `protocol.Law`; a law without
one is refused by predict. `kalman_feedback` builds it for the laws whose
commands are linear in the per-finger Kalman posterior (all three here).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from controllers.estimation import discrete_plant
from controllers.law import LawParams


@dataclasses.dataclass(frozen=True)
class Linear:
    """A linear law (module docstring).

    Attributes:
      nstate: size of x.
      matrices: k -> (G (N, nx), H (N, N), A (nx, nx), E (nx, N)) of step k.
      changes: (nchange,) the steps (0 first, increasing) at which the
        matrices change; between two of them they are those of the first.
      inputs: shares (N,) -> (c (nstep, N), d (nstep, nx)).
    """

    nstate: int
    matrices: Callable[[int], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
    changes: np.ndarray
    inputs: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def kalman_feedback(params: LawParams, w0: np.ndarray, w1: np.ndarray,
                    command: Callable[[np.ndarray], np.ndarray]) -> Linear:
    """The law u = W0 yhat + W1 ydothat + c_k(s) on every finger's own Kalman filter.

    x = the prior estimate [force (N), rate (N)], the filter's update with
    the step's gain (k0, k1), and the prediction with the command sent.

    Args:
      params: the gains and dt.
      w0: (N, N) the commands' feedback on the posterior force, 1/s^2.
      w1: (N, N) and on the posterior rate, 1/s.
      command: shares (N,) -> (nstep, N) c_k, N/s^2.
    """
    n, dt = params.nagent, params.dt_s
    f1, b1 = discrete_plant(dt)
    f, b = np.kron(f1, np.eye(n)), np.kron(b1[:, None], np.eye(n))
    eye = np.eye(n)
    gains = params.gains

    def matrices(k: int):
        k0, k1 = gains[k]
        post_x = np.block([[(1.0 - k0) * eye, 0 * eye], [-k1 * eye, eye]])  # posterior from x
        post_m = np.vstack([k0 * eye, k1 * eye])  # and from m
        w = np.hstack([w0, w1])
        g, h = w @ post_x, w @ post_m
        return g, h, f @ post_x + b @ g, f @ post_m + b @ h

    def inputs(shares: np.ndarray):
        c = command(shares)
        return c, c @ b.T

    changes = np.flatnonzero(np.r_[True, np.any(gains[1:] != gains[:-1], axis=1)])
    return Linear(2 * n, matrices, changes, inputs)
