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
from ipms_mj._native.context import Context, Struct
from ipms_mj._native.pointers import f64_field, f64_ptr

_REPLAY = Struct((
    ("controls", "a", "(ntrial, nstep, nu) the table"),
    ("ntrial", "i", "trials"),
    ("nstep", "i", "control samples per trial"),
    ("nu", "i", "model.nu"),
    ("nsub", "i", "physics steps per control period"),
    ("timestep_s", "f", "physics timestep, s"),
))
"""The replay callback's context."""

_read = _REPLAY.read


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
    """mjcb_control: sample k + 1 of the trial's controls from instant k on (`callback.claim`)."""
    address, t = own_trial(m, d)
    if t < 0:
        return
    ctx = _read(address)
    nstep, nu = ctx.nstep, ctx.nu
    table = numba.carray(f64_ptr(ctx.controls), (ctx.ntrial, nstep, nu))
    step = substep(d, ctx.timestep_s)
    k = step // ctx.nsub
    if step % ctx.nsub == 0 and k + 1 < nstep:
        ctrl = numba.carray(f64_field(d, callback.CTRL_OFFSET), nu)
        for i in range(nu):
            ctrl[i] = table[t, k + 1, i]


@functools.cache
def _replay_function():
    """The replay callback as a C function (compiled once per process, not cached on disk)."""
    return callback.as_control(numba.cfunc(callback.CONTROL_SIGNATURE)(_replay_control))


def replay(batch: mujoco.batch.Batch, controls: np.ndarray, nsub: int, block_steps: int) -> None:
    """Step `batch` through a table of actuator controls, in the closed loop's call pattern.

    Sample 0 is applied from t = 0; sample k + 1 from control instant k on. MuJoCo's
    profiling timers are off meanwhile, as in the closed loop.

    Args:
      batch: the simulations (their model's ``nuserdata`` >= `callback.USERDATA_SLOTS`),
        in their start state.
      controls: (ntrial, nstep, nu) ``ctrl`` of each trial at each control sample.
      nsub: physics steps per control period.
      block_steps: control periods per `Batch.step` call.
    """
    controls = np.ascontiguousarray(controls, dtype=np.float64)
    ntrial, nstep, nu = controls.shape
    ctx = Context(_REPLAY)
    ctx.set(ntrial=ntrial, nstep=nstep, nu=nu, nsub=nsub,
            timestep_s=batch.get_model(0).opt.timestep)
    ctx.point(controls=controls)
    callback.claim(batch, ctx.address)
    batch.bind("ctrl")[:] = controls[:, 0]
    with mjlib.installed(_replay_function()):
        step_blocks(batch, nstep, nsub, block_steps)
