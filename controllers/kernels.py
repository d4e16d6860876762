"""Compiled per-step arithmetic of the law (numba), shared by both plants.

A control step of a batch is a few hundred multiply-adds per trial; as numpy
calls it cost about 30 calls x 1-2 us of dispatch per step, which dominated a
batch. These loops do the same arithmetic in one call, trial by trial and
agent by agent in a fixed order (no reassociation: numba's default, strict
IEEE semantics), so a trial's numbers never depend on the other trials.

Layout: an estimate or state is (2, ntrial, N), row 0 force (N), row 1 rate (N/s).
The ``*_trial`` functions do one trial's arithmetic and allocate nothing: the
batch functions loop over them (`controllers.law.TeamController`, the
readable reference), and the paper's law's step calls them on one trial's
rows, as a batch of one (`controllers.law_consensus`), in whichever plant
loop runs it (`controllers.ideal_loop`, the apparatus's MuJoCo callback).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def update_and_command_trial(row, measured, prior, gain0, gain1, matrix, bias, offset_k,  # noqa: PLR0913, PLR0917 (compiled: positional)
                             spread, tasks, post, u, a_task, u_perp):
    """`update_and_command` of trial row `row` alone (the arrays as there; allocates nothing).

    `tasks` (k,) is scratch for the task variables' commands a_r.
    """
    n, k = measured.shape[1], offset_k.shape[0]
    for i in range(n):
        innovation = measured[row, i] - prior[0, row, i]
        post[0, row, i] = prior[0, row, i] + gain0 * innovation
        post[1, row, i] = prior[1, row, i] + gain1 * innovation
    for r in range(k):
        task = offset_k[r]
        for j in range(n):
            task += matrix[0, j, n + r] * post[0, row, j] + matrix[1, j, n + r] * post[1, row, j]
        tasks[r] = task
    a_task[row] = tasks[0]
    for i in range(n):
        inter = bias[row, i]
        for j in range(n):
            inter += matrix[0, j, i] * post[0, row, j] + matrix[1, j, i] * post[1, row, j]
        u_perp[row, i] = inter
        spread_task = spread[i, 0] * tasks[0]  # J = 1^T: spread 1, so exactly a_task
        for r in range(1, k):
            spread_task += spread[i, r] * tasks[r]
        u[row, i] = spread_task + inter


@numba.njit(cache=True)
def update_and_command(measured, prior, gain0, gain1, matrix, bias, offset_k, spread, post, u,  # noqa: PLR0913, PLR0917 (compiled: positional)
                       a_task, u_perp):
    """Kalman update, then the commands, for every trial and agent (k task variables).

        zhat+ = zhat- + K (m - yhat-)
        u_cons = bias + [yhat, ydothat] . matrix[:, :, :N]     (consensus, in null(J))
        a_r = offset_k + [yhat, ydothat] . matrix[:, :, N:]    (task variables' commands)
        u = spread a_r + u_cons                                 (u_task = spread a_r, range(J^T))

    Args:
      measured: (ntrial, N) measured forces, N.
      prior: (2, ntrial, N) prior estimates.
      gain0: Kalman gain on force.
      gain1: Kalman gain on rate, 1/s.
      matrix: (2, N, N + k) `LawParams.command_matrix`.
      bias: (ntrial, N) the consensus's share bias, N/s^2.
      offset_k: (k,) the task variables' offsets at this step (`LawParams.offsets`).
      spread: (N, k) `LawParams.spread`.
      post: (2, ntrial, N) out: posterior estimates.
      u: (ntrial, N) out: commands, N/s^2.
      a_task: (ntrial,) out: the first task variable's command (for a total row
        the average's, N/s^2).
      u_perp: (ntrial, N) out: consensus commands u_cons, N/s^2.
    """
    tasks = np.empty(offset_k.shape[0])
    for row in range(measured.shape[0]):
        update_and_command_trial(row, measured, prior, gain0, gain1, matrix, bias, offset_k,
                                 spread, tasks, post, u, a_task, u_perp)


@numba.njit(cache=True, inline="always")
def beam_target_trial(beam, angle_rad, rate_rad_s, desired, offset_k):
    """The moment's target from the beam (a PD on its measured angle), and its offset.

    target = r_t - (kp angle + kd rate) (N m: r_t the row's configured
    target, minus a moment tilting the beam back); the
    moment's desired state zd follows it as the desired response does a
    step target (exact ZOH: zd <- Phi zd + Gamma target), and its offset is
    gamma_d target + (1/2) B^T P_c zd, the task law's at this target.

    Args:
      beam: (13,) `controllers.beam.BeamFeedback.packed`.
      angle_rad: measured beam angle, rad.
      rate_rad_s: measured beam rate, rad/s.
      desired: (2,) the moment's desired [moment (N m), rate (N m/s)], in and out.
      offset_k: (k,) this step's offsets; entry beam[0] is written.

    Returns:
      The target, N m.
    """
    target = beam[12] - (beam[1] * angle_rad + beam[2] * rate_rad_s)
    row = int(beam[0])
    offset_k[row] = beam[9] * target + (beam[10] * desired[0] + beam[11] * desired[1])
    zd0, zd1 = desired[0], desired[1]
    desired[0] = beam[3] * zd0 + beam[4] * zd1 + beam[7] * target
    desired[1] = beam[5] * zd0 + beam[6] * zd1 + beam[8] * target
    return target


@numba.njit(cache=True, inline="always")
def beam_observe_trial(observer, angle_rad, rate_rad_s, state):
    """The beam observer's update: the prior [theta, omega, d] becomes the posterior, in place.

    x+ = x- + L [angle - theta-, rate - omega-] (`controllers.beam_observer`);
    with the updated angle outside the free band [lo, hi] (at a stop) d is held.

    Args:
      observer: (21 + N,) `controllers.beam_observer.Observer.packed`.
      angle_rad: measured beam angle, rad.
      rate_rad_s: measured beam rate, rad/s.
      state: (3,) [theta (rad), omega (rad/s), d (N m)], in and out.
    """
    d_angle, d_rate = angle_rad - state[0], rate_rad_s - state[1]
    for i in range(2):
        state[i] += observer[13 + 2 * i] * d_angle + observer[14 + 2 * i] * d_rate
    if observer[19] <= state[0] <= observer[20]:
        state[2] += observer[17] * d_angle + observer[18] * d_rate


@numba.njit(cache=True, inline="always")
def beam_predict_trial(observer, post, state):
    """The beam observer's prediction to the next sample: x <- Phi x + Gamma M_hat, in place.

    Args:
      observer: (21 + N,) `controllers.beam_observer.Observer.packed`.
      post: (2, 1, N) this sample's posterior force estimates; M_hat = l . y_hat, N m.
      state: (3,) the posterior [theta, omega, d], in; the next prior, out.
    """
    n = post.shape[2]
    moment = 0.0
    for i in range(n):
        moment += observer[21 + i] * post[0, 0, i]
    x0, x1, x2 = state[0], state[1], state[2]
    for i in range(3):
        state[i] = (observer[1 + 3 * i] * x0 + observer[2 + 3 * i] * x1
                    + observer[3 + 3 * i] * x2 + observer[10 + i] * moment)


@numba.njit(cache=True, inline="always")
def propagate_trial(row, z_in, u, dt_s, z_out):
    """`propagate` of trial row `row` alone (the arrays as there; allocates nothing)."""
    half_dt2 = 0.5 * dt_s * dt_s
    for i in range(u.shape[1]):
        force, rate = z_in[0, row, i], z_in[1, row, i]
        z_out[0, row, i] = force + dt_s * rate + half_dt2 * u[row, i]
        z_out[1, row, i] = rate + dt_s * u[row, i]


@numba.njit(cache=True)
def propagate(z_in, u, dt_s, z_out):
    """z_out = F z_in + B u, the exact zero-order-hold step of the double integrator.

    Args:
      z_in: (2, ntrial, N) [force (N), rate (N/s)].
      u: (ntrial, N) command held over the step, N/s^2.
      dt_s: step, s.
      z_out: (2, ntrial, N) out (may be z_in).
    """
    for row in range(u.shape[0]):
        propagate_trial(row, z_in, u, dt_s, z_out)
