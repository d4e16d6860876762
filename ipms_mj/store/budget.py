"""Before a run: the memory and disk it needs, against what the machine has.

Estimates, in bytes, from the layout (`layout.SignalSpec`), never from a trial run:

- simulating a chunk holds every array the plant returns for its trials
  (float64), and writing it one more cast and compressed copy of the largest
  stored signal: ``chunk * nstep * 8 * (all values + 2 * largest)``, per worker;
- ``--format npz`` (and ``compare``, ``sweep``, ``reproduce``, whose runs stay
  in memory) holds every trial of the run at once;
- summary.json of trials in memory (`analysis.batch.summarize_trials`) needs
  `SUMMARY_MEMORY_FACTOR` times their forces' bytes; that of a ``trials.zarr``
  streams over its chunks (`analysis.batch.summarize_trial_chunks`), one at a time;
- the disk holds the stored signals uncompressed at most (compression only
  shrinks them), so the disk figure is an upper bound.
"""

from __future__ import annotations

import dataclasses
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ipms_mj.store.layout import SignalSpec

SUMMARY_MEMORY_FACTOR = 3.5
"""Peak memory of the summary over the bytes of its (ntrial, nstep, nagent) float64 forces.

Measured on this machine with `analysis.summarize` (a config's analysis settings) on 60 and 180
trials x 23 s: 3.2 and 2.7 (the forces plus the analyses' filtered copies and
windows); 3.5 leaves room. Not needed when the summary streams over chunks.
"""


@dataclasses.dataclass(frozen=True)
class Needs:
    """What a run needs.

    Attributes:
      memory_bytes: peak memory of this process and its local workers, bytes.
      disk_bytes: disk for the trials file, bytes (an upper bound).
      summary_bytes: the part of memory_bytes that summary.json needs, bytes.
    """

    memory_bytes: int
    disk_bytes: int
    summary_bytes: int = 0


def estimate(specs: Mapping[str, SignalSpec], signals: Sequence[str], *, nstep: int,
             nagent: int, ntrial: int, chunk_size: int, dtype: str, npz: bool = False,
             local_workers: int = 0, summary_in_memory: bool = True) -> Needs:
    """The memory and disk of a run of `ntrial` trials (see the module docstring).

    Args:
      specs: every per-trial time series the plant returns.
      signals: the stored ones.
      nstep: samples per trial.
      nagent: fingers.
      ntrial: trials still to run (a resume: the missing chunks' trials).
      chunk_size: trials per chunk.
      dtype: of the stored signals, "float64" or "float32".
      npz: all trials in memory and in one trials.npz (float64).
      local_workers: worker processes on this machine (0: the run is in-process).
      summary_in_memory: summary.json loads every trial's forces at once.
    """
    per_step_all = sum(s.values_per_step() for s in specs.values()) * 8
    per_step_stored = sum(specs[s].values_per_step() for s in signals) * (
        8 if npz else np.dtype(dtype).itemsize)
    largest = max(specs[s].values_per_step() for s in signals) * 8
    trials_held = ntrial if npz else min(chunk_size, ntrial) * max(1, local_workers)
    summary = SUMMARY_MEMORY_FACTOR * ntrial * nstep * nagent * 8 if summary_in_memory else 0
    memory = trials_held * nstep * (per_step_all + 2 * largest) + summary
    return Needs(memory_bytes=int(memory), disk_bytes=int(ntrial * nstep * per_step_stored),
                 summary_bytes=int(summary))


def available_memory_bytes() -> int | None:
    """MemAvailable of /proc/meminfo, bytes (None where there is none)."""
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def check_fits(needs: Needs, out_dir: Path, *, what: str,
               memory_hint: str = "run fewer trials or a smaller --chunk") -> None:
    """Refuse a run that cannot fit.

    Args:
      needs: its `estimate`.
      out_dir: where the trials file goes (an existing directory).
      what: the run, for the message (e.g. "--trials 10000000").
      memory_hint: what the message suggests when memory is short.

    Raises:
      ValueError: one line: which of memory or disk, how much is needed and free.
    """
    memory = available_memory_bytes()
    if memory is not None and needs.memory_bytes > memory:
        part = (f" ({_size(needs.summary_bytes)} of it for summary.json, which loads every "
                "trial's forces)" if needs.summary_bytes else "")
        raise ValueError(f"{what}: needs about {_size(needs.memory_bytes)} of memory{part}, "
                         f"{_size(memory)} available; {memory_hint}")
    free = shutil.disk_usage(out_dir).free
    if needs.disk_bytes > free:
        raise ValueError(f"{what}: needs up to {_size(needs.disk_bytes)} of disk in {out_dir}, "
                         f"{_size(free)} free; store fewer --signals, --dtype float32 or run "
                         "fewer trials")


def _size(nbytes: float) -> str:
    units, k = ("B", "KB", "MB", "GB", "TB"), 0
    while nbytes >= 1000 and k < len(units) - 1:
        nbytes, k = nbytes / 1000, k + 1
    return f"{nbytes:.3g} {units[k]}"


def in_memory_needs(specs_by_plant: Sequence[Mapping[str, SignalSpec]], *, nstep: int,
                    nagent: int, ntrial: int) -> Needs:
    """What runs kept in memory need (``compare``, ``sweep``, ``reproduce``): no disk.

    An upper bound: every plant's `ntrial` trials at once, each with its
    in-memory summary, as if no plant's batch were freed before the next.
    """
    total = [estimate(specs, tuple(specs), nstep=nstep, nagent=nagent, ntrial=ntrial,
                      chunk_size=ntrial, dtype="float64", npz=True) for specs in specs_by_plant]
    return Needs(memory_bytes=sum(n.memory_bytes for n in total), disk_bytes=0,
                 summary_bytes=sum(n.summary_bytes for n in total))
