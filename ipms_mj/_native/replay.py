"""Stepping a batch the way the closed loop does, and replaying a table of actuator controls.

The benchmarks time the apparatus's physics alone against the closed loop:
`step_blocks` is the closed loop's call pattern (one `Batch.step` per block of
control periods), and `replay` drives the same physics with the closed loop's
own actuator controls, through a minimal control callback.
"""

from __future__ import annotations

import functools

import mujoco.batch
import numba
import numpy as np

from ipms_mj._native import callback, mjlib
from ipms_mj._native.callback import own_trial, substep
from ipms_mj._native.pointers import f64_field, f64_ptr, i64_ptr

_TABLE, _NSTEP, _NTRIAL, _NSUB, _NU, _TIMESTEP, _NSLOTS = range(7)
"""The replay's slots (int64): table address, its sizes, substeps, nu, timestep's address."""


def step_blocks(batch: mujoco.batch.Batch, nstep: int, nsub: int, block_steps: int) -> None:
    """Step `batch` through nstep - 1 control periods, one `Batch.step` per block.

    Args:
      batch: the simulations.
      nstep: control samples per trial (the last one needs no physics after it).
      nsub: physics steps per control period.
      block_steps: control periods per `Batch.step` call.
    """
    for start in range(0, nstep - 1, block_steps):
        batch.step(nstep=nsub * (min(start + block_steps, nstep - 1) - start))


def _replay_control(m, d):
    """mjcb_control: row k + 1 of the table from control instant k on (`callback.claim`)."""
    address, t = own_trial(m, d)
    if t < 0:
        return
    slots = numba.carray(i64_ptr(address), _NSLOTS)
    nstep, nu = slots[_NSTEP], slots[_NU]
    table = numba.carray(f64_ptr(slots[_TABLE]), (nstep, slots[_NTRIAL], nu))
    step = substep(d, numba.carray(f64_ptr(slots[_TIMESTEP]), 1)[0])
    k = step // slots[_NSUB]
    if step % slots[_NSUB] == 0 and k + 1 < nstep:
        ctrl = numba.carray(f64_field(d, callback.CTRL_OFFSET), nu)
        for i in range(nu):
            ctrl[i] = table[k + 1, t, i]


@functools.cache
def _replay_function():
    """The replay callback as a C function (compiled once per process, not cached on disk)."""
    return callback.as_control(numba.cfunc(callback.CONTROL_SIGNATURE)(_replay_control))


def replay(batch: mujoco.batch.Batch, controls: np.ndarray, nsub: int, block_steps: int) -> None:
    """Step `batch` through a table of actuator controls, in the closed loop's call pattern.

    Row 0 is applied from t = 0; row k + 1 from control instant k on. MuJoCo's
    profiling timers are off meanwhile, as in the closed loop.

    Args:
      batch: the simulations (their model's ``nuserdata`` >= `callback.USERDATA_SLOTS`),
        in their start state.
      controls: (nstep, ntrial, nu) ``ctrl`` of each trial at each control sample.
      nsub: physics steps per control period.
      block_steps: control periods per `Batch.step` call.
    """
    controls = np.ascontiguousarray(controls, dtype=np.float64)
    nstep, ntrial, nu = controls.shape
    timestep = np.array([batch.get_model(0).opt.timestep])
    slots = np.array([controls.ctypes.data, nstep, ntrial, nsub, nu, timestep.ctypes.data],
                     dtype=np.int64)
    callback.claim(batch, slots.ctypes.data)
    batch.bind("ctrl")[:] = controls[0]
    with mjlib.installed(_replay_function()):
        step_blocks(batch, nstep, nsub, block_steps)
