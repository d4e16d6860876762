"""The ideal plant's closed loop around a law's step, compiled (numba).

Per step of a trial: record the true state, measure it (m = y + v), run the
law's step (`controllers.protocol`), record its commands and signals, then
step the plant, z <- F z + B u + w (`controllers.kernels.propagate_trial`).
Each trial runs its block of steps on its own rows, reading its noise and
writing its samples in their trial-major order.

This module names the paper's law on its law line; `protocol.specialise`
compiles a copy around any other law.
"""

from __future__ import annotations

import numba
import numpy as np

from controllers import kernels
from controllers.law_consensus import step as law_step  # the law (protocol.specialise)

CACHE = True  # numba's disk cache (protocol.specialise: off for a Python step)


@numba.njit(cache=CACHE)
def ideal_steps(start, const, dt_s, noise, state, law_state, plant, records):  # noqa: PLR0913, PLR0917
    """Steps start .. start + B - 1 of the ideal plant's closed loop, trial after trial.

    Args:
      start: first step.
      const: (m,) the law's ``const``.
      dt_s: control period, s.
      noise: (ntrial, B, 3, N) noise of these steps: process noise on force (N)
        and rate (N/s), measurement noise (N).
      state: (2, ntrial, N) true [force (N), rate (N/s)], in and out.
      law_state: (ntrial, nstate) the law's state, in and out.
      plant: (force, rate, measured, u), each (ntrial, nstep, N) out: true force
        (N), rate (N/s), measured force (N), commands (N/s^2); an array with
        no trials is not recorded.
      records: one (ntrial, nstep, width) array per signal of the law, out, in
        its order (an array with no trials is not recorded).
    """
    ntrial, n = state.shape[1], state.shape[2]
    nout = 0
    for rec in records:
        nout += rec.shape[2]
    z, beam = np.empty((2, 1, n)), np.zeros(2)
    meas, cmd, out = np.empty(n), np.empty(n), np.empty(nout)
    force, rate, measured, u = plant
    for row in range(ntrial):
        z[:, 0] = state[:, row]
        for j in range(noise.shape[1]):
            k = start + j
            for i in range(n):
                meas[i] = z[0, 0, i] + noise[row, j, 2, i]
            if force.shape[0]:
                force[row, k] = z[0, 0]
            if rate.shape[0]:
                rate[row, k] = z[1, 0]
            if measured.shape[0]:
                measured[row, k] = meas
            law_step(k, meas, beam, const, law_state[row], cmd, out)
            kernels.propagate_trial(0, z, cmd.reshape((1, n)), dt_s, z)
            for i in range(n):
                z[0, 0, i] += noise[row, j, 0, i]
                z[1, 0, i] += noise[row, j, 1, i]
            if u.shape[0]:
                u[row, k] = cmd
            first = 0
            for rec in records:
                width = rec.shape[2]
                if rec.shape[0]:
                    rec[row, k] = out[first:first + width]
                first += width
        state[:, row] = z[:, 0]
