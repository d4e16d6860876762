"""Batches of trials: per-trial shares and noise streams, chunks, one result.

Trial k of a run seeded S draws its shares and noise from its own stream
(`ipms_mj.streams`), and every operation of the plants acts row by row, so
trial k is bit-identical whether it runs alone, in any chunk, or among 500.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Sequence

import numpy as np

from controllers.law import Record
from ipms_mj import shares as shares_mod
from ipms_mj.config import Config
from ipms_mj.laws import law_params, process_cov
from ipms_mj.plants import apparatus, ideal
from ipms_mj.streams import Noise, trial_generators
from ipms_mj.trials import Trials


class Plant(enum.Enum):
    """Which plant closes the loop."""

    IDEAL = "ideal"
    APPARATUS = "apparatus"


def trial_inputs(config: Config, seed: int, trial_ids: Sequence[int]) -> tuple[np.ndarray, Noise]:
    """Shares (ntrial, N) and noise source of the given trials of a run seeded `seed`."""
    n = config.nagent
    gens = [trial_generators(seed, k) for k in trial_ids]
    if config.shares.fixed:
        shares = shares_mod.fixed(config.shares.fixed, len(trial_ids))
    else:
        cov = np.array(config.shares.covariance)
        shares = np.stack([shares_mod.sample(g, cov, max_draws=config.shares.max_draws)
                           for g, _ in gens])
    if not config.noise.enabled:
        return shares, Noise.zeros(len(trial_ids), n)
    return shares, Noise([g for _, g in gens], n, process_cov(config),
                         config.noise.measurement_var)


def run(
    config: Config,
    *,
    ntrial: int = 1,
    seed: int = 0,
    plant: Plant = Plant.IDEAL,
    first_trial: int = 0,
    chunk_size: int = 256,
    threads: int = 0,
    progress: Callable[[int], None] | None = None,
) -> Trials:
    """Simulate trials first_trial .. first_trial + ntrial - 1 of a run.

    Args:
      config: the configuration.
      ntrial: number of trials (>= 1).
      seed: the run's seed (>= 0).
      plant: which plant.
      first_trial: index of the first trial (its stream).
      chunk_size: trials simulated together (memory of the buffers vs. fewer
        Python steps); results do not depend on it.
      threads: MuJoCo batch threads for the apparatus (0: all cores);
        results do not depend on it.
      progress: called with the number of trial-steps just completed.

    Returns:
      All trials, in order; failed ones are marked, with a message each.
    """
    _check_args(ntrial=ntrial, seed=seed, chunk_size=chunk_size, threads=threads)
    model = None
    if plant is Plant.APPARATUS:
        apparatus.check(config)
        model = apparatus.build(config.apparatus)
    law = law_params(config)
    nstep, n = config.trial.nstep, config.nagent
    ids = np.arange(first_trial, first_trial + ntrial)
    by_trial = model is not None  # the apparatus runs trial by trial: its records are trial-major
    measured = np.empty((ntrial, nstep, n)).transpose(1, 0, 2) if by_trial else np.empty(
        (nstep, ntrial, n))
    rec = Record.empty(nstep, ntrial, n, trial_major=by_trial)
    plant_rec = (np.empty((nstep, 2, ntrial, n)) if model is None
                 else apparatus.ApparatusRecord.empty(nstep, ntrial, model.nq))
    shares = np.empty((ntrial, n))
    failed_at = np.empty(ntrial, dtype=int)
    messages = [""] * ntrial
    for start in range(0, ntrial, chunk_size):
        rows = slice(start, min(start + chunk_size, ntrial))
        shares[rows], noise = trial_inputs(config, seed, ids[rows].tolist())
        count = rows.stop - rows.start
        step_progress = None if progress is None else (lambda k, c=count: progress(k * c))
        if model is None:
            failed_at[rows] = ideal.simulate(
                law, shares[rows], noise, state_out=plant_rec[:, :, rows],
                measured_out=measured[:, rows], rec=rec.rows(rows), progress=step_progress)
            messages[rows] = [f"state became NaN or inf at step {k} (t = {k * law.dt_s:.6g} s)"
                              for k in failed_at[rows]]
        else:
            failed_at[rows], messages[rows] = apparatus.simulate(
                law, config, model, shares[rows], noise, measured_out=measured[:, rows],
                rec=rec.rows(rows), app=plant_rec.rows(rows), threads=threads,
                progress=step_progress)
    signals, extra = _signals(plant_rec, measured, rec)
    for row in np.flatnonzero(failed_at >= 0):  # a failed trial's later samples are NaN
        after = slice(int(failed_at[row]), None)
        rec.a_task[after, row] = np.nan
        for arr in (*signals.values(), *extra.values()):
            if arr.flags.writeable:
                arr[row, after] = np.nan
    return Trials(
        t=np.arange(nstep) * config.trial.dt_s,
        signals=signals,
        shares=shares,
        desired=law.task.desired[:, 0].copy(),
        desired_rate=law.task.desired[:, 1].copy(),
        target_force_n=config.task.target_force_n,
        agent_names=config.agents.names,
        trial_index=ids,
        failed=failed_at >= 0,
        failures={int(ids[r]): f"trial {int(ids[r])}: {messages[r]}"
                  for r in np.flatnonzero(failed_at >= 0)},
        extra=extra,
    )


def _check_args(*, ntrial: int, seed: int, chunk_size: int, threads: int) -> None:
    for name, value, low in (("ntrial", ntrial, 1), ("seed", seed, 0),
                             ("chunk_size", chunk_size, 1), ("threads", threads, 0)):
        if value < low:
            raise ValueError(f"{name}: must be an integer >= {low}, got {value}")


def _signals(
    plant_rec: np.ndarray | apparatus.ApparatusRecord, measured: np.ndarray, rec: Record
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The time-major records as trial-major (ntrial, nstep, ...) views: signals and extras."""
    trial_major = (1, 0, 2)
    if isinstance(plant_rec, np.ndarray):  # the ideal plant's [force, rate]
        force, rate = plant_rec[:, 0].transpose(trial_major), plant_rec[:, 1].transpose(trial_major)
        extra = {}
    else:
        contact = plant_rec.contact_force.transpose(trial_major)
        force = plant_rec.force.transpose(trial_major)  # tared, as the agents' sensors read it
        rate = plant_rec.command[:, 1].transpose(trial_major)
        extra = {"contact_force": contact,
                 "actuator_force": plant_rec.command[:, 0].transpose(trial_major),
                 "beam_angle": plant_rec.beam_angle.T,
                 "qpos": plant_rec.qpos.transpose(trial_major)}
    nstep, ntrial, n = measured.shape
    signals = {
        "force": force,
        "rate": rate,
        "measured": measured.transpose(trial_major),
        "estimate": rec.estimate[:, 0].transpose(trial_major),
        "u": rec.u.transpose(trial_major),
        "u_par": np.broadcast_to(rec.a_task.T[:, :, None], (ntrial, nstep, n)),
        "u_perp": rec.u_perp.transpose(trial_major),
    }
    extra["estimate_rate"] = rec.estimate[:, 1].transpose(trial_major)
    return signals, extra
