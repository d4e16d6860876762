"""A run as chunks of trial ids, each a pure task (config, seed, ids) -> trials; here or on Dask.

Chunk [a, b) of a run is ``runner.run(config, ntrial=b - a, first_trial=a,
seed=seed)``: bit-identical to the same trials inside any bigger run (each
trial has its own random streams), so where and in what order the chunks run
changes nothing. `run_to_store` writes each finished chunk to a `TrialStore`
(memory: one chunk per process); `run_trials` gathers the chunks into one
`Trials`. With a Dask client each chunk is one task on a worker, which writes
its own chunk to the store (a path every worker sees); a worker that dies has
its task run again elsewhere, and the rewrite of a chunk is harmless.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import logging
import uuid
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING

import numpy as np

from ipms_mj.config import Config
from ipms_mj.runner import Plant, Progress, iter_chunks, run
from ipms_mj.store.zarrstore import TrialStore
from ipms_mj.trials import Trials

if TYPE_CHECKING:
    from distributed import Client

_FULL_DISK = (errno.ENOSPC, errno.EDQUOT)


class DiskFull(Exception):
    """The store's file system filled up during the run; the finished chunks are kept."""


class ClusterError(Exception):
    """The Dask scheduler given cannot be reached (before any work)."""


WORKER_MALLOC_TRIM_KEY = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"
"""Dask config key of the MALLOC_TRIM_THRESHOLD_ its nannies give workers; None: not set.

Dask sets it (65536) so that workers hand freed memory back to the OS; setting it
also turns off glibc's dynamic mmap threshold, so every chunk's arrays come from
fresh pages that fault in again (slow on this VM). Unset for the local cluster:
1 worker over in-process, `dask_overhead` in scripts/bench.py, went from 0.75 to
0.93 (182 ideal trials x 23 s, chunks of 16). A chunk's arrays are freed before
the next chunk either way. docs/scaling.md says how to unset it on a cluster.
"""

CONNECT_TIMEOUT_S = 10
"""How long `dask_client` tries to reach a scheduler, s."""


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None
                ) -> Iterator[Client | None]:
    """A Dask client: a local cluster of `workers` processes (1 thread each), or `scheduler`'s.

    Args:
      workers: worker processes of a new local cluster (None: none).
      scheduler: address of a running scheduler, e.g. ``tcp://host:8786`` (None: none).

    Yields:
      The client, or None (neither given: run in-process); closed on exit.

    Raises:
      ClusterError: naming --scheduler, if it cannot be reached in `CONNECT_TIMEOUT_S`.
    """
    if workers is None and scheduler is None:
        yield None
        return
    from distributed import Client, LocalCluster  # noqa: PLC0415 (dask imports in ~1 s)

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, ValueError, TypeError) as err:
            raise ClusterError(f"--scheduler {scheduler}: cannot connect ({err})") from None
        with client:
            yield client
        return
    import dask  # noqa: PLC0415 (with distributed)

    with dask.config.set({WORKER_MALLOC_TRIM_KEY: None}), \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                         dashboard_address=None, silence_logs=logging.ERROR) as local, \
            Client(local) as client:
        yield client


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """What every chunk of a run shares: a chunk task is (spec, trial ids [a, b)).

    Attributes:
      config: the configuration.
      seed: the run's seed.
      plant: which plant.
      threads: MuJoCo threads per chunk (0: all cores; on a Dask worker, one).
      signals: the signals computed and held (`runner.run`; None: all).
    """

    config: Config
    seed: int
    plant: Plant
    threads: int = 0
    signals: tuple[str, ...] | None = None

    def simulate(self, a: int, b: int, progress: Progress | None = None) -> Trials:
        """Trials a .. b - 1, bit-identical to the same trials of any bigger run."""
        # One chunk of the runner's stream: `run` would copy it into a whole-run buffer.
        return next(iter_chunks(self.config, ntrial=b - a, first_trial=a, seed=self.seed,
                                plant=self.plant, chunk_size=b - a, threads=self.threads,
                                progress=progress, signals=self.signals))

    def on_worker(self) -> RunSpec:
        """The spec a Dask worker runs: one MuJoCo thread for threads=0 (a worker is one)."""
        return dataclasses.replace(self, threads=self.threads or 1)


def write_chunk_task(spec: RunSpec, path: str, index: int) -> dict[int, str]:
    """The Dask task of one chunk: simulate it and write it into the store at `path`.

    Returns:
      The chunk's failed trials, id -> message.
    """
    return _write_one(TrialStore.open(path), spec, index, None)


def _write_one(store: TrialStore, spec: RunSpec, index: int,
               progress: Progress | None) -> dict[int, str]:
    """Simulate chunk `index`, write it, mark it; its failures (its arrays die on return)."""
    trials = spec.simulate(*store.bounds(index), progress=progress)
    store.write_chunk(index, trials)
    return trials.failures


def run_to_store(store: TrialStore, spec: RunSpec, *, client: Client | None = None,
                 progress: Progress | None = None) -> dict[int, str]:
    """Simulate every chunk the store lacks, write each as it finishes, then consolidate.

    Args:
      store: a store created for this run (`TrialStore.create`, or opened to resume).
      spec: the run.
      client: a Dask client (None: in-process, chunk after chunk).
      progress: called with trial-steps done; first with those of the chunks already done.

    Returns:
      The failed trials of the chunks run now, id -> message.

    Raises:
      DiskFull: the file system filled up (the chunks marked done are complete).
    """
    done = store.done()
    todo = [i for i in range(store.nchunk) if not done[i]]
    nstep = spec.config.trial.nstep
    if progress is not None and len(todo) < store.nchunk:
        progress(nstep * sum(b - a for a, b in map(store.bounds, np.flatnonzero(done))))
    failures: dict[int, str] = {}
    try:
        if client is None:
            for index in todo:  # one chunk alive at a time: the last is freed before the next
                failures.update(_write_one(store, spec, index, progress))
        else:
            failures = _on_dask(client, store, todo, spec, progress)
    except OSError as err:
        if err.errno in _FULL_DISK:
            finished = int(store.done().sum())
            raise DiskFull(f"{store.path}: disk full ({err.strerror}); {finished} of "
                           f"{store.nchunk} chunks are written and kept: free space, then "
                           "run again with --resume") from None
        raise
    store.consolidate()
    return failures


def _on_dask(client: Client, store: TrialStore, todo: Sequence[int], spec: RunSpec,
             progress: Progress | None) -> dict[int, str]:
    from distributed import as_completed  # noqa: PLC0415 (only with a client)

    run_id, path = uuid.uuid4().hex[:8], str(store.path.resolve())
    futures = {client.submit(write_chunk_task, spec.on_worker(), path, index,
                             key=f"chunk-{run_id}-{index}", pure=False): index
               for index in todo}
    failures: dict[int, str] = {}
    try:
        for future in as_completed(futures):
            failures.update(future.result())
            if progress is not None:
                a, b = store.bounds(futures[future])
                progress((b - a) * spec.config.trial.nstep)
    finally:
        client.cancel(list(futures))
    return failures


def run_trials(config: Config, *, ntrial: int, seed: int, plant: Plant, chunk_size: int = 256,
               threads: int = 0, client: Client | None = None,
               progress: Progress | None = None) -> Trials:
    """`runner.run` of trials 0 .. ntrial - 1, in-process or as chunks on Dask, gathered.

    Args:
      config: the configuration.
      ntrial: number of trials.
      seed: the run's seed.
      plant: which plant.
      chunk_size: trials per chunk (per Dask task).
      threads: MuJoCo threads per chunk (0: all cores in-process, 1 on a worker).
      client: a Dask client (None: `runner.run` here).
      progress: called with trial-steps done.

    Returns:
      All trials, in order, bit-identical to `runner.run`.
    """
    if client is None:
        return run(config, ntrial=ntrial, seed=seed, plant=plant, chunk_size=chunk_size,
                   threads=threads, progress=progress)
    spec = RunSpec(config, seed, plant, threads).on_worker()
    bounds = [(a, min(a + chunk_size, ntrial)) for a in range(0, ntrial, chunk_size)]
    futures = [client.submit(spec.simulate, a, b, pure=False) for a, b in bounds]
    parts = []
    for future, (a, b) in zip(futures, bounds, strict=True):
        parts.append(future.result())
        if progress is not None:
            progress((b - a) * config.trial.nstep)
    return concat(parts)


def concat(parts: Sequence[Trials]) -> Trials:
    """Chunks of one run, in trial order, as one `Trials`."""
    first = parts[0]
    if len(parts) == 1:
        return first

    def joined(field: str) -> dict[str, np.ndarray]:
        return {k: np.concatenate([getattr(p, field)[k] for p in parts])
                for k in getattr(first, field)}

    return dataclasses.replace(
        first, signals=joined("signals"), extra=joined("extra"),
        shares=np.concatenate([p.shares for p in parts]),
        trial_index=np.concatenate([p.trial_index for p in parts]),
        failed=np.concatenate([p.failed for p in parts]),
        failures={k: v for p in parts for k, v in p.failures.items()})
