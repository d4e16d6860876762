"""One reader for a run's trials: ``trials.npz``, ``trials.zarr`` or the run directory."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np

from ipms_mj import analysis
from ipms_mj import trials as trials_mod
from ipms_mj.analysis.csvdata import check_fingers
from ipms_mj.analysis.dataio import ForceData, check_no_columns
from ipms_mj.store.zarrstore import TrialStore
from ipms_mj.trials import Trials

ZARR_NAME, NPZ_NAME = "trials.zarr", "trials.npz"
"""File names of a run's trials in its directory (`batch` writes the first by default)."""


def _zarr_path(path: Path) -> Path | None:
    """The store `path` names (itself, or ``path/trials.zarr``), or None for another file."""
    if (path / "zarr.json").is_file():
        return path
    if (path / ZARR_NAME / "zarr.json").is_file():
        return path / ZARR_NAME
    return None


def open_store(path: str | os.PathLike[str]) -> TrialStore:
    """The ``trials.zarr`` at `path` (the store or its run directory), to stream its chunks.

    ``open_store(DIR).iter_chunks("force")`` yields (trial_ids, force (k, nstep,
    nagent)) per chunk, failed trials left out: the input of a streaming summary.

    Raises:
      ValueError: naming `path` if there is no complete store there.
    """
    found = _zarr_path(Path(path))
    if found is None:
        raise ValueError(f"{path}: no trials.zarr there")
    return TrialStore.open(found)


def load_trials(path: str | os.PathLike[str]) -> Trials:
    """A run's trials, whole in memory, from ``trials.npz``, ``trials.zarr`` or their directory.

    A directory with both reads ``trials.zarr``. For runs larger than memory
    stream the store's chunks with `open_store` instead.

    Raises:
      ValueError: naming the file, if it is neither, lacks a signal
        `Trials` needs (a store made with ``--signals``) or is not finished.
    """
    path = Path(path)
    found = _zarr_path(path)
    if found is not None:
        return TrialStore.open(found).to_trials()
    if path.is_dir():
        path = path / NPZ_NAME
    if not path.is_file():
        raise ValueError(f"{path}: no such file (expected {NPZ_NAME}, {ZARR_NAME} or their "
                         "directory)")
    return trials_mod.load(path)


@dataclasses.dataclass(frozen=True)
class StoredForces:
    """A ``trials.zarr``'s forces, read a chunk at a time.

    `analysis.ForceData`'s fields but the array, and its `chunks`.

    Attributes:
      t: (nstep,) sample times, s.
      agent_names: the fingers analysed, in order.
      trial_ids: the trials that did not fail in simulation, in order.
      target_force_n: per-finger target y_t, N.
      source: the store and signal, for messages.
      excluded: why trials were left out (a failed simulation).
      trial_labels: always None (a store's trials are numbered).
      time_column, trial_column: always None (not a CSV).
      store: the store.
      signal: the stored signal analysed.
      columns: the finger columns of `agent_names` in the store.
    """

    t: np.ndarray
    agent_names: tuple[str, ...]
    trial_ids: tuple[int, ...]
    target_force_n: float
    source: str
    excluded: tuple[str, ...]
    store: TrialStore
    signal: str
    columns: tuple[int, ...]
    trial_labels: None = None
    time_column: None = None
    trial_column: None = None

    def chunks(self) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """(trial_ids (k,), force (k, nstep, nagent) N) per chunk, failed trials left out."""
        for ids, values in self.store.iter_chunks(self.signal):
            yield ids, np.ascontiguousarray(values[:, :, list(self.columns)])

    @property
    def force(self) -> np.ndarray:
        """(ntrial, nstep, nagent) every kept trial's force at once, N (memory: all of them)."""
        return np.concatenate([values for _, values in self.chunks()])


def load_forces(path: str | os.PathLike[str], *, signal: str = "force",
                fingers: Sequence[str] | None = None, nagent: int | None = None,
                time_column: str | None = None,
                trial_column: str | None = None) -> ForceData | StoredForces:
    """`analysis.load_forces`, and a ``trials.zarr`` (or its run directory) besides.

    A store is not read here: its `StoredForces.chunks` stream it, so that
    ``analyze`` holds one chunk at a time. It holds its run's agents: `nagent`
    does not apply, and `time_column` and `trial_column` are refused.

    Raises:
      AnalysisError: naming the file, as `analysis.load_forces` does.
    """
    found = _zarr_path(Path(path))
    if found is None:
        if Path(path).is_dir() and (Path(path) / NPZ_NAME).is_file():  # batch --format npz
            path = Path(path) / NPZ_NAME
        return analysis.load_forces(path, signal=signal, fingers=fingers, nagent=nagent,
                                    time_column=time_column, trial_column=trial_column)
    check_no_columns(found, time_column=time_column, trial_column=trial_column)
    try:
        store = TrialStore.open(found)
        store.check_readable(signal)
    except ValueError as err:
        raise analysis.AnalysisError(str(err)) from None
    failures = store.failures()
    failed = store.read("failed")
    if failed.all():
        raise analysis.AnalysisError(f"{found}: every trial failed in simulation")
    names = tuple(str(n) for n in store.read("agent_names"))
    chosen = names if fingers is None else tuple(fingers)
    if fingers is not None:
        check_fingers(found, fingers, names)
    return StoredForces(t=store.read("t"), agent_names=chosen,
                        trial_ids=tuple(int(i) for i in store.read("trial_index")[~failed]),
                        target_force_n=float(store.attrs["target_force_n"]),
                        source=f"{found} [{signal}]",
                        excluded=tuple(f"trial {k} failed in simulation: left out"
                                       for k in sorted(failures)),
                        store=store, signal=signal,
                        columns=tuple(names.index(n) for n in chosen))
