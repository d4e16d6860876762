"""The summary.json of a batch: `summarize_chunks` with a config's choices, failed trials out.

A batch's trials (in memory, `ipms_mj.trials.Trials`, or read a chunk at a
time from a store) are summarised with the ``[analysis]`` section of its
configuration and ``task.target_force_n``; the trials that failed in the
simulation are left out and listed under `FAILED_KEY`.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import Protocol

import numpy as np

from ipms_mj.analysis.errors import AnalysisError
from ipms_mj.analysis.settings import AnalysisConfig
from ipms_mj.analysis.summary import summarize_chunks
from ipms_mj.analysis.two_task import two_task_extra
from ipms_mj.trials import Trials

FAILED_KEY = "failed_trials_excluded"
"""Key of summary.json, beside the schema: ids of the failed trials left out."""


class _Task(Protocol):
    @property
    def target_force_n(self) -> float: ...


class _Apparatus(Protocol):
    @property
    def pad_positions_m(self) -> Sequence[float]: ...


class BatchConfig(Protocol):
    """What a batch's summary reads of its configuration (an `ipms_mj.config.Config`)."""

    @property
    def analysis(self) -> AnalysisConfig:
        """The ``[analysis]`` section."""
        ...

    @property
    def task(self) -> _Task:
        """The ``[task]`` section: ``target_force_n``, the per-finger target, N."""
        ...

    @property
    def apparatus(self) -> _Apparatus:
        """The ``[apparatus]`` section: ``pad_positions_m``, the pads' lever arms, m."""
        ...

    def moment_is_a_task(self) -> bool:
        """Whether the moment about the fulcrum is a task of the run."""
        ...


def summarize_trial_chunks(t: np.ndarray,
                           chunks: Iterable[tuple[Sequence[int], np.ndarray, np.ndarray]],
                           config: BatchConfig, *, agent_names: Sequence[str],
                           jacobian: np.ndarray | None = None,
                           between_persons: bool = False) -> dict:
    """The ``summary.json`` dict of a batch read a chunk of trials at a time.

    One pass over `chunks`, one chunk in memory at a time (`summarize_chunks`);
    the result does not depend on the chunking. Failed trials are left out,
    their ids under `FAILED_KEY`.

    Args:
      t: (nstep,) sample times, s.
      chunks: (trial_ids (k,), force (k, nstep, nagent) in N, failed (k,) bool)
        triples, in trial order.
      config: the batch's configuration (``analysis`` section and
        ``task.target_force_n``).
      agent_names: (nagent,) finger names.
      jacobian: (m, nagent) task Jacobian; None for total force.
      between_persons: add ``between_persons`` in any condition
        (`two_task.two_task_extra`; MOVING adds it anyway).

    Returns:
      The `summarize` dict (schema keys and extras) plus `FAILED_KEY`.

    Raises:
      AnalysisError: if the analyses cannot run, e.g. every trial failed.
    """
    failed_ids: list[int] = []
    seen = 0

    def kept() -> Iterator[tuple[np.ndarray, np.ndarray]]:
        nonlocal seen
        for trial_ids, force, failed_in in chunks:
            ids, failed = np.asarray(trial_ids), np.asarray(failed_in, dtype=bool)
            seen += len(ids)
            failed_ids.extend(int(k) for k in ids[failed])
            if failed.all():
                continue
            yield (ids, force) if not failed.any() else (ids[~failed], force[~failed])

    try:
        summary = summarize_chunks(t, kept(), config.analysis.settings(t),
                                   target_force_n=config.task.target_force_n,
                                   jacobian=jacobian, agent_names=agent_names,
                                   extra=two_task_extra(
                                       config.apparatus.pad_positions_m, agent_names,
                                       moment_is_a_task=config.moment_is_a_task(),
                                       between_persons=between_persons))
    except AnalysisError as err:
        if seen and len(failed_ids) == seen:
            raise AnalysisError(f"all {seen} trials failed") from err
        raise
    summary[FAILED_KEY] = failed_ids
    return summary


def summarize_trials(trials: Trials, config: BatchConfig, *,
                     between_persons: bool = False) -> dict:
    """The ``summary.json`` dict of a batch, with the config's ``analysis`` choices.

    Failed trials are left out, their ids under `FAILED_KEY`.

    Args:
      trials: the batch, forces (ntrial, nstep, nagent) in N.
      config: its configuration (``analysis`` section and ``task.target_force_n``).
      between_persons: as `summarize_trial_chunks`.

    Returns:
      The `summarize` dict (schema keys and extras) plus `FAILED_KEY`.

    Raises:
      AnalysisError: if the analyses cannot run, e.g. every trial failed.
    """
    return summarize_trial_chunks(trials.t, [(trials.trial_index, trials.force, trials.failed)],
                                  config, agent_names=trials.agent_names,
                                  between_persons=between_persons)
