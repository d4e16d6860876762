"""The apparatus's closed loop as a compiled MuJoCo control callback, run on the batch's threads.

MuJoCo calls ``mjcb_control(m, d)`` inside every ``mj_step``, after the
position and velocity stages and before the actuation. `control_function` (a
numba ``cfunc``) runs there, one simulation at a time, on whichever thread of
the `mujoco.batch.Batch` steps it: at each control instant t_k it reads its pad
forces, draws that trial's noise from its own generator (`ziggurat`),
with beam feedback (`controllers.beam`) measures the beam's angle and rate
(their own noise, from the trial's beam generator), runs the beam observer
on them (`controllers.beam_observer`) and sets the moment's target and
estimate from it, runs its Kalman update, commands and prediction
(`controllers.kernels`, the same code as the ideal plant's), writes the
actuator controls, and records the sample. Python then steps a whole block
of control periods per `Batch.step` call, and the controller runs on the
batch's threads, beside the physics, instead of between its calls.

A simulation is the callback's when its ``userdata`` holds `TAG`; its other
slots give the address of its batch's `context.Context` and its trial row. Any other
simulation (another model, or one MuJoCo reset after an instability, which
zeroes userdata) is left alone.

At the first control instant of a call, a simulation's ``d.sensordata`` holds
another simulation's acceleration-stage sensors (the batch's MjData serve
many simulations), so the callback reads that sample's pad forces from the
batch's bound sensordata, which holds the simulation's own last substep; at
later instants of the call ``d.sensordata`` is its own last substep. With
``current_sensors`` it first recomputes the acceleration stage at t_k (the
actuation of the controls still applied), as ``mj_forward`` would.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools

import mujoco.batch
import numba
import numpy as np
from numba import types

from controllers import kernels, law_consensus
from controllers.law_consensus import step as law_step  # the law (protocol.specialise)
from ipms_mj._native import context, jitcache, mjlayout, mjlib, noise, pointers, ziggurat
from ipms_mj._native.pointers import call, clear_byte, f64_at, f64_field, f64_ptr, i64_at, i64_ptr

TAG = 5.0e299 + 271828.0
"""userdata[0] of a simulation the callback drives (an arbitrary, unlikely value)."""

USERDATA_SLOTS = 3
"""userdata the callback reads: [TAG, address of the context, trial row]."""

NONFINITE = -1
"""``fail_cause`` of a trial whose pad force, measurement or force command became NaN or
inf; i >= 0: finger i lost contact for longer than ``max_lost`` samples."""

CACHE = True  # numba's disk cache (protocol.specialise: off for a Python step)

_DATA = mjlayout.data_offsets()
_TIME, _QPOS, _CTRL = _DATA["time"], _DATA["qpos"], _DATA["ctrl"]
_USERDATA, _SENSORDATA, _QVEL = _DATA["userdata"], _DATA["sensordata"], _DATA["qvel"]
_FLG_RNEPOST = _DATA["flg_rnepost"]
_NUSERDATA = mjlayout.model_offsets()["nuserdata"]
CTRL_OFFSET = _CTRL
"""Byte offset of the ``ctrl`` pointer in mjData (for other control callbacks)."""


@numba.njit(inline="always")
def _f64s(address, first, shape):
    """The float64 array at `address` from element `first` on, as a C array of `shape`."""
    return numba.carray(f64_ptr(address + 8 * first), shape)


@numba.njit(inline="always")
def _i64s(address, first, shape):
    """The int64 array at `address` from element `first` on, as a C array of `shape`."""
    return numba.carray(i64_ptr(address + 8 * first), shape)


@numba.njit
def _check(ctx, row, k, contact, measured, command):  # noqa: PLR0917 (compiled: positional)
    """Fail trial row `row` at sample k if a pad has read no force for too long, or on NaN or inf.

    NaN or inf in the pad forces, the measurements or the force command
    (which MuJoCo would zero, with a BADCTRL warning). Returns whether it failed.
    """
    n = ctx.nagent
    last = _i64s(ctx.last_contact, n * row, n)
    fail_step = _i64s(ctx.fail_step, 0, ctx.ntrial)
    fail_cause = _i64s(ctx.fail_cause, 0, ctx.ntrial)
    for i in range(n):
        if contact[i] > ctx.contact_eps_n:
            last[i] = k
    for i in range(n):
        if k - last[i] > ctx.max_lost:
            fail_step[row], fail_cause[row] = k, i
            return True
    for i in range(n):
        if not (np.isfinite(contact[i]) and np.isfinite(measured[i])
                and np.isfinite(command[0, 0, i]) and np.isfinite(command[1, 0, i])):
            fail_step[row], fail_cause[row] = k, NONFINITE
            return True
    return False


@numba.njit  # compiled into, and cached with, the callback (it reads the struct offsets)
def _sensors(m, d, ctx, row, k):
    """The sensordata holding sample k's pad forces (module docstring: which one, and why)."""
    if ctx.current_sensors:  # mj_forward's acceleration stage, with the controls still applied
        stage = _i64s(ctx.acceleration_stage, 0, 4)
        for i in range(3):
            call(stage[i], m, d)
        clear_byte(d, _FLG_RNEPOST)  # else mj_sensorAcc reuses the last substep's body forces
        call(stage[3], m, d)
        sensors = f64_field(d, _SENSORDATA)
    elif k == ctx.first_k:
        sensors = f64_ptr(ctx.sensors + 8 * row * ctx.nsensordata)  # this row of the bound array
    else:
        sensors = f64_field(d, _SENSORDATA)
    return numba.carray(sensors, ctx.nsensordata)


RECORDS = ("measured", "u", "contact_force", "force", "actuator_force", "rate", "beam_angle",
           "qpos")
"""The plant's records the callback writes; bit i of the context's ``held`` says whether
RECORDS[i] is held for every sample (else its field points to one row a trial, scratch)."""


@numba.njit(inline="always")
def _at(ctx, bit, row, sample):
    """The row of record RECORDS[bit] that sample `sample` of trial row `row` is written to."""
    return sample if (ctx.held >> bit) & 1 else row


@numba.njit
def _record(d, ctx, row, sample, sensors, command):  # noqa: PLR0917 (compiled: positional)
    """Record a sample (row `sample` of the trial-major records): pad forces, beam, joints, command.

    Returns:
      (N,) the recorded pad forces, N.
    """
    n, nq = ctx.nagent, ctx.nq
    pad = _i64s(ctx.pad_adr, 0, n)
    contact = _f64s(ctx.contact_force, _at(ctx, 2, row, sample) * n, n)
    actuator = _f64s(ctx.actuator_force, _at(ctx, 4, row, sample) * n, n)
    rate = _f64s(ctx.rate, _at(ctx, 5, row, sample) * n, n)
    for i in range(n):
        contact[i] = sensors[pad[i]]
        actuator[i] = command[0, 0, i]
        rate[i] = command[1, 0, i]
    # a position-stage sensor, current at t_k in the simulation's own sensordata
    own = numba.carray(f64_field(d, _SENSORDATA), ctx.nsensordata)
    _f64s(ctx.beam_angle, _at(ctx, 6, row, sample), 1)[0] = own[ctx.beam_adr]
    qpos = numba.carray(f64_field(d, _QPOS), nq)
    qpos_rec = _f64s(ctx.qpos, _at(ctx, 7, row, sample) * nq, nq)
    for i in range(nq):
        qpos_rec[i] = qpos[i]
    return contact


@numba.njit
def _beam(d, ctx, row, beam):
    """The beam's angle (rad) and rate (rad/s) at t_k into `beam`, each with its own noise."""
    beam[0] = numba.carray(f64_field(d, _SENSORDATA), ctx.nsensordata)[ctx.beam_adr]
    beam[1] = numba.carray(f64_field(d, _QVEL), ctx.beam_dof + 1)[ctx.beam_dof]
    if ctx.noisy:  # the trial's own beam generator: two unit normals per sample
        generator = _i64s(ctx.beam_generators, ziggurat.NADDRESSES * row, ziggurat.NADDRESSES)
        scale = _f64s(ctx.beam_scale, 0, 2)
        beam[0] += scale[0] * ziggurat.standard_normal(generator)
        beam[1] += scale[1] * ziggurat.standard_normal(generator)


@numba.njit
def _sample(m, d, ctx, row, k):
    """Record, measure, run the law's step on sample k of trial row `row`; write the controls."""
    nstep, n, nout = ctx.nstep, ctx.nagent, ctx.nout
    tare = _f64s(ctx.tare, row * n, n)
    command = _f64s(ctx.command, row * 2 * n, (2, 1, n))
    drawn = _f64s(ctx.noise, row * 3 * n, (3, n))
    if ctx.noisy:  # this sample's [w_force, w_rate, v], drawn as the ideal plant draws them
        generator = _i64s(ctx.generators, ziggurat.NADDRESSES * row, ziggurat.NADDRESSES)
        noise.step_noise(generator, _f64s(ctx.scale, 0, 4), drawn)
    sample = row * nstep + k  # trial-major records: this trial's samples are contiguous
    measured = _f64s(ctx.measured, _at(ctx, 0, row, sample) * n, n)
    u = _f64s(ctx.u, _at(ctx, 1, row, sample) * n, (1, n))
    beam = _f64s(ctx.beam_measured, 2 * row, 2)  # zeros without beam feedback
    if ctx.beam_feedback:
        _beam(d, ctx, row, beam)
    contact = _record(d, ctx, row, sample, _sensors(m, d, ctx, row, k), command)
    force = _f64s(ctx.force, _at(ctx, 3, row, sample) * n, n)
    for i in range(n):
        force[i] = contact[i] - tare[i]
        measured[i] = force[i] + drawn[2, i]
    out = _f64s(ctx.law_out, row * nout, nout)
    law_step(k, measured, beam, _f64s(ctx.law_const, 0, ctx.nconst),
             _f64s(ctx.law_state, row * ctx.nstate, ctx.nstate), u[0], out)
    records, widths = _i64s(ctx.law_records, 0, ctx.nsig), _i64s(ctx.law_widths, 0, ctx.nsig)
    first = 0
    for s in range(ctx.nsig):
        if records[s] != 0:
            record = _f64s(records[s], sample * widths[s], widths[s])
            for i in range(widths[s]):
                record[i] = out[first + i]
        first += widths[s]
    kernels.propagate_trial(0, command, u, ctx.dt_s, command)
    for i in range(n):
        command[0, 0, i] += drawn[0, i]
        command[1, 0, i] += drawn[1, i]
    failed = _check(ctx, row, k, contact, measured, command)
    if k + 1 < nstep and not failed:
        act = _i64s(ctx.act_id, 0, n)
        ctrl = numba.carray(f64_field(d, _CTRL), ctx.nu)
        for i in range(n):
            ctrl[act[i]] = command[0, 0, i] + ctx.preload_n


def claim(batch: mujoco.batch.Batch, address: int) -> None:
    """Make every simulation of `batch` a callback's: userdata [TAG, `address`, trial row].

    Args:
      batch: the simulations (their model's ``nuserdata`` >= `USERDATA_SLOTS`).
      address: what the callback reads at userdata[1] (e.g. `context.Context.address`).
    """
    userdata = batch.bind("userdata")
    userdata[:, 0], userdata[:, 1] = TAG, address
    userdata[:, 2] = np.arange(userdata.shape[0])


@numba.njit(inline="always")
def own_trial(m, d):
    """(context address, trial row) of a simulation the callback drives, else (0, -1)."""
    if i64_at(m, _NUSERDATA) < USERDATA_SLOTS:
        return np.int64(0), np.int64(-1)
    userdata = numba.carray(f64_field(d, _USERDATA), USERDATA_SLOTS)
    if userdata[0] != TAG:
        return np.int64(0), np.int64(-1)
    return np.int64(userdata[1]), np.int64(userdata[2])


@numba.njit(inline="always")
def substep(d, timestep_s):
    """The simulation's physics step count, from its time (s) and the timestep (s)."""
    return np.int64(np.round(f64_at(d, _TIME) / timestep_s))


def _control(m, d):
    """mjcb_control: one control sample of an apparatus trial, at its control instants only."""
    address, row = own_trial(m, d)
    if row < 0:
        return
    ctx = context.record(address)
    step = substep(d, ctx.timestep_s)
    if step % ctx.nsub != 0:
        return
    k = step // ctx.nsub
    next_k = _i64s(ctx.next_k, 0, ctx.ntrial)
    failed = _i64s(ctx.fail_step, 0, ctx.ntrial)[row] >= 0
    block = k - ctx.block_start
    if failed or k != next_k[row] or block < 0 or block >= ctx.block_len:
        return  # a failed trial's simulation runs on with its last controls
    _sample(m, d, ctx, row, k)
    next_k[row] = k + 1


_BUILD = (_TIME, _FLG_RNEPOST, _QPOS, _QVEL, _CTRL, _USERDATA, _SENSORDATA, _NUSERDATA,
          jitcache.fingerprint(kernels, law_consensus, noise, ziggurat, pointers, context))
"""What the compiled callback bakes in: the struct offsets it reads, and the
sources of the modules whose compiled code (and context layout) it inlines."""


@numba.njit(cache=CACHE)
def _built_with():
    """`_BUILD` as it was when the cached compiled code was built."""
    return _BUILD


CONTROL_SIGNATURE = types.void(types.voidptr, types.voidptr)
"""numba signature of an mjcb_control: void(const mjModel*, mjData*)."""


def as_control(compiled: numba.core.ccallback.CFunc) -> ctypes._CFuncPtr:
    """A compiled mjcb_control as the ctypes function `mujoco.set_mjcb_control` takes."""
    return ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(compiled.address)


@functools.cache
def control_function() -> ctypes._CFuncPtr:
    """The closed loop as a C function, for `mujoco.set_mjcb_control` (compiled on first use).

    numba caches the compiled code on disk. Code cached under a MuJoCo with
    other struct offsets, or before the modules it inlines changed (neither of
    which numba's cache notices), is recompiled and replaces the cache
    (`ipms_mj._native.jitcache`).
    """
    compiled = numba.cfunc(CONTROL_SIGNATURE, cache=CACHE)(_control)
    if jitcache.refresh(_built_with, _BUILD):
        compiled._cache.flush()  # numba's CFunc has no recompile()
        compiled.compile()
    return as_control(compiled)


def installed() -> contextlib.AbstractContextManager[None]:
    """The closed loop installed as MuJoCo's mjcb_control meanwhile (`mjlib.installed`)."""
    return mjlib.installed(control_function())


@functools.cache
def acceleration_stage() -> np.ndarray:
    """Addresses of the acceleration stage's functions (the callback's, with current_sensors).

    Returns:
      (4,) int64: mj_fwdActuation, mj_fwdAcceleration, mj_fwdConstraint, mj_sensorAcc.
    """
    names = ("mj_fwdActuation", "mj_fwdAcceleration", "mj_fwdConstraint", "mj_sensorAcc")
    return np.array([mjlib.function_address(n) for n in names], dtype=np.int64)
