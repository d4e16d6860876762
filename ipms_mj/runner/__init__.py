"""Batches of trials: per-trial shares and noise streams, chunk after chunk, one result.

Trial k of a run seeded S draws its shares and noise from its own stream
(`ipms_mj.plants.streams`), and every operation of the plants acts row by row, so
trial k is bit-identical whether it runs alone, in any chunk, or among 500.
The runner builds the plant from the Config (`PLANTS`), hands it chunk after
chunk of trials (`ipms_mj.plants.base.PlantProtocol`) and turns each chunk's
arrays into `Trials`: `iter_chunks` yields them one by one, `run` joins them.
"""

from __future__ import annotations

import enum
import operator
from collections.abc import Callable, Collection, Iterator, Sequence

import numpy as np

from controllers import shares as shares_mod
from ipms_mj.config import Config, law_params, process_cov
from ipms_mj.plants import apparatus, base, ideal
from ipms_mj.plants.streams import Noise, beam_generator, trial_generators
from ipms_mj.runner.task_signals import NAMES as TASK_SIGNALS
from ipms_mj.runner.task_signals import task_signals
from ipms_mj.trials import AGENT_SIGNALS, Trials


class Plant(enum.Enum):
    """Which plant closes the loop."""

    IDEAL = "ideal"
    APPARATUS = "apparatus"


Progress = Callable[[int], None]
"""A run's progress callback: called with the number of trial-steps just completed."""

PLANTS: dict[Plant, type[base.PlantProtocol]] = {Plant.IDEAL: ideal.IdealPlant,
                                                 Plant.APPARATUS: apparatus.ApparatusPlant}
"""The plant class of each choice (each built with its ``from_config``)."""


def trial_inputs(config: Config, seed: int, trial_ids: Sequence[int]) -> tuple[np.ndarray, Noise]:
    """Shares (ntrial, N) and noise source of the given trials of a run seeded `seed`."""
    n = config.nagent
    gens = [trial_generators(seed, k) for k in trial_ids]
    feasible = config.share_constraints()
    if config.shares.fixed:
        shares = shares_mod.fixed(config.shares.fixed, len(trial_ids), feasible)
    else:
        cov = np.array(config.shares.covariance)
        shares = np.stack([shares_mod.sample(g, cov, max_draws=config.shares.max_draws,
                                             feasible=feasible) for g, _ in gens])
    if not config.noise.enabled:
        return shares, Noise.zeros(len(trial_ids), n)
    beam = None
    if config.beam_feedback():
        beam = ([beam_generator(seed, k) for k in trial_ids],
                (config.task.beam_angle_noise_rad, config.task.beam_rate_noise_rad_s))
    return shares, Noise([g for _, g in gens], n, process_cov(config),
                         config.noise.measurement_var, beam=beam)


def run(
    config: Config,
    *,
    ntrial: int = 1,
    seed: int = 0,
    plant: Plant = Plant.IDEAL,
    first_trial: int = 0,
    chunk_size: int = 256,
    threads: int = 0,
    progress: Progress | None = None,
    signals: Collection[str] | None = None,
) -> Trials:
    """Simulate trials first_trial .. first_trial + ntrial - 1 of a run.

    Args:
      config: the configuration.
      ntrial: number of trials (>= 1).
      seed: the run's seed (>= 0).
      plant: which plant.
      first_trial: index of the first trial (its stream).
      chunk_size: trials simulated together (memory of a chunk vs. fewer
        Python steps); results do not depend on it.
      threads: MuJoCo batch threads for the apparatus (0: all cores);
        results do not depend on it.
      progress: called with the number of trial-steps just completed.
      signals: the `signal_shapes` names to compute and hold (None: all); the
        others are NaN without memory (a read-only broadcast).

    Returns:
      All trials, in order; failed ones are marked, with a message each. The
      plant fills the run's arrays chunk by chunk, in place.
    """
    simulator = _plant(config, ntrial=ntrial, seed=seed, plant=plant, chunk_size=chunk_size,
                       threads=threads)
    names = held(config, signals, simulator)
    whole = simulator.empty(ntrial, names)  # each chunk's plant writes its rows in place
    parts = [(ids, shares, chunk.failed_at, chunk.messages)
             for ids, shares, chunk in _simulated(
                 config, simulator, seed=seed, trials=range(first_trial, first_trial + ntrial),
                 chunk_size=chunk_size, progress=progress, whole=whole, names=names)]
    return _trials(config, np.concatenate([p[0] for p in parts]),
                   np.concatenate([p[1] for p in parts]),
                   base.Chunk(whole, np.concatenate([p[2] for p in parts]),
                              tuple(m for p in parts for m in p[3])), signals)


def iter_chunks(
    config: Config,
    *,
    ntrial: int = 1,
    seed: int = 0,
    plant: Plant = Plant.IDEAL,
    first_trial: int = 0,
    chunk_size: int = 256,
    threads: int = 0,
    progress: Progress | None = None,
    signals: Collection[str] | None = None,
) -> Iterator[Trials]:
    """The trials of `run`, one `Trials` per chunk of `chunk_size` trials, in order.

    Arguments as `run`'s. Each chunk's `Trials` owns its arrays (no view
    into a buffer of the whole run), so memory is bounded by one chunk;
    trial k's numbers are those of `run`, whatever the chunking.

    Returns:
      An iterator of the chunks' `Trials`, in order: trials first_trial +
      i * chunk_size onwards, at most `chunk_size` of them each. The arguments
      and the config are checked, and the plant built, before it is returned.

    Raises:
      ValueError: for a bad argument (names it and its range).
      ConfigError: if the config cannot run on the plant.
    """
    simulator = _plant(config, ntrial=ntrial, seed=seed, plant=plant, chunk_size=chunk_size,
                       threads=threads)
    chunks = _simulated(config, simulator, seed=seed,
                        trials=range(first_trial, first_trial + ntrial), chunk_size=chunk_size,
                        progress=progress, whole=None, names=held(config, signals, simulator))
    return (_trials(config, ids, shares, chunk, signals) for ids, shares, chunk in chunks)


def held(config: Config, signals: Collection[str] | None,
         simulator: base.PlantProtocol | None = None) -> set[str] | None:
    """The plant's arrays a run computes and holds to give `signals` (None: all).

    Raises:
      ValueError: naming a signal `simulator` (if given) does not return.
    """
    if signals is None:
        return None
    names = set(signals)
    if simulator is not None:
        known = _shapes(config, simulator)
        unknown = sorted(names - set(known))
        if unknown:
            raise ValueError(f"signals: must be among {', '.join(known)}, got {unknown}")
    if "u_par" in names:  # u_task = J^+ a_r: a_task 1 for one task variable, else u - u_perp
        names |= {"a_task"} if len(config.task_jacobian()) == 1 else {"u", "u_perp"}
    if names & set(TASK_SIGNALS):
        names.add("force")
    return names


def signal_shapes(config: Config, plant: Plant) -> dict[str, tuple[int, ...]]:
    """Each per-trial time series of a run's `Trials` (signals, then extra): its shape.

    The shape after (trial, time), declared by the plant and its law: nothing is simulated.

    Raises:
      ConfigError: if the config cannot run on the plant.
    """
    return _shapes(config, PLANTS[plant].from_config(config, threads=1))


def _shapes(config: Config, simulator: base.PlantProtocol) -> dict[str, tuple[int, ...]]:
    """`signal_shapes` of a built plant."""
    arrays = simulator.empty(0)
    n = config.nagent
    shapes = {name: (n,) for name in AGENT_SIGNALS}
    shapes.update({name: arr.shape[2:] for name, arr in arrays.items() if name not in base.COMMON})
    shapes["estimate_rate"] = (n,)
    shapes["task"] = (len(config.task_jacobian()),)
    if n == len(config.apparatus.pad_positions_m):
        shapes["moment"] = ()
    return shapes


def _plant(config: Config, *, ntrial: int, seed: int, plant: Plant, chunk_size: int,
           threads: int) -> base.PlantProtocol:
    """The plant of a run, after checking the run's arguments."""
    _check_args(ntrial=ntrial, seed=seed, chunk_size=chunk_size, threads=threads)
    return PLANTS[plant].from_config(config, threads=threads)


def _simulated(config: Config, simulator: base.PlantProtocol, *, seed: int, trials: range,  # noqa: PLR0913
               chunk_size: int, progress: Progress | None,
               whole: dict[str, np.ndarray] | None, names: set[str] | None,
               ) -> Iterator[tuple[np.ndarray, np.ndarray, base.Chunk]]:
    """(trial ids, shares (ntrial, N), chunk) of `trials`, `chunk_size` at a time.

    A failed trial's samples from its failure on are set to NaN. With `whole`
    (`empty` of all `trials`), each chunk's arrays are its rows of `whole`;
    without, each chunk owns its own.
    """
    for start in range(trials.start, trials.stop, chunk_size):
        ids = np.arange(start, min(start + chunk_size, trials.stop))
        shares, noise = trial_inputs(config, seed, ids.tolist())
        step_progress = None if progress is None else (lambda k, c=len(ids): progress(k * c))
        rows = slice(start - trials.start, ids[-1] + 1 - trials.start)
        out = None if whole is None else {name: arr[rows] for name, arr in whole.items()}
        chunk = simulator.simulate(shares, noise, progress=step_progress, out=out, names=names)
        for row in np.flatnonzero(chunk.failed_at >= 0):  # a failed trial's later samples: NaN
            for arr in chunk.arrays.values():
                arr[row, int(chunk.failed_at[row]):] = np.nan
        yield ids, shares, chunk


def _trials(config: Config, ids: np.ndarray, shares: np.ndarray, chunk: base.Chunk,  # noqa: PLR0913
            wanted: Collection[str] | None = None) -> Trials:
    """The `Trials` of a chunk's arrays (signals and extras share the chunk's memory).

    With `wanted`, a signal not among them is NaN (a broadcast, no memory),
    and an extra not among them is left out.
    """
    arrays, law = chunk.arrays, law_params(config)
    ntrial, nstep = len(ids), config.trial.nstep
    absent = np.broadcast_to(np.float64(np.nan), (ntrial, nstep, config.nagent))
    signals = {name: arrays.get(name, absent)
               for name in ("force", "rate", "measured", "estimate", "u")}
    if wanted is not None and "u_par" not in wanted:
        signals["u_par"] = absent
    else:
        signals["u_par"] = (np.broadcast_to(arrays["a_task"][:, :, None],
                                            (ntrial, nstep, config.nagent)) if law.ntask == 1
                            else arrays["u"] - arrays["u_perp"])  # u_task = J^+ a_r
    signals["u_perp"] = arrays.get("u_perp", absent)
    extra = {name: arr for name, arr in arrays.items() if name not in base.COMMON
             and (wanted is None or name in wanted)}
    if "estimate_rate" in arrays and (wanted is None or "estimate_rate" in wanted):
        extra["estimate_rate"] = arrays["estimate_rate"]
    if wanted is None or set(wanted) & set(TASK_SIGNALS):
        extra.update({name: arr for name, arr in task_signals(config, arrays["force"]).items()
                      if wanted is None or name in wanted})
    failed = chunk.failed_at >= 0
    return Trials(
        t=np.arange(nstep) * config.trial.dt_s,
        signals=signals,
        shares=shares,
        desired=law.task.desired[:, 0].copy(),
        desired_rate=law.task.desired[:, 1].copy(),
        target_force_n=config.task.target_force_n,
        agent_names=config.agents.names,
        trial_index=ids,
        failed=failed,
        failures={int(ids[r]): f"trial {int(ids[r])}: {chunk.messages[r]}"
                  for r in np.flatnonzero(failed)},
        extra=extra,
    )


def at_least(value: int | str, low: int) -> int:
    """`value` (an integer, or its decimal text) as an int, if it is >= `low`.

    The one integer check of a run's arguments, here and on the command line
    (`ipms_mj.cli.common.positive_int`).

    Raises:
      ValueError: ``must be an integer >= LOW, got VALUE``.
    """
    try:
        number = int(value) if isinstance(value, str) else operator.index(value)
    except (TypeError, ValueError):
        raise ValueError(f"must be an integer >= {low}, got {value!r}") from None
    if number < low:
        raise ValueError(f"must be an integer >= {low}, got {number}")
    return number


def _check_args(*, ntrial: int, seed: int, chunk_size: int, threads: int) -> None:
    for name, value, low in (("ntrial", ntrial, 1), ("seed", seed, 0),
                             ("chunk_size", chunk_size, 1), ("threads", threads, 0)):
        try:
            at_least(value, low)
        except ValueError as err:
            raise ValueError(f"{name}: {err}") from None
