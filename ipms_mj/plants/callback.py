"""The apparatus's closed loop as a compiled MuJoCo control callback, run on the batch's threads.

MuJoCo calls ``mjcb_control(m, d)`` inside every ``mj_step``, after the
position and velocity stages and before the actuation. `control_function` (a
numba ``cfunc``) runs there, one simulation at a time, on whichever thread of
the `mujoco.batch.Batch` steps it: at each control instant t_k it reads its pad
forces, draws that trial's noise from its own generator (`ipms_mj.ziggurat`),
runs its Kalman update, commands and prediction (`controllers.kernels`, the
same code as the ideal plant's), writes the actuator controls, and records the
sample. Python then steps a whole block of control periods per `Batch.step`
call, and the controller runs on the batch's threads, beside the physics,
instead of between its calls.

A simulation is the callback's when its ``userdata`` holds `TAG`; its other
slots give the address of its batch's `Context` and its trial row. Any other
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
import glob
import os
import threading
from collections.abc import Iterator

import mujoco
import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from controllers import kernels
from ipms_mj import jitcache, streams, ziggurat
from ipms_mj.plants import mjcf, mjlayout

TAG = 5.0e299 + 271828.0
"""userdata[0] of a simulation the callback drives (an arbitrary, unlikely value)."""

USERDATA_SLOTS = mjcf.USERDATA_SLOTS
"""userdata of the apparatus model: [TAG, address of the Context, trial row]."""

# Context slots: int64 values, then addresses of C-contiguous arrays; per-trial arrays are
# trial-major (ntrial, ...), records (ntrial, nstep, ...). GENERATORS: (ntrial,
# ziggurat.NADDRESSES) each trial's noise generator (`streams.Noise.lent`); NOISE:
# (ntrial, 3, N) each trial's current sample's noise [w_force, w_rate, v], drawn when NOISY.
(NSTEP, NTRIAL, NAGENT, NQ, NU, NSENSORDATA, NSUB, FIRST_K, BLOCK_START, BLOCK_LEN,
 CURRENT_SENSORS, BEAM_ADR, MAX_LOST, NOISY, PARAMS, GAINS, OFFSET, MATRIX, BIAS, TARE, PRIOR,
 COMMAND, GENERATORS, NOISE, SENSORS, PAD_ADR, ACT_ID, NEXT_K, LAST_CONTACT, FAIL_STEP,
 FAIL_CAUSE, MEASURED, ESTIMATE, U, A_TASK, U_PERP, CONTACT, FORCE, COMMAND_REC, BEAM, QPOS_REC,
 ACCELERATION_STAGE, CONTEXT_LEN) = range(43)
# PARAMS entries (float64)
DT, TIMESTEP, PRELOAD, CONTACT_EPS, C00, C10, C11, SD, NPARAMS = range(9)

NONFINITE = -1
"""FAIL_CAUSE of a trial whose pad force, measurement or force command became NaN or inf;
i >= 0: finger i lost contact for longer than MAX_LOST samples."""

_DATA = mjlayout.data_offsets()
_TIME, _QPOS, _CTRL = _DATA["time"], _DATA["qpos"], _DATA["ctrl"]
_USERDATA, _SENSORDATA = _DATA["userdata"], _DATA["sensordata"]
_FLG_RNEPOST = _DATA["flg_rnepost"]
_NUSERDATA = mjlayout.model_offsets()["nuserdata"]


@functools.cache
def _library() -> ctypes.CDLL:
    """The MuJoCo library the bindings use (the mj_* functions the callback calls)."""
    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    if not found:
        raise RuntimeError(f"libmujoco not found beside {mujoco.__file__}")
    return ctypes.CDLL(found[0])


@intrinsic
def _call(typingctx, function, m, d):  # noqa: ARG001 (numba's signature)
    """Call the C function void f(const mjModel*, mjData*) at address `function`."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        fnty = ir.FunctionType(ir.VoidType(), [ir.IntType(8).as_pointer()] * 2)
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), [args[1], args[2]])
        return context.get_dummy_value()
    return types.void(types.int64, types.voidptr, types.voidptr), codegen


@intrinsic
def _f64(typingctx, base, offset):  # noqa: ARG001 (numba's signature)
    """The float64 at base + offset bytes."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        address = builder.add(builder.ptrtoint(args[0], ir.IntType(64)), args[1])
        return builder.load(builder.inttoptr(address, ir.PointerType(ir.DoubleType())))
    return types.float64(types.voidptr, types.int64), codegen


@intrinsic
def _i64(typingctx, base, offset):  # noqa: ARG001
    """The int64 at base + offset bytes."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        address = builder.add(builder.ptrtoint(args[0], ir.IntType(64)), args[1])
        return builder.load(builder.inttoptr(address, ir.PointerType(ir.IntType(64))))
    return types.int64(types.voidptr, types.int64), codegen


@intrinsic
def _clear_byte(typingctx, base, offset):  # noqa: ARG001
    """Set the byte at base + offset to 0."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        address = builder.add(builder.ptrtoint(args[0], ir.IntType(64)), args[1])
        byte = builder.inttoptr(address, ir.IntType(8).as_pointer())
        builder.store(ir.Constant(ir.IntType(8), 0), byte)
        return context.get_dummy_value()
    return types.void(types.voidptr, types.int64), codegen


@intrinsic
def _f64_field(typingctx, base, offset):  # noqa: ARG001
    """The (double *) pointer stored at base + offset bytes."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        address = builder.add(builder.ptrtoint(args[0], ir.IntType(64)), args[1])
        slot = builder.inttoptr(address, ir.PointerType(ir.PointerType(ir.DoubleType())))
        return builder.load(slot)
    return types.CPointer(types.float64)(types.voidptr, types.int64), codegen


@intrinsic
def _f64_ptr(typingctx, address):  # noqa: ARG001
    """An integer address as a (double *)."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        return builder.inttoptr(args[0], ir.PointerType(ir.DoubleType()))
    return types.CPointer(types.float64)(types.int64), codegen


@intrinsic
def _i64_ptr(typingctx, address):  # noqa: ARG001
    """An integer address as an (int64 *)."""
    def codegen(context, builder, signature, args):  # noqa: ARG001
        return builder.inttoptr(args[0], ir.PointerType(ir.IntType(64)))
    return types.CPointer(types.int64)(types.int64), codegen


@numba.njit(cache=True)
def _f64s(ctx, slot, first, shape):
    """Array slot `slot` from element `first` on, as a C array of `shape`."""
    return numba.carray(_f64_ptr(ctx[slot] + 8 * first), shape)


@numba.njit(cache=True)
def _check(ctx, t, k, contact, measured, command, eps):  # noqa: PLR0917 (compiled: positional)
    """Fail trial row t at sample k if a pad has read no force for too long, or on NaN or inf.

    NaN or inf in the pad forces, the measurements or the force command
    (which MuJoCo would zero, with a BADCTRL warning). Returns whether it failed.
    """
    ntrial, n = ctx[NTRIAL], ctx[NAGENT]
    last = numba.carray(_i64_ptr(ctx[LAST_CONTACT] + 8 * n * t), n)
    fail_step = numba.carray(_i64_ptr(ctx[FAIL_STEP]), ntrial)
    fail_cause = numba.carray(_i64_ptr(ctx[FAIL_CAUSE]), ntrial)
    for i in range(n):
        if contact[0, i] > eps:
            last[i] = k
    for i in range(n):
        if k - last[i] > ctx[MAX_LOST]:
            fail_step[t], fail_cause[t] = k, i
            return True
    for i in range(n):
        if not (np.isfinite(contact[0, i]) and np.isfinite(measured[0, i])
                and np.isfinite(command[0, 0, i]) and np.isfinite(command[1, 0, i])):
            fail_step[t], fail_cause[t] = k, NONFINITE
            return True
    return False


@numba.njit  # compiled into, and cached with, the callback (it reads the struct offsets)
def _sensors(m, d, ctx, t, k):
    """The sensordata holding sample k's pad forces (module docstring: which one, and why)."""
    if ctx[CURRENT_SENSORS]:  # mj_forward's acceleration stage, with the controls still applied
        stage = numba.carray(_i64_ptr(ctx[ACCELERATION_STAGE]), 4)
        for i in range(3):
            _call(stage[i], m, d)
        _clear_byte(d, _FLG_RNEPOST)  # else mj_sensorAcc reuses the last substep's body forces
        _call(stage[3], m, d)
        sensors = _f64_field(d, _SENSORDATA)
    elif k == ctx[FIRST_K]:
        sensors = _f64_ptr(ctx[SENSORS] + 8 * t * ctx[NSENSORDATA])  # row t of the bound array
    else:
        sensors = _f64_field(d, _SENSORDATA)
    return numba.carray(sensors, ctx[NSENSORDATA])


@numba.njit
def _record(d, ctx, t, k, sensors, command):  # noqa: PLR0917 (compiled: positional)
    """Record sample k of trial row t: pad forces, beam angle, joint positions, force command.

    Returns:
      (1, N) the recorded pad forces, N.
    """
    nstep, n, nq = ctx[NSTEP], ctx[NAGENT], ctx[NQ]
    sample = t * nstep + k  # trial-major records: this trial's samples are contiguous
    pad = numba.carray(_i64_ptr(ctx[PAD_ADR]), n)
    contact = _f64s(ctx, CONTACT, sample * n, (1, n))
    command_rec = _f64s(ctx, COMMAND_REC, sample * 2 * n, (2, n))
    for i in range(n):
        contact[0, i] = sensors[pad[i]]
        command_rec[0, i] = command[0, 0, i]
        command_rec[1, i] = command[1, 0, i]
    # a position-stage sensor, current at t_k in the simulation's own sensordata
    beam = numba.carray(_f64_field(d, _SENSORDATA), ctx[NSENSORDATA])[ctx[BEAM_ADR]]
    _f64s(ctx, BEAM, sample, 1)[0] = beam
    qpos = numba.carray(_f64_field(d, _QPOS), nq)
    qpos_rec = _f64s(ctx, QPOS_REC, sample * nq, nq)
    for i in range(nq):
        qpos_rec[i] = qpos[i]
    return contact


@numba.njit
def _sample(m, d, ctx, t, k):
    """Record, measure, update, command and predict sample k of trial row t; write the controls.

    The law's kernels run on this trial's own rows, as a batch of one trial.
    """
    nstep, n = ctx[NSTEP], ctx[NAGENT]
    params = numba.carray(_f64_ptr(ctx[PARAMS]), NPARAMS)
    gains = numba.carray(_f64_ptr(ctx[GAINS]), (nstep, 2))
    offset = numba.carray(_f64_ptr(ctx[OFFSET]), nstep)
    matrix = numba.carray(_f64_ptr(ctx[MATRIX]), (2, n, n + 1))
    bias = _f64s(ctx, BIAS, t * n, (1, n))
    tare = _f64s(ctx, TARE, t * n, n)
    prior = _f64s(ctx, PRIOR, t * 2 * n, (2, 1, n))
    command = _f64s(ctx, COMMAND, t * 2 * n, (2, 1, n))
    noise = _f64s(ctx, NOISE, t * 3 * n, (3, n))
    if ctx[NOISY]:  # this sample's [w_force, w_rate, v], drawn as the ideal plant draws them
        generator = numba.carray(_i64_ptr(ctx[GENERATORS] + 8 * ziggurat.NADDRESSES * t),
                                 ziggurat.NADDRESSES)
        streams.step_noise(generator, params[C00:SD + 1], noise)
    sample = t * nstep + k
    measured = _f64s(ctx, MEASURED, sample * n, (1, n))
    estimate = _f64s(ctx, ESTIMATE, sample * 2 * n, (2, 1, n))
    u = _f64s(ctx, U, sample * n, (1, n))
    a_task = _f64s(ctx, A_TASK, sample, 1)
    u_perp = _f64s(ctx, U_PERP, sample * n, (1, n))

    contact = _record(d, ctx, t, k, _sensors(m, d, ctx, t, k), command)
    force = _f64s(ctx, FORCE, sample * n, n)
    for i in range(n):
        force[i] = contact[0, i] - tare[i]
        measured[0, i] = force[i] + noise[2, i]
    dt = params[DT]
    kernels.update_and_command_trial(0, measured, prior, gains[k, 0], gains[k, 1], matrix, bias,
                                     offset[k], estimate, u, a_task, u_perp)
    kernels.propagate_trial(0, estimate, u, dt, prior)
    kernels.propagate_trial(0, command, u, dt, command)
    for i in range(n):
        command[0, 0, i] += noise[0, i]
        command[1, 0, i] += noise[1, i]
    failed = _check(ctx, t, k, contact, measured, command, params[CONTACT_EPS])
    if k + 1 < nstep and not failed:
        act = numba.carray(_i64_ptr(ctx[ACT_ID]), n)
        ctrl = numba.carray(_f64_field(d, _CTRL), ctx[NU])
        for i in range(n):
            ctrl[act[i]] = command[0, 0, i] + params[PRELOAD]


def _control(m, d):
    """mjcb_control: one control sample of an apparatus trial, at its control instants only."""
    if _i64(m, _NUSERDATA) < USERDATA_SLOTS:
        return
    userdata = numba.carray(_f64_field(d, _USERDATA), USERDATA_SLOTS)
    if userdata[0] != TAG:
        return
    ctx = numba.carray(_i64_ptr(np.int64(userdata[1])), CONTEXT_LEN)
    t = np.int64(userdata[2])
    params = numba.carray(_f64_ptr(ctx[PARAMS]), NPARAMS)
    substep = np.int64(np.round(_f64(d, _TIME) / params[TIMESTEP]))
    if substep % ctx[NSUB] != 0:
        return
    k = substep // ctx[NSUB]
    next_k = numba.carray(_i64_ptr(ctx[NEXT_K]), ctx[NTRIAL])
    failed = numba.carray(_i64_ptr(ctx[FAIL_STEP]), ctx[NTRIAL])[t] >= 0
    block = k - ctx[BLOCK_START]
    if failed or k != next_k[t] or block < 0 or block >= ctx[BLOCK_LEN]:
        return  # a failed trial's simulation runs on with its last controls
    _sample(m, d, ctx, t, k)
    next_k[t] = k + 1


class Context:
    """The slots the callback reads for one batch, and the arrays they point to (kept alive)."""

    def __init__(self):
        """Empty slots."""
        self.slots = np.zeros(CONTEXT_LEN, dtype=np.int64)
        self._arrays: dict[int, np.ndarray] = {}

    @property
    def address(self) -> int:
        """Address of the slots, for the simulations' userdata."""
        return self.slots.ctypes.data

    def set(self, slot: int, value: int) -> None:
        """An integer slot."""
        self.slots[slot] = value

    def array(self, slot: int) -> np.ndarray:
        """The array of an array slot."""
        return self._arrays[slot]

    def point(self, slot: int, array: np.ndarray) -> None:
        """An array slot: `array` must be C-contiguous float64 or int64, and is kept alive."""
        if not array.flags.c_contiguous or array.dtype not in (np.float64, np.int64):
            raise ValueError(f"context slot {slot}: needs a C-contiguous float64 or int64 array, "
                             f"got {array.dtype} with strides {array.strides}")
        self._arrays[slot] = array
        self.slots[slot] = array.ctypes.data


_BUILD = (_TIME, _FLG_RNEPOST, _QPOS, _CTRL, _USERDATA, _SENSORDATA, _NUSERDATA,
          jitcache.fingerprint(kernels, streams, ziggurat))
"""What the compiled callback bakes in: the struct offsets it reads, and the
sources of the modules whose compiled code it inlines."""


@numba.njit(cache=True)
def _built_with():
    """`_BUILD` as it was when the cached compiled code was built."""
    return _BUILD


@functools.cache
def control_function() -> ctypes._CFuncPtr:
    """The callback as a C function, for `mujoco.set_mjcb_control` (compiled on first use).

    numba caches the compiled code on disk. Code cached under a MuJoCo with
    other struct offsets, or before the modules it inlines changed (neither of
    which numba's cache notices), is recompiled and replaces the cache
    (`ipms_mj.jitcache`).
    """
    signature = types.void(types.voidptr, types.voidptr)
    compiled = numba.cfunc(signature, cache=True)(_control)
    if jitcache.refresh(_built_with, _BUILD):
        compiled._cache.flush()  # numba's CFunc has no recompile()
        compiled.compile()
    return ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(compiled.address)


@functools.cache
def acceleration_stage() -> np.ndarray:
    """Addresses of the acceleration stage's functions (the callback's, with current_sensors).

    Returns:
      (4,) int64: mj_fwdActuation, mj_fwdAcceleration, mj_fwdConstraint, mj_sensorAcc.
    """
    lib = _library()
    names = ("mj_fwdActuation", "mj_fwdAcceleration", "mj_fwdConstraint", "mj_sensorAcc")
    return np.array([ctypes.cast(getattr(lib, n), ctypes.c_void_p).value for n in names],
                    dtype=np.int64)


@contextlib.contextmanager
def timers_off() -> Iterator[None]:
    """MuJoCo's profiling timers off meanwhile (the C global mjcb_time NULL); restored after.

    The Python bindings install a timer (two clock_gettime calls at each of
    MuJoCo's ~15 timer points per step) when they make their first MjData.
    Nothing here reads ``data.timer``, and the timer made this model's open
    loop 1.19 times slower (scripts/bench.py: apparatus_timers_slowdown).
    """
    timer = ctypes.c_void_p.in_dll(_library(), "mjcb_time")
    previous = timer.value
    timer.value = None
    try:
        yield
    finally:
        timer.value = previous


_installed = threading.Lock()


@contextlib.contextmanager
def installed() -> Iterator[None]:
    """Install the callback as MuJoCo's (process-wide) mjcb_control, with `timers_off`.

    Both are restored afterwards. One apparatus simulation at a time per
    process: a second one waits here.
    """
    with _installed, timers_off():
        previous = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(control_function())
        try:
            yield
        finally:
            mujoco.set_mjcb_control(previous)
