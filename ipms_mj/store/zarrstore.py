"""``trials.zarr``: a run's trials in a chunked, compressed Zarr v3 store, chunk by chunk.

Layout (docs/scaling.md): one array per stored signal, dims (trial, time,
finger) (``beam_angle``: (trial, time); ``qpos``: (trial, time,
qpos_component); ``task``: (trial, time, task_variable)), the trial axis
chunked by the run's chunk size and the other axes whole; the per-trial
``shares``, ``trial_index``, ``failed`` and ``failure`` (the message of a
failed trial, "" otherwise) chunked alike; ``t``, ``desired``,
``desired_rate`` (time), ``agent_names`` (finger) and the coordinates
``time`` (s), ``finger`` and ``trial`` written at creation; and ``done``
(chunk), one Zarr chunk per run chunk: True once all of that run chunk's
arrays are written. Every array carries CF ``units`` and ``long_name`` (`cf`).
A run chunk is written as whole Zarr chunks (no read-modify-write), so writing
it again is harmless and two workers never touch the same file. The group's
attributes hold what the run was (config, seed, plant, trials, chunk size,
signals, dtype) so a resume can refuse another run. A completed run's metadata
is consolidated (`TrialStore.consolidate`), so xarray opens it without a warning.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from ipms_mj.config import Config, law_params
from ipms_mj.runner import Plant
from ipms_mj.store import cf
from ipms_mj.store.layout import PER_TRIAL_META, SignalSpec
from ipms_mj.trials import AGENT_SIGNALS, Trials

FORMAT = "ipms-mj trials.zarr v1"
"""The group attribute ``format`` of a store this module wrote."""

_COMPRESSOR = zarr.codecs.BloscCodec(cname="zstd", clevel=1, shuffle="bitshuffle")
"""Blosc zstd level 1 with bit shuffle: the sign and exponent bits of floats of one scale.

On 16 ideal trials x 23 s (all signals, float64) this machine measured, as
(compression ratio, MB/s written): zstd 1 bitshuffle (1.31, 71), zstd 3
byte shuffle (1.26, 30), lz4 5 byte shuffle (1.19, 115), Zarr's default
zstd (1.17, 65). The noise-driven signals hold little to compress.
"""


class StoreMismatch(ValueError):
    """A store that is not the run asked for (another config, seed, signals, ...)."""


class TrialStore:
    """A ``trials.zarr`` opened for writing chunks or reading them back."""

    def __init__(self, path: str | os.PathLike[str], group: zarr.Group):
        """Wrap an open group; use `create` or `open`."""
        self.path = Path(path)
        self.group = group
        self.attrs: dict[str, Any] = dict(group.attrs)
        self.run: dict[str, Any] = self.attrs["run"]

    # --- creation and opening ---------------------------------------------------------------

    @classmethod
    def create(cls, path: str | os.PathLike[str], *, config: Config, seed: int, plant: Plant,
               ntrial: int, chunk_size: int, specs: dict[str, SignalSpec],
               signals: Sequence[str], dtype: str, run_id: str | None = None) -> TrialStore:
        """A new empty store at `path` (an existing one there is replaced).

        Args:
          path: the ``trials.zarr`` directory.
          config: the run's configuration.
          seed: its seed.
          plant: its plant.
          ntrial: trials 0 .. ntrial - 1.
          chunk_size: trials per chunk (the trial axis's Zarr chunk).
          specs: the plant's per-trial time series (`layout.plant_signals`).
          signals: the names of `specs` to store.
          dtype: "float64" or "float32", of the stored signals.
          run_id: the run's id, kept in the attributes (a resumed run keeps it).
        """
        nstep, nagent = config.trial.nstep, config.nagent
        group = zarr.open_group(path, mode="w", zarr_format=3)
        chunk = min(chunk_size, ntrial)

        def array(name: str, shape: tuple[int, ...], chunks: tuple[int, ...], dtype: Any,
                  dims: tuple[str, ...]) -> zarr.Array:
            return group.create_array(
                name, shape=shape, chunks=chunks, dtype=dtype, dimension_names=dims,
                compressors=_COMPRESSOR if dtype is not str else "auto",
                fill_value="" if dtype is str else None, attributes=cf.attrs(name, config))

        for name in signals:
            spec = specs[name]
            array(name, (ntrial, nstep, *spec.tail), (chunk, nstep, *spec.tail), dtype,
                  spec.dims)
        for name, tail, kind in (("shares", (nagent,), "float64"), ("trial_index", (), "int64"),
                                 ("failed", (), "bool"), ("failure", (), str)):
            array(name, (ntrial, *tail), (chunk, *tail), kind, ("trial", "finger")[:1 + len(tail)])
        array("done", (-(-ntrial // chunk_size),), (1,), "bool", ("chunk",))
        desired = law_params(config).task.desired
        whole = {"t": np.arange(nstep) * config.trial.dt_s, "desired": desired[:, 0],
                 "desired_rate": desired[:, 1],
                 "time": np.arange(nstep) / config.trial.control_rate_hz,
                 "trial": np.arange(ntrial, dtype=np.int64)}
        for name, values in whole.items():
            dim = "trial" if name == "trial" else "time"
            array(name, values.shape, values.shape, values.dtype, (dim,))[:] = values
        for name in ("agent_names", "finger"):
            array(name, (nagent,), (nagent,), str, ("finger",))[:] = np.array(
                config.agents.names, dtype=object)
        # Written last: a store killed while being created has no "run" and is not resumed.
        group.attrs.update({"format": FORMAT, "target_force_n": config.task.target_force_n,
                            "run_id": run_id,
                            "run": run_attrs(config, seed=seed, plant=plant, ntrial=ntrial,
                                             chunk_size=chunk_size, signals=signals,
                                             dtype=dtype)})
        return cls(path, group)

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> TrialStore:
        """An existing store.

        Raises:
          ValueError: naming `path` if it is not a complete ``trials.zarr`` of ipms-mj.
        """
        try:
            group = zarr.open_group(path, mode="r+" if os.access(path, os.W_OK) else "r",
                                    zarr_format=3)
        except (FileNotFoundError, zarr.errors.GroupNotFoundError, ValueError) as err:
            raise ValueError(f"{path}: not a Zarr v3 store ({err})") from None
        if group.attrs.get("format") != FORMAT or "run" not in group.attrs:
            raise ValueError(f"{path}: not a complete ipms-mj trials.zarr (format "
                             f"{group.attrs.get('format')!r}; a store whose creation was "
                             "interrupted: run again without --resume)")
        return cls(path, group)

    def check_same_run(self, expected: dict[str, Any]) -> None:
        """Refuse to resume another run.

        Raises:
          StoreMismatch: naming the first field that differs (config keys dotted).
        """
        expected = json.loads(json.dumps(expected))  # as stored: tuples become lists
        for key, value in _flat(expected).items():
            have = _flat(self.run).get(key)
            if have != value:
                raise StoreMismatch(f"--resume: {self.path} holds another run: {key} is "
                                    f"{have!r} there, {value!r} here")

    # --- chunks -----------------------------------------------------------------------------

    @property
    def ntrial(self) -> int:
        """Number of trials of the run."""
        return int(self.run["ntrial"])

    @property
    def nchunk(self) -> int:
        """Number of chunks of the run."""
        return int(self.group["done"].shape[0])

    @property
    def signals(self) -> tuple[str, ...]:
        """Names of the stored signals."""
        return tuple(self.run["signals"])

    def bounds(self, index: int) -> tuple[int, int]:
        """Trial ids [a, b) of chunk `index`."""
        size = int(self.run["chunk_size"])
        return index * size, min((index + 1) * size, self.ntrial)

    def done(self) -> np.ndarray:
        """(nchunk,) True where a chunk is completely written."""
        return np.asarray(self.group["done"][:], dtype=bool)

    def write_chunk(self, index: int, trials: Trials) -> None:
        """Write chunk `index` (its `Trials`), then mark it done.

        Raises:
          ValueError: if `trials` are not exactly that chunk's trials.
          OSError: from the file system (e.g. ENOSPC): the chunk stays unmarked.
        """
        a, b = self.bounds(index)
        if not np.array_equal(trials.trial_index, np.arange(a, b)):
            raise ValueError(f"chunk {index} holds trials {a} .. {b - 1}, got "
                             f"{trials.trial_index[[0, -1]].tolist()}")
        rows = slice(a, b)
        arrays = {**trials.signals, **trials.extra}
        for name in self.signals:
            self.group[name][rows] = arrays[name]  # cast to the store's dtype
        for name in PER_TRIAL_META:
            self.group[name][rows] = getattr(trials, name)
        self.group["failure"][rows] = np.array(
            [trials.failures.get(int(k), "") for k in trials.trial_index], dtype=object)
        self.group["done"][index] = True

    def consolidate(self) -> None:
        """Write the consolidated metadata xarray opens without a warning; after the last chunk.

        The store's metadata does not change after `create` (chunks write data
        only), so a store consolidated once stays correct, also after a resume.

        Raises:
          ValueError: if a chunk is not marked done.
        """
        todo = np.flatnonzero(~self.done())
        if len(todo):
            raise ValueError(f"{self.path}: chunk {todo[0]} is not written; consolidate "
                             "after the last")
        with warnings.catch_warnings():  # that v3 has no consolidated metadata in its spec yet
            warnings.simplefilter("ignore", zarr.errors.ZarrUserWarning)
            zarr.consolidate_metadata(self.group.store)

    def iter_marked(self, signal: str = "force", *, dtype: str | None = "float64",
                    piece: int | None = None,
                    ) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Stream one signal chunk by chunk, every trial, with its failure mark.

        The input of `analysis.batch.summarize_trial_chunks` (memory: one chunk
        as stored, and one piece cast to `dtype`).

        Args:
          signal: a stored signal.
          dtype: cast to it (None: as stored).
          piece: yield at most this many trials at a time (None: a whole chunk).

        Yields:
          (trial_ids (k,), values (k, nstep, ...), failed (k,) bool) per chunk, in order.

        Raises:
          ValueError: if `signal` is not stored or a chunk is not complete.
        """
        self.check_readable(signal)
        for index in range(self.nchunk):
            rows = slice(*self.bounds(index))
            values, ids = self.group[signal][rows], self.group["trial_index"][rows]
            failed = np.asarray(self.group["failed"][rows], dtype=bool)
            step = piece or len(ids)
            for a in range(0, len(ids), step):
                part = values[a:a + step]
                yield (ids[a:a + step], part if dtype is None else part.astype(dtype, copy=False),
                       failed[a:a + step])

    def iter_chunks(self, signal: str = "force", *, dtype: str | None = "float64"
                    ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Stream one signal chunk by chunk, failed trials left out (memory: one chunk).

        Yields:
          (trial_ids (k,), values (k, nstep, ...)) per chunk, in trial order
          (`iter_marked` without the failed trials, whose samples after the
          failure are NaN).
        """
        for ids, values, failed in self.iter_marked(signal, dtype=dtype):
            yield (ids, values) if not failed.any() else (ids[~failed], values[~failed])

    def check_readable(self, *signals: str) -> None:
        """Raise ValueError, naming the store, unless `signals` are stored and complete."""
        missing = [s for s in signals if s not in self.signals]
        if missing:
            raise ValueError(f"{self.path}: stores {','.join(self.signals)}, not "
                             f"{','.join(missing)}")
        todo = np.flatnonzero(~self.done())
        if len(todo):
            raise ValueError(f"{self.path}: {len(todo)} of {self.nchunk} chunks are not written "
                             f"(first: chunk {todo[0]}); finish it with batch --resume")

    def read(self, name: str) -> np.ndarray:
        """A whole array into memory (as stored)."""
        return self.group[name][...]

    def failures(self) -> dict[int, str]:
        """Trial id -> message of each failed trial (read whole: one string per trial)."""
        messages = self.group["failure"][:]
        ids = self.group["trial_index"][:]
        return {int(ids[r]): str(messages[r]) for r in np.flatnonzero(self.group["failed"][:])}

    def to_trials(self, signals: Sequence[str] | None = None) -> Trials:
        """The whole run in memory as `Trials` (every agent signal must be stored).

        Args:
          signals: extras to load besides the agent signals (None: every stored one).

        Raises:
          ValueError: if a signal is not stored or a chunk is not complete.
        """
        extras = [s for s in (self.signals if signals is None else signals)
                  if s not in AGENT_SIGNALS]
        self.check_readable(*AGENT_SIGNALS, *extras)
        return Trials(
            t=self.read("t"), signals={s: self.read(s) for s in AGENT_SIGNALS},
            shares=self.read("shares"), desired=self.read("desired"),
            desired_rate=self.read("desired_rate"),
            target_force_n=float(self.attrs["target_force_n"]),
            agent_names=tuple(str(n) for n in self.read("agent_names")),
            trial_index=self.read("trial_index"), failed=self.read("failed"),
            failures=self.failures(), extra={s: self.read(s) for s in extras})


def run_attrs(config: Config, *, seed: int, plant: Plant, ntrial: int, chunk_size: int,
              signals: Sequence[str], dtype: str) -> dict[str, Any]:
    """The store attribute ``run``: what a resume must match."""
    return {"config": config.to_dict(), "seed": seed, "plant": plant.value, "ntrial": ntrial,
            "chunk_size": chunk_size, "signals": list(signals), "dtype": dtype}


def _flat(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested dicts as dotted keys (lists kept whole)."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out
