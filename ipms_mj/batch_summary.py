"""The summary.json of a batch: `ipms_mj.analysis.summarize` with a config's choices."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence

import numpy as np

from ipms_mj.analysis import AnalysisError, AnalysisSettings, summarize, summarize_chunks
from ipms_mj.config import AnalysisConfig, Config
from ipms_mj.trials import Trials
from ipms_mj.two_task_summary import two_task_extra

FAILED_KEY = "failed_trials_excluded"
"""Key of summary.json, beside the schema: ids of the failed trials left out."""

STEP_WINDOW_S = AnalysisSettings().step_window
"""Samples of the step-response fit, s (clipped to the record, so short trials work)."""


def summarize_with(t: np.ndarray, force: np.ndarray, settings: AnalysisConfig, *,
                   target_force_n: float, trial_ids: Sequence[int], agent_names: Sequence[str],
                   jacobian: np.ndarray | None = None) -> dict:
    """`analysis.summarize` with the choices of an ``analysis`` config section.

    Args:
      t: (nstep,) sample times, s.
      force: (ntrial, nstep, nagent) finger forces, N.
      settings: team output, windows (s), cut-off (Hz, 0: none) and outlier rule.
      target_force_n: per-finger target y_t, N.
      trial_ids: (ntrial,) trial labels.
      agent_names: (nagent,) finger names.
      jacobian: (k, nagent) task Jacobian; None for total force.

    Returns:
      The summary (schema keys and extras), JSON-ready.
    """
    return summarize(t, force, settings.settings(t), trial_ids=trial_ids,
                     target_force_n=target_force_n, jacobian=jacobian, agent_names=agent_names)


def summarize_chunks_with(t: np.ndarray, chunks: Iterable[tuple[Sequence[int], np.ndarray]],
                          settings: AnalysisConfig, *, target_force_n: float,
                          agent_names: Sequence[str],
                          jacobian: np.ndarray | None = None) -> dict:
    """`summarize_with` over (trial_ids, force (k, nstep, nagent) N) chunks, one at a time."""
    return summarize_chunks(t, chunks, settings.settings(t), target_force_n=target_force_n,
                            jacobian=jacobian, agent_names=agent_names)


def summarize_trial_chunks(t: np.ndarray,
                           chunks: Iterable[tuple[Sequence[int], np.ndarray, np.ndarray]],
                           config: Config, *, agent_names: Sequence[str],
                           jacobian: np.ndarray | None = None,
                           between_persons: bool = False) -> dict:
    """The ``summary.json`` dict of a batch read a chunk of trials at a time.

    One pass over `chunks`, one chunk in memory at a time
    (`ipms_mj.analysis.summarize_chunks`); the result does not depend on the
    chunking. Failed trials are left out, their ids under `FAILED_KEY`.

    Args:
      t: (nstep,) sample times, s.
      chunks: (trial_ids (k,), force (k, nstep, nagent) in N, failed (k,) bool)
        triples, in trial order.
      config: the batch's configuration (``analysis`` section and
        ``task.target_force_n``).
      agent_names: (nagent,) finger names.
      jacobian: (m, nagent) task Jacobian; None for total force.
      between_persons: add ``between_persons`` in any condition
        (`two_task_summary.two_task_extra`; MOVING adds it anyway).

    Returns:
      The `ipms_mj.analysis.summarize` dict (schema keys and extras) plus `FAILED_KEY`.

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
                                   extra=two_task_extra(config, agent_names,
                                                        between_persons=between_persons))
    except AnalysisError as err:
        if seen and len(failed_ids) == seen:
            raise AnalysisError(f"all {seen} trials failed") from err
        raise
    summary[FAILED_KEY] = failed_ids
    return summary


def summarize_trials(trials: Trials, config: Config, *, between_persons: bool = False) -> dict:
    """The ``summary.json`` dict of a batch, with the config's ``analysis`` choices.

    Failed trials are left out, their ids under `FAILED_KEY`.

    Args:
      trials: the batch, forces (ntrial, nstep, nagent) in N.
      config: its configuration (``analysis`` section and ``task.target_force_n``).
      between_persons: as `summarize_trial_chunks`.

    Returns:
      The `ipms_mj.analysis.summarize` dict (schema keys and extras) plus `FAILED_KEY`.

    Raises:
      AnalysisError: if the analyses cannot run, e.g. every trial failed.
    """
    return summarize_trial_chunks(trials.t, [(trials.trial_index, trials.force, trials.failed)],
                                  config, agent_names=trials.agent_names,
                                  between_persons=between_persons)
