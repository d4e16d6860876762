"""Compiled per-step arithmetic of the law (numba), shared by both plants.

A control step of a batch is a few hundred multiply-adds per trial; as numpy
calls it cost about 30 calls x 1-2 us of dispatch per step, which dominated a
batch. These loops do the same arithmetic in one call, trial by trial and
agent by agent in a fixed order (no reassociation: numba's default, strict
IEEE semantics), so a trial's numbers never depend on the other trials.

Layout: an estimate or state is (2, ntrial, N), row 0 force (N), row 1 rate (N/s).
The ``*_trial`` functions do one trial's arithmetic and allocate nothing: the
batch functions loop over them, and both plants' loops call them on one
trial's rows (as a batch of one): `ideal_steps` trial after trial, the
apparatus's MuJoCo control callback from the physics threads.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def update_and_command_trial(t, measured, prior, gain0, gain1, matrix, bias, offset_k, post, u,  # noqa: PLR0917 (compiled: positional)
                             a_task, u_perp):
    """`update_and_command` of trial t alone (the arrays as there; allocates nothing)."""
    n = measured.shape[1]
    for i in range(n):
        innovation = measured[t, i] - prior[0, t, i]
        post[0, t, i] = prior[0, t, i] + gain0 * innovation
        post[1, t, i] = prior[1, t, i] + gain1 * innovation
    task = offset_k
    for j in range(n):
        task += matrix[0, j, n] * post[0, t, j] + matrix[1, j, n] * post[1, t, j]
    a_task[t] = task
    for i in range(n):
        inter = bias[t, i]
        for j in range(n):
            inter += matrix[0, j, i] * post[0, t, j] + matrix[1, j, i] * post[1, t, j]
        u_perp[t, i] = inter
        u[t, i] = task + inter


@numba.njit(cache=True)
def update_and_command(measured, prior, gain0, gain1, matrix, bias, offset_k, post, u,  # noqa: PLR0917 (compiled: positional)
                       a_task, u_perp):
    """Kalman update, then the commands, for every trial and agent.

        zhat+ = zhat- + K (m - yhat-)
        u_perp = bias + [yhat, ydothat] . matrix[:, :, :N]   (the Laplacian part)
        a_task = offset_k + [yhat, ydothat] . matrix[:, :, N] (the task-level law)
        u = a_task 1 + u_perp

    Args:
      measured: (ntrial, N) measured forces, N.
      prior: (2, ntrial, N) prior estimates.
      gain0: Kalman gain on force.
      gain1: Kalman gain on rate, 1/s.
      matrix: (2, N, N + 1) `LawParams.command_matrix`.
      bias: (ntrial, N) (1/N) y_t L s, N/s^2.
      offset_k: the task-level law's offset at this step, N/s^2.
      post: (2, ntrial, N) out: posterior estimates.
      u: (ntrial, N) out: commands, N/s^2.
      a_task: (ntrial,) out: task-level commands, N/s^2.
      u_perp: (ntrial, N) out: inter-agent commands, N/s^2.
    """
    for t in range(measured.shape[0]):
        update_and_command_trial(t, measured, prior, gain0, gain1, matrix, bias, offset_k, post,
                                 u, a_task, u_perp)


@numba.njit(cache=True, inline="always")
def propagate_trial(t, z_in, u, dt_s, z_out):
    """`propagate` of trial t alone (the arrays as there; allocates nothing)."""
    half_dt2 = 0.5 * dt_s * dt_s
    for i in range(u.shape[1]):
        force, rate = z_in[0, t, i], z_in[1, t, i]
        z_out[0, t, i] = force + dt_s * rate + half_dt2 * u[t, i]
        z_out[1, t, i] = rate + dt_s * u[t, i]


@numba.njit(cache=True)
def propagate(z_in, u, dt_s, z_out):
    """z_out = F z_in + B u, the exact zero-order-hold step of the double integrator.

    Args:
      z_in: (2, ntrial, N) [force (N), rate (N/s)].
      u: (ntrial, N) command held over the step, N/s^2.
      dt_s: step, s.
      z_out: (2, ntrial, N) out (may be z_in).
    """
    for t in range(u.shape[0]):
        propagate_trial(t, z_in, u, dt_s, z_out)


@numba.njit(cache=True)
def ideal_steps(start, gains, offset, matrix, bias, dt_s, noise, state, prior, force, rate,  # noqa: PLR0913, PLR0917 (compiled: positional)
                measured, estimate, estimate_rate, u, a_task, u_perp):
    """Steps start .. start + B - 1 of the ideal plant's closed loop, trial after trial.

    Per step: record the true state, measure, update and command
    (`update_and_command_trial`), predict (`propagate_trial`), then step the
    plant (`propagate_trial` plus the process noise). Each trial runs its
    block of steps on its own rows copied into scratch of one trial (as the
    apparatus's callback runs the same functions), reading its noise and
    writing its samples in their trial-major order.

    Args:
      start: first step.
      gains: (nstep, 2) Kalman gains.
      offset: (nstep,) task-level offsets, N/s^2.
      matrix: (2, N, N + 1) command matrix.
      bias: (ntrial, N) share bias, N/s^2.
      dt_s: control period, s.
      noise: (ntrial, B, 3, N) noise of these steps: process noise on force (N)
        and rate (N/s), measurement noise (N).
      state: (2, ntrial, N) true [force (N), rate (N/s)], in and out.
      prior: (2, ntrial, N) prior estimates, in and out.
      force: (ntrial, nstep, N) out: true force at each step, N.
      rate: (ntrial, nstep, N) out: true rate, N/s.
      measured: (ntrial, nstep, N) out: measured force, N.
      estimate: (ntrial, nstep, N) out: posterior force estimate, N.
      estimate_rate: (ntrial, nstep, N) out: posterior rate estimate, N/s.
      u: (ntrial, nstep, N) out: commands, N/s^2.
      a_task: (ntrial, nstep) out: task-level commands, N/s^2.
      u_perp: (ntrial, nstep, N) out: inter-agent commands, N/s^2.
    """
    ntrial, n = state.shape[1], state.shape[2]
    z, pri, post = np.empty((2, 1, n)), np.empty((2, 1, n)), np.empty((2, 1, n))
    meas, cmd, perp, task = np.empty((1, n)), np.empty((1, n)), np.empty((1, n)), np.empty(1)
    for t in range(ntrial):
        bias_t = bias[t:t + 1]
        z[:, 0], pri[:, 0] = state[:, t], prior[:, t]
        for j in range(noise.shape[1]):
            k = start + j
            for i in range(n):
                force[t, k, i], rate[t, k, i] = z[0, 0, i], z[1, 0, i]
                meas[0, i] = z[0, 0, i] + noise[t, j, 2, i]
                measured[t, k, i] = meas[0, i]
            update_and_command_trial(0, meas, pri, gains[k, 0], gains[k, 1], matrix, bias_t,
                                     offset[k], post, cmd, task, perp)
            propagate_trial(0, post, cmd, dt_s, pri)
            propagate_trial(0, z, cmd, dt_s, z)
            for i in range(n):
                z[0, 0, i] += noise[t, j, 0, i]
                z[1, 0, i] += noise[t, j, 1, i]
                estimate[t, k, i], estimate_rate[t, k, i] = post[0, 0, i], post[1, 0, i]
                u[t, k, i], u_perp[t, k, i] = cmd[0, i], perp[0, i]
            a_task[t, k] = task[0]
        state[:, t], prior[:, t] = z[:, 0], pri[:, 0]
