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
physics, as MuJoCo's control callback (`ipms_mj._native.callback`), on the
batch's threads; each `Batch.step` call advances `BLOCK_STEPS` control
periods. By default sample k's pad forces are those of the last physics
substep before t_k (a latency of one timestep, 0.5 ms);
``apparatus.current_sensors`` reads them at t_k itself, recomputing the
acceleration stage there. The beam angle and joint positions are those at t_k.

The law is the ideal plant's, task Jacobian included (`controllers.law`): a
moment task variable is the moment of the agents' estimated forces. In
MOVING with beam feedback (`Config.beam_feedback`) the agents also
measure the beam's angle and rate at t_k, each with its own noise from the
trial's beam stream; with ``task.beam_observer`` (default) the team's beam
observer (`controllers.beam_observer`, built here from the beam's inertia
and the pivot: the pad forces the agents estimate turn the beam alone)
turns them into the beam's angle, rate and the moment the force estimates
miss. A PD on the angle and rate sets the moment's target
(`controllers.beam`; recorded as ``moment_target``).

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

from collections.abc import Callable, Collection

import mujoco
import mujoco.batch
import numpy as np

from controllers import laws, protocol
from controllers.beam_observer import Observer
from controllers.law import LawParams
from controllers.protocol import Law, Offer
from ipms_mj._native import callback, mjlayout, ziggurat
from ipms_mj._native.context import Context
from ipms_mj.config import Config, ConfigError, law_of, law_params
from ipms_mj.plants import base, mjcf
from ipms_mj.plants.base import BLOCK_STEPS
from ipms_mj.plants.params import FINGER_NAMES, ApparatusParams, Condition
from ipms_mj.plants.streams import Noise

CONTACT_EPS_N = 1e-9
"""A pad force at or below this counts as no contact (N)."""

MAX_SUBSTEPS = 10_000
"""Physics steps per control period, at most: 10^4 MuJoCo steps per sample already make a
trial of 23,001 samples 2.3e8 steps; a finer timestep only slows the run."""


def substeps(dt_s: float, timestep_s: float) -> int:
    """Physics steps per control period.

    Args:
      dt_s: control period, s.
      timestep_s: physics timestep, s.

    Raises:
      ConfigError: if the control period is not a whole number of physics steps, or more
        than `MAX_SUBSTEPS`.
    """
    ratio = dt_s / timestep_s
    if not ratio <= MAX_SUBSTEPS:
        raise ConfigError(
            f"apparatus.timestep_s: must divide the control period 1/trial.control_rate_hz = "
            f"{dt_s:g} s into at most {MAX_SUBSTEPS} physics steps, got {timestep_s:g} s "
            f"({ratio:.6g} steps)")
    count = round(ratio)
    if count < 1 or abs(ratio - count) > 1e-9 * ratio:
        raise ConfigError(
            f"apparatus.timestep_s: must divide the control period 1/trial.control_rate_hz = "
            f"{dt_s:g} s into a whole number of physics steps, got {timestep_s:g} s "
            f"({ratio:.6g} steps)")
    return count


def check(config: Config) -> None:
    """Fail before any simulation if `config` cannot run on the apparatus."""
    if config.agents.names != FINGER_NAMES:
        raise ConfigError(f"agents.names: the apparatus has the four pads {list(FINGER_NAMES)}, "
                          f"got {list(config.agents.names)}")
    substeps(config.trial.dt_s, config.apparatus.timestep_s)


class ApparatusPlant:
    """The law closing the loop on the MuJoCo seesaw (`base.PlantProtocol`).

    Attributes:
      law: the controllers' parameters; their control period is the plant's.
      params: the apparatus's physical parameters.
      model: the compiled model of `params`.
      nsub: physics steps per control period.
      threads: MuJoCo batch threads (0: all cores); results do not depend on it.
    """

    def __init__(self, law: LawParams, params: ApparatusParams, *, threads: int = 0,  # noqa: PLR0913
                 kind: Law | None = None, settings: object = None):
        """Build the model of `params` and check it against the compiled callback.

        `law` is the task and noise the law is built on, `kind` the law that
        closes the loop (None: the paper's), `settings` its settings (None: defaults).

        Raises:
          ConfigError: if the law is not of the four fingers, or its control
            period is not a whole number of physics steps.
        """
        if law.nagent != len(FINGER_NAMES):
            raise ConfigError(f"agents.names: the apparatus has the four pads "
                              f"{list(FINGER_NAMES)}, got {law.nagent} agents")
        self.law, self.params, self.threads = law, params, threads
        self.nsub = substeps(law.dt_s, params.timestep_s)
        self.model = mjcf.build_model(params)
        mjlayout.check(self.model)
        self._ids = mjcf.ApparatusIds.from_model(self.model)
        self.observer = self._observer()
        self.kind = kind or laws.LAWS[laws.DEFAULT]
        self.built = self.kind.build(
            law, settings or self.kind.settings(),
            Offer(beam=self.beam_feedback,
                  observer=None if self.observer is None else self.observer.packed))
        self._loop = protocol.specialise(callback, self.kind)

    def _observer(self) -> Observer | None:
        """The beam observer of the law's beam feedback on this model, or None (none runs)."""
        feedback = self.law.beam
        if not self.beam_feedback or feedback.observer_intensity is None:
            return None
        arms = self.law.jacobian[feedback.row]
        return Observer.build(  # the pad (contact) forces turn the beam alone
            inertia_kg_m2=float(self.model.body("beam").inertia[1]),
            damping_n_m_s_per_rad=self.params.pivot_damping_n_m_s_per_rad,
            stiffness_n_m_per_rad=self.params.pivot_stiffness_n_m_per_rad, dt_s=self.law.dt_s,
            angle_sd_rad=feedback.angle_sd_rad, rate_sd_rad_s=feedback.rate_sd_rad_s,
            intensity=feedback.observer_intensity,
            feedback_gain=float(self.law.tasks[feedback.row].feedback[0]), arms_m=arms,
            stops_rad=self.params.pivot_range_rad)

    @classmethod
    def from_config(cls, config: Config, *, threads: int = 0) -> ApparatusPlant:
        """The plant of `config`'s law and apparatus section (`check`ed first)."""
        check(config)
        kind, settings = law_of(config)
        return cls(law_params(config), config.apparatus, threads=threads, kind=kind,
                   settings=settings)

    @property
    def beam_feedback(self) -> bool:
        """Whether the agents see the beam (a law with beam feedback, on a free beam)."""
        return self.law.beam is not None and self.params.condition is Condition.MOVING

    def empty(self, ntrial: int, names: Collection[str] | None = None) -> dict[str, np.ndarray]:
        """The `base.COMMON` arrays, the apparatus's own (`simulate`), all uninitialised.

        `names`: only these (None: all).
        """
        nstep, n = self.law.nstep, self.law.nagent
        shapes = {name: arr.shape[1:] for name, arr in base.common_arrays(0, nstep, n).items()}
        shapes.update(contact_force=(nstep, n), actuator_force=(nstep, n), beam_angle=(nstep,),
                      qpos=(nstep, self.model.nq))
        for name, arr in base.law_arrays(self.built.signals, 0, nstep, n).items():
            shapes.setdefault(name, arr.shape[1:])
        return base.chosen(shapes, ntrial, names)

    def simulate(self, shares: np.ndarray, noise: Noise, *,  # noqa: PLR0913
                 progress: Callable[[int], None] | None = None,
                 out: dict[str, np.ndarray] | None = None,
                 names: Collection[str] | None = None) -> base.Chunk:
        """Simulate a chunk of trials (`base.PlantProtocol.simulate`).

        The controller runs inside the physics (`ipms_mj._native.callback`);
        each `Batch.step` call advances a block of `BLOCK_STEPS` control
        periods. The chunk's arrays are the common ones, then the apparatus's own:
        contact_force (ntrial, nstep, 4) the pad forces, noise-free, with the
        preload, N (``force`` is the same tared: minus its value at t = 0);
        actuator_force (ntrial, nstep, 4) the force command applied over
        [t_k-1, t_k), N (``rate`` is its rate, N/s); beam_angle (ntrial,
        nstep) at t_k, rad (positive: B's end down); qpos (ntrial, nstep, nq)
        joint positions (beam hinge rad, fingers m); with beam feedback,
        moment_target (ntrial, nstep) the moment's target from the measured
        beam, N m.
        """
        law, model, ids, params = self.law, self.model, self._ids, self.params
        ntrial, nstep = shares.shape[0], law.nstep
        batch = mujoco.batch.Batch(model, nsim=ntrial, nthread=self.threads)
        ctrl_in, sensors, qpos = batch.bind("ctrl"), batch.bind("sensordata"), batch.bind("qpos")
        batch.reset(keyframe=model.key("home").id)
        qpos[:, ids.finger_qpos_adr] += params.preload_n / params.contact_stiffness_n_per_m
        ctrl_in[:, ids.actuator_id] = params.preload_n
        batch.forward()
        tare = sensors[:, ids.pad_force_adr].copy()
        arrays = base.outputs(self.empty, ntrial, out, names)
        ctx = self._context(shares, tare, sensors, noise, arrays)
        callback.claim(batch, ctx.address)
        warned = _Warnings(ntrial)
        with self._loop.installed(), noise.lent() as generators:
            ctx.set(noisy=int(generators is not None))
            unused = np.zeros((ntrial, ziggurat.NADDRESSES), dtype=np.int64)
            beam_generators = noise.beam_addresses
            if self.beam_feedback and generators is not None and beam_generators is None:
                raise ValueError("beam feedback needs the trials' beam noise (Noise(beam=...))")
            ctx.point(generators=unused if generators is None else generators,
                      beam_generators=unused if beam_generators is None else beam_generators)
            for start in range(0, nstep, BLOCK_STEPS):
                stop = min(start + BLOCK_STEPS, nstep)
                ctx.set(block_start=start, block_len=stop - start, first_k=start)
                periods = stop - start - (stop == nstep)  # the last sample needs no physics after
                if periods:
                    batch.step(nstep=self.nsub * periods)
                if stop == nstep:
                    ctx.set(first_k=nstep - 1)
                    batch.forward()  # runs the callback at the last sample
                warned.check(start, stop, ctx.array("next_k"), batch.warning)
                if progress is not None:
                    progress(stop - start)
        # a failed trial's samples from its failure on were not written: the runner sets them NaN
        failed_at, messages = _failures(ctx, warned, law.dt_s)
        return base.Chunk(arrays, failed_at, messages)

    def _context(self, shares: np.ndarray, tare: np.ndarray, sensors: np.ndarray,
                 noise: Noise, arrays: dict[str, np.ndarray]) -> Context:
        """The callback's context of a chunk: sizes, the law, its state and where samples go."""
        law, model, ids, params, built = self.law, self.model, self._ids, self.params, self.built
        ntrial, n = tare.shape
        if sensors.shape != (ntrial, model.nsensordata) or not sensors.flags.c_contiguous:
            raise RuntimeError(f"Batch.bind('sensordata') is not a C-contiguous (nsim, "
                               f"nsensordata) array (shape {sensors.shape}, strides "
                               f"{sensors.strides})")
        records = base.law_records(built.signals, arrays, ntrial, law.nstep, n)
        widths = np.array([rec.shape[2] for rec in records], dtype=np.int64)
        ctx = Context()
        ctx.set(nstep=law.nstep, ntrial=ntrial, nagent=n,
                beam_feedback=int(self.beam_feedback), beam_dof=ids.beam_dof_adr,
                nq=model.nq, nu=model.nu,
                nsensordata=model.nsensordata, nsub=self.nsub,
                current_sensors=int(params.current_sensors), beam_adr=ids.beam_angle_adr,
                max_lost=int(min(np.ceil(params.max_contact_loss_s / law.dt_s), law.nstep)),
                dt_s=law.dt_s, timestep_s=params.timestep_s, preload_n=params.preload_n,
                contact_eps_n=CONTACT_EPS_N, nsig=len(records), nout=int(widths.sum()),
                nstate=built.nstate, nconst=built.const.size)
        inputs = {"scale": noise.scale, "beam_scale": noise.beam_scale,
                  "law_const": built.const, "law_state": built.initial(shares),
                  "law_out": np.zeros((ntrial, max(int(widths.sum()), 1))),
                  "law_records": np.array([rec.ctypes.data if rec.shape[0] else 0
                                           for rec in records], dtype=np.int64),
                  "law_widths": widths, "tare": tare, "beam_measured": np.zeros((ntrial, 2)),
                  "command": np.zeros((ntrial, 2, n)), "noise": np.zeros((ntrial, 3, n)),
                  "sensors": sensors, "pad_adr": ids.pad_force_adr, "act_id": ids.actuator_id,
                  "next_k": np.zeros(ntrial, dtype=np.int64),
                  "last_contact": np.full((ntrial, n), -1, dtype=np.int64),
                  "fail_step": np.full(ntrial, -1, dtype=np.int64),
                  "fail_cause": np.zeros(ntrial, dtype=np.int64),
                  "acceleration_stage": callback.acceleration_stage()}
        ctx.point(**{name: np.ascontiguousarray(arr, dtype=np.int64 if arr.dtype.kind in "iu"
                                                else np.float64)
                     for name, arr in inputs.items()})
        shapes = {name: arr.shape[2:] for name, arr in self.empty(0).items()}
        ctx.set(held=sum(1 << i for i, name in enumerate(callback.RECORDS) if name in arrays))
        ctx.point(**{name: arrays[name] if name in arrays  # written in place
                     else np.zeros((ntrial, *shapes[name]))  # scratch: one row a trial
                     for name in callback.RECORDS})
        ctx.keep(records)  # the law's records, by address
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


def _failures(ctx: Context, warned: _Warnings,
              dt_s: float) -> tuple[np.ndarray, tuple[str, ...]]:
    """Each trial's first failed step (or -1) and its message.

    The callback fails a trial at a sample with NaN or inf in its loop, or
    whose pad has read no force for too long; MuJoCo's warnings date theirs
    (`_Warnings`); the earlier counts.
    """
    step = ctx.array("fail_step").copy()
    cause = ctx.array("fail_cause")
    max_lost_s = ctx["max_lost"] * dt_s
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
    return step, tuple(messages)
