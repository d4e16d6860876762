"""``consensus``: the paper's law (model.md section 5) behind the law protocol.

Per step, each finger's Kalman update on its own measured force, the task
variables' commands on the team's estimates plus the consensus command in
null(J) (`controllers.law`, `controllers.kernels.update_and_command_trial`),
then the prediction to the next step. With beam feedback (a plant that
measures the beam, a law with ``LawParams.beam``) the beam observer and the
PD set the moment's target first, and the observer predicts after
(`controllers.kernels`): the order the apparatus has always run.

State of a trial (`_layout`): prior [force N, rate N/s] (2N), posterior (2N),
share bias (N), scratch for the task commands (k) and offsets (k), the
moment's desired state (2), the beam observer's state (3).
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np

from controllers import kernels
from controllers.beam_observer import NSTATE, PACKED
from controllers.law import LawParams
from controllers.linear import Linear, kalman_feedback
from controllers.protocol import Built, Law, Offer, Signal

SIGNALS = (
    Signal("estimate", "N", "posterior force estimate yhat, N"),
    Signal("estimate_rate", "N", "posterior rate estimate ydothat, N/s"),
    Signal("a_task", 1, "first task variable's command (for a total row the average's), N/s^2"),
    Signal("u_perp", "N", "consensus command u_cons, in null(J), N/s^2"),
    Signal("moment_target", 1, "the moment's target from the measured beam, N m"),
)
_HEAD = 6  # const[0:6] = [N, k, nstep, beam feedback (0/1), beam observer (0/1), dt_s]


@dataclasses.dataclass(frozen=True)
class Settings:
    """The law's own settings: none beyond the task, consensus, noise and estimation sections."""


@numba.njit(inline="always")
def _layout(n, k):
    """Offsets in a trial's state: prior, post, bias, tasks, offset_k, desired, observer, end."""
    post = 2 * n
    bias = post + 2 * n
    tasks = bias + n
    offset_k = tasks + k
    desired = offset_k + k
    observer = desired + 2
    return post, bias, tasks, offset_k, desired, observer, observer + NSTATE


@numba.njit(cache=True)
def step(k, measured, beam, const, state, u, out):  # noqa: PLR0913, PLR0917 (the protocol's)
    """One step of the paper's law for one trial (`controllers.protocol`)."""
    n, ntask, nstep = int(const[0]), int(const[1]), int(const[2])
    feedback, observed, dt_s = const[3] != 0.0, const[4] != 0.0, const[5]
    gains = _HEAD
    table = gains + 2 * nstep
    matrix = table + ntask * nstep
    spread = matrix + 2 * n * (n + ntask)
    packed = spread + n * ntask
    observer = packed + 13
    post, bias, tasks, offset_k, desired, obs_state, _ = _layout(n, ntask)
    offsets = state[offset_k:offset_k + ntask]
    for r in range(ntask):
        offsets[r] = const[table + k * ntask + r]
    observer_packed = const[observer:observer + PACKED + n]
    observer_state = state[obs_state:obs_state + NSTATE]
    if feedback:
        angle, rate = beam[0], beam[1]
        if observed:
            kernels.beam_observe_trial(observer_packed, angle, rate, observer_state)
            angle, rate = observer_state[0], observer_state[1]
        beam_packed = const[packed:packed + 13]
        out[3 * n + 1] = kernels.beam_target_trial(beam_packed, angle, rate,
                                                   state[desired:desired + 2], offsets)
        if observed:
            offsets[int(beam_packed[0])] += observer_packed[0] * observer_state[2]
    prior3 = state[0:post].reshape((2, 1, n))
    post3 = state[post:bias].reshape((2, 1, n))
    kernels.update_and_command_trial(
        0, measured.reshape((1, n)), prior3, const[gains + 2 * k], const[gains + 2 * k + 1],
        const[matrix:spread].reshape((2, n, n + ntask)), state[bias:tasks].reshape((1, n)),
        offsets, const[spread:packed].reshape((n, ntask)), state[tasks:offset_k], post3,
        u.reshape((1, n)), out[2 * n:2 * n + 1], out[2 * n + 1:3 * n + 1].reshape((1, n)))
    for i in range(n):
        out[i] = post3[0, 0, i]
        out[n + i] = post3[1, 0, i]
    kernels.propagate_trial(0, post3, u.reshape((1, n)), dt_s, prior3)
    if feedback and observed:
        kernels.beam_predict_trial(observer_packed, post3, observer_state)


def build(params: LawParams, settings: Settings, offer: Offer) -> Built:  # noqa: ARG001 (none)
    """The paper's law of `params` on a plant that offers `offer`."""
    n, ntask = params.nagent, params.ntask
    feedback = offer.beam and params.beam is not None
    observer = offer.observer if feedback and offer.observer is not None else None
    head = [n, ntask, params.nstep, float(feedback), float(observer is not None), params.dt_s]
    const = np.concatenate([
        np.array(head, dtype=float), params.gains.ravel(), params.offsets().ravel(),
        params.command_matrix().ravel(), params.spread.ravel(),
        np.zeros(13) if params.beam is None else params.beam.packed,
        np.zeros(PACKED + n) if observer is None else observer])
    post, bias, *_, end = (int(v) for v in _layout(n, ntask))

    def initial(shares: np.ndarray) -> np.ndarray:
        """zhat(0) = 0, the share bias, the beam level and at rest."""
        state = np.zeros((shares.shape[0], end))
        state[:, bias:bias + n] = params.share_bias(shares)
        return state

    signals = SIGNALS if feedback else SIGNALS[:-1]
    return Built(np.ascontiguousarray(const), end, initial, signals)


def linear(params: LawParams, settings: Settings) -> Linear:  # noqa: ARG001 (none)
    """The commands u = spread a_r + u_cons on the ideal plant (no beam), `controllers.linear`.

    With `LawParams.command_matrix` M: v = M[0]^T yhat + M[1]^T ydothat,
    u_cons = v[:N] + bias(s), a_r = v[N:] + offset_k, u = spread a_r + u_cons.
    """
    n, mat, spread = params.nagent, params.command_matrix(), params.spread
    w0 = mat[0][:, :n].T + spread @ mat[0][:, n:].T
    w1 = mat[1][:, :n].T + spread @ mat[1][:, n:].T
    offsets = params.offsets() @ spread.T
    return kalman_feedback(params, w0, w1, lambda shares: offsets + params.share_bias(
        shares[None])[0])


LAW = Law("consensus", Settings, SIGNALS, build, step,
          "the paper's law: own Kalman filter, task-level command on the team's estimates, "
          "consensus in null(J)", linear)
