"""The apparatus plant: the MuJoCo seesaw closed through the same law (model.md section 8).

Each agent's command u_i drives its own noisy double integrator, as in the
ideal plant, but that state is now a force *command*:

    z_cmd,k+1 = F z_cmd,k + B u_k + w_k          (process noise enters the command)
    ctrl over [t_k, t_k+1) = z_cmd,k+1[0] + p    (the finger's actuator force, N)
    m_k = c_k - c_0 + v_k                        (the pad's contact force c, tared, plus noise)

with p = ``apparatus.preload_n``: each finger rests on its pad with p before
the trial (it starts at the static penetration p / K) and the sensor is zeroed
there, as a lab zeroes its sensors with the fingers resting, so a finger lifts
off only if its command falls below -p.

Physics substeps between control updates (`apparatus.timestep_s`); all trials
of a chunk run in one `mujoco.batch.Batch`, and the law runs inside the
physics, as MuJoCo's control callback (`ipms_mj.plants.callback`), on the
batch's threads; each `Batch.step` call advances `BLOCK_STEPS` control
periods. By default sample k's pad forces are those of the last physics
substep before t_k (a latency of one timestep, 0.5 ms);
``apparatus.current_sensors`` reads them at t_k itself, recomputing the
acceleration stage there. The beam angle and joint positions are those at t_k.

Finger weight: with ``apparatus.finger_gravcomp`` (default) the finger bodies
are gravity-compensated, so the pads carry the actuator force alone; the pads
are massless, so their own weight is not on the sensors. With stiff contact,
light fingers and the beam locked, the tared contact force equals the command
and the plant reproduces the ideal plant driven by the same noise.

A trial stops (its later samples NaN) when MuJoCo raises a warning counter
(NaN, inf or huge state: MuJoCo then resets that simulation), when a pad
force, measurement or force command is not finite, or when a finger's pad
reads no contact force for longer than ``apparatus.max_contact_loss_s``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import mujoco
import mujoco.batch
import numpy as np

from controllers.law import LawParams, Record, TeamController
from ipms_mj import ziggurat
from ipms_mj.apparatus_params import FINGER_NAMES, ApparatusParams
from ipms_mj.config import Config, ConfigError
from ipms_mj.plants import callback, mjcf, mjlayout
from ipms_mj.streams import Noise

BLOCK_STEPS = 128
"""Control steps per noise block."""

CONTACT_EPS_N = 1e-9
"""A pad force at or below this counts as no contact (N)."""

SIGNALS = ("contact_force", "actuator_force", "beam_angle", "qpos")
"""Apparatus signals the plant records beside the common ones."""


def substeps(config: Config) -> int:
    """Physics steps per control period.

    Raises:
      ConfigError: if the control period is not a whole number of physics steps.
    """
    ratio = config.trial.dt_s / config.apparatus.timestep_s
    count = round(ratio)
    if count < 1 or abs(ratio - count) > 1e-9 * ratio:
        raise ConfigError(
            f"apparatus.timestep_s: must divide the control period 1/trial.control_rate_hz = "
            f"{config.trial.dt_s:g} s into a whole number of physics steps, got "
            f"{config.apparatus.timestep_s:g} s ({ratio:.6g} steps)")
    return count


def check(config: Config) -> None:
    """Fail before any simulation if `config` cannot run on the apparatus."""
    if config.agents.names != FINGER_NAMES:
        raise ConfigError(f"agents.names: the apparatus has the four pads {list(FINGER_NAMES)}, "
                          f"got {list(config.agents.names)}")
    substeps(config)


def build(params: ApparatusParams) -> mujoco.MjModel:
    """The compiled apparatus model of these parameters."""
    return mjcf.build_model(params)


@dataclasses.dataclass(frozen=True)
class ApparatusRecord:
    """Time-major apparatus signals, row k at sample k.

    Attributes:
      contact_force: (nstep, ntrial, 4) pad normal force, noise-free, N
        (with the preload).
      force: (nstep, ntrial, 4) the same, tared: minus its value at t = 0, N.
      command: (nstep, 2, ntrial, 4) the agents' force command [force (N),
        rate (N/s)] at t_k; force k is the actuator force applied over
        [t_k-1, t_k).
      beam_angle: (nstep, ntrial) beam tilt at t_k, rad (positive: B's end down).
      qpos: (nstep, ntrial, nq) joint positions (beam hinge rad, fingers m).
    """

    contact_force: np.ndarray
    force: np.ndarray
    command: np.ndarray
    beam_angle: np.ndarray
    qpos: np.ndarray

    @classmethod
    def empty(cls, nstep: int, ntrial: int, nq: int) -> ApparatusRecord:
        """Uninitialised arrays, stored trial-major (`trial_major`) in these time-major shapes."""
        n, by_trial = len(FINGER_NAMES), (1, 0, 2)
        return cls(np.empty((ntrial, nstep, n)).transpose(by_trial),
                   np.empty((ntrial, nstep, n)).transpose(by_trial),
                   np.empty((ntrial, nstep, 2, n)).transpose(1, 2, 0, 3),
                   np.empty((ntrial, nstep)).T, np.empty((ntrial, nstep, nq)).transpose(by_trial))

    def rows(self, cols: slice) -> ApparatusRecord:
        """The record restricted to trials `cols` (views)."""
        return ApparatusRecord(self.contact_force[:, cols], self.force[:, cols],
                               self.command[:, :, cols], self.beam_angle[:, cols],
                               self.qpos[:, cols])


def simulate(
    law: LawParams,
    config: Config,
    model: mujoco.MjModel,
    shares: np.ndarray,
    noise: Noise,
    *,
    measured_out: np.ndarray,
    rec: Record,
    app: ApparatusRecord,
    threads: int = 0,
    progress: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, list[str]]:
    """Run a batch of trials of the closed loop on the apparatus.

    The controller runs inside the physics (`ipms_mj.plants.callback`); each
    `Batch.step` call advances a block of `BLOCK_STEPS` control periods.

    Args:
      law: the controllers' parameters.
      config: the configuration (its apparatus section built `model`).
      model: the compiled apparatus.
      shares: (ntrial, 4) sharing ratios.
      noise: the trials' noise.
      measured_out: (nstep, ntrial, 4) to fill with the measured force, N.
      rec: the controller's record to fill.
      app: the apparatus record to fill.
      threads: batch threads (0: all cores).
      progress: called with the number of control steps just completed.

    Returns:
      (ntrial,) first failed step of each trial or -1, and a message per
      trial ("" where it did not fail).
    """
    mjlayout.check(model)
    ntrial, nstep, nsub = shares.shape[0], law.nstep, substeps(config)
    ids = mjcf.ApparatusIds.from_model(model)
    batch = mujoco.batch.Batch(model, nsim=ntrial, nthread=threads)
    ctrl_in, sensors, qpos = batch.bind("ctrl"), batch.bind("sensordata"), batch.bind("qpos")
    userdata = batch.bind("userdata")
    batch.reset(keyframe=model.key("home").id)
    preload = config.apparatus.preload_n
    qpos[:, ids.finger_qpos_adr] += preload / config.apparatus.contact_stiffness_n_per_m
    ctrl_in[:, ids.actuator_id] = preload
    batch.forward()
    tare = sensors[:, ids.pad_force_adr].copy()
    team = TeamController(law, shares)
    outputs = {callback.MEASURED: measured_out, callback.ESTIMATE: rec.estimate, callback.U: rec.u,
               callback.A_TASK: rec.a_task, callback.U_PERP: rec.u_perp,
               callback.CONTACT: app.contact_force, callback.FORCE: app.force,
               callback.COMMAND_REC: app.command,
               callback.BEAM: app.beam_angle, callback.QPOS_REC: app.qpos}
    # the callback writes each trial's samples in its own contiguous run of memory
    by_trial = {slot: _trial_major(arr) for slot, arr in outputs.items()}
    work = {slot: arr if arr.flags.c_contiguous else np.empty(arr.shape)
            for slot, arr in by_trial.items()}
    ctx = _context(law, config, model, ids, team, tare, sensors, noise, work)
    userdata[:, 0], userdata[:, 1], userdata[:, 2] = callback.TAG, ctx.address, np.arange(ntrial)
    warned = _Warnings(ntrial)
    with callback.installed(), noise.lent() as generators:
        ctx.set(callback.NOISY, int(generators is not None))
        ctx.point(callback.GENERATORS, np.zeros((ntrial, ziggurat.NADDRESSES), dtype=np.int64)
                  if generators is None else generators)
        for start in range(0, nstep, BLOCK_STEPS):
            stop = min(start + BLOCK_STEPS, nstep)
            ctx.set(callback.BLOCK_START, start)
            ctx.set(callback.BLOCK_LEN, stop - start)
            ctx.set(callback.FIRST_K, start)
            periods = stop - start - (stop == nstep)  # the last sample needs no physics after it
            if periods:
                batch.step(nstep=nsub * periods)
            if stop == nstep:
                ctx.set(callback.FIRST_K, nstep - 1)
                batch.forward()  # runs the callback at the last sample
            warned.check(start, stop, ctx.array(callback.NEXT_K), batch.warning)
            if progress is not None:
                progress(stop - start)
    for slot, arr in by_trial.items():
        if work[slot] is not arr:
            arr[...] = work[slot]
    # a failed trial's samples from its failure on were not written: the runner sets them to NaN
    return _failures(ctx, warned, law.dt_s)


def _trial_major(arr: np.ndarray) -> np.ndarray:
    """A time-major (nstep, [2,] ntrial, ...) record as a trial-major (ntrial, nstep, ...) view."""
    if arr.ndim == 2:
        return arr.T
    return arr.transpose(2, 0, 1, 3) if arr.ndim == 4 else arr.transpose(1, 0, 2)


def _context(law: LawParams, config: Config, model: mujoco.MjModel, ids: mjcf.ApparatusIds,  # noqa: PLR0913, PLR0917
             team: TeamController, tare: np.ndarray, sensors: np.ndarray, noise: Noise,
             outputs: dict[int, np.ndarray]) -> callback.Context:
    """The callback's context of a batch: sizes, the law, its state and where samples go."""
    cb = callback
    ctx = cb.Context()
    ntrial, n = tare.shape
    sizes = {cb.NSTEP: law.nstep, cb.NTRIAL: ntrial, cb.NAGENT: n, cb.NQ: model.nq,
             cb.NU: model.nu, cb.NSENSORDATA: model.nsensordata, cb.NSUB: substeps(config),
             cb.CURRENT_SENSORS: int(config.apparatus.current_sensors),
             cb.BEAM_ADR: ids.beam_angle_adr,
             cb.MAX_LOST: int(np.ceil(config.apparatus.max_contact_loss_s / law.dt_s))}
    for slot, value in sizes.items():
        ctx.set(slot, int(value))
    params = np.zeros(cb.NPARAMS)
    params[[cb.DT, cb.TIMESTEP, cb.PRELOAD, cb.CONTACT_EPS]] = (
        law.dt_s, model.opt.timestep, config.apparatus.preload_n, CONTACT_EPS_N)
    params[cb.C00:cb.SD + 1] = noise.scale
    if sensors.shape != (ntrial, model.nsensordata) or not sensors.flags.c_contiguous:
        raise RuntimeError(f"Batch.bind('sensordata') is not a C-contiguous (nsim, nsensordata) "
                           f"array (shape {sensors.shape}, strides {sensors.strides})")
    arrays = {cb.PARAMS: params, cb.GAINS: law.gains, cb.OFFSET: law.task.offset,
              cb.MATRIX: team.matrix, cb.BIAS: team.bias, cb.TARE: tare,
              cb.PRIOR: team.prior.transpose(1, 0, 2),
              cb.COMMAND: np.zeros((ntrial, 2, n)), cb.NOISE: np.zeros((ntrial, 3, n)),
              cb.SENSORS: sensors,
              cb.PAD_ADR: ids.pad_force_adr, cb.ACT_ID: ids.actuator_id,
              cb.NEXT_K: np.zeros(ntrial, dtype=np.int64),
              cb.LAST_CONTACT: np.full((ntrial, n), -1, dtype=np.int64),
              cb.FAIL_STEP: np.full(ntrial, -1, dtype=np.int64),
              cb.FAIL_CAUSE: np.zeros(ntrial, dtype=np.int64),
              cb.ACCELERATION_STAGE: cb.acceleration_stage()}
    for slot, arr in arrays.items():
        ctx.point(slot, np.ascontiguousarray(arr, dtype=np.int64 if arr.dtype.kind in "iu"
                                             else np.float64))
    for slot, arr in outputs.items():
        ctx.point(slot, arr)  # written in place: must be C-contiguous float64 already
    return ctx


class _Warnings:
    """The first sample at which each trial's MuJoCo warning counters rose, and their kinds.

    MuJoCo resets a simulation whose state turns NaN, inf or huge (raising a
    warning counter) and goes on; the reset clears its userdata, so the
    callback leaves it alone from then on and its later samples are never
    written: it failed at the first sample the callback missed. A warning
    without a reset (a bad control, zeroed) is dated to the first sample of the
    block of `BLOCK_STEPS` in which it rose: its samples cannot be trusted.
    """

    def __init__(self, ntrial: int):
        self.step = np.full(ntrial, -1)
        self.kinds = [""] * ntrial
        self._counts = np.zeros(ntrial, dtype=np.int64)

    def check(self, start: int, stop: int, next_k: np.ndarray, warning: np.ndarray) -> None:
        """After the block of samples start..stop-1: date the trials whose counters rose."""
        counts = warning[:, :, 1].sum(axis=1)
        for row in np.flatnonzero((counts > self._counts) & (self.step < 0)):
            self.step[row] = next_k[row] if next_k[row] < stop else start
            self.kinds[row] = ", ".join(
                mujoco.mjtWarning(i).name for i in np.flatnonzero(warning[row, :, 1]))
        self._counts = counts


def _failures(ctx: callback.Context, warned: _Warnings,
              dt_s: float) -> tuple[np.ndarray, list[str]]:
    """Each trial's first failed step (or -1) and its message.

    The callback fails a trial at a sample with NaN or inf in its loop, or
    whose pad has read no force for too long; MuJoCo's warnings date theirs
    (`_Warnings`); the earlier counts.
    """
    step = ctx.array(callback.FAIL_STEP).copy()
    cause = ctx.array(callback.FAIL_CAUSE)
    max_lost_s = ctx.slots[callback.MAX_LOST] * dt_s
    messages = []
    for row in range(len(step)):
        if warned.step[row] >= 0 and (step[row] < 0 or warned.step[row] <= step[row]):
            step[row] = warned.step[row]
            text = f"MuJoCo warning {warned.kinds[row]} (unstable physics)"
        elif step[row] < 0:
            messages.append("")
            continue
        elif cause[row] == callback.NONFINITE:
            text = "state became NaN or inf"
        else:
            text = (f"{FINGER_NAMES[cause[row]]} lost contact with its pad for more than "
                    f"{max_lost_s:g} s")
        k = int(step[row])
        messages.append(f"{text} at step {k} (t = {k * dt_s:.6g} s)")
    return step, messages
