"""Sweeps of the apparatus: `compare` at every grid point, saved as it goes, resumable."""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ipms_mj import figures
from ipms_mj.analysis import AnalysisError
from ipms_mj.compare.comparison import _compare_with, _ideal, compare_units
from ipms_mj.compare.grid import GridKey, SweepPoint, _axes, sweep_points
from ipms_mj.compare.sweep_files import (
    SWEEP_CSV,
    SWEEP_JSON,
    SWEEP_PNG,
    _base,
    _deviation,
    _point_record,
    _resumed,
    _write_sweep,
)
from ipms_mj.config import Config
from ipms_mj.plants.params import ApparatusParams
from ipms_mj.runner import Progress

if TYPE_CHECKING:
    from distributed import Client


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """What a sweep produced.

    Attributes:
      axes: the grid's axes, each the dotted keys varied together.
      points: the grid points, in grid order.
      results: point key -> its record (docs/sweep.md, ``sweep.json`` ``points``).
      ran: keys of the points simulated by this call.
      kept: keys of the points taken from an earlier, interrupted sweep.
      paths: file kind (``json``, ``csv``, ``png``) -> path.
    """

    axes: tuple[tuple[str, ...], ...]
    points: tuple[SweepPoint, ...]
    results: Mapping[str, dict]
    ran: tuple[str, ...]
    kept: tuple[str, ...]
    paths: Mapping[str, Path]


def sweep_units(config: Config, grid: Mapping[GridKey, Sequence[Any]], *, ntrial: int) -> int:
    """Progress units of a whole sweep: `compare_units` summed over the grid's points."""
    return sum(compare_units(p.config, ntrial=ntrial) for p in sweep_points(config, grid,
                                                                            ntrial=ntrial))


def sweep(config: Config, grid: Mapping[GridKey, Sequence[Any]], *, ntrial: int, seed: int,
          out_dir: str | os.PathLike[str], resume: bool = False, threads: int = 0,
          progress: Progress | None = None, client: Client | None = None) -> SweepResult:
    """`compare` at every grid point; results saved after each point, so a sweep can resume.

    Every point's config is built and checked before any simulation. After
    each finished point ``sweep.json`` and ``sweep.csv`` are rewritten
    atomically in `out_dir`; at the end ``sweep.png`` plots the deviation
    (`DEVIATION_KEY`) against each swept value. A point whose analyses fail
    (e.g. fewer than 2 trials left) is recorded with its ``error``. The ideal
    plant does not see the ``apparatus`` section, so consecutive points that
    differ only there share one ideal run.

    Args:
      config: the base configuration.
      grid: dotted key -> values, e.g. ``{"apparatus.contact_stiffness_n_per_m":
        [300, 3000]}``; a tuple of keys -> value tuples varies them together,
        e.g. stiffness and damping at a constant damping ratio.
      ntrial: trials per plant at each point, >= 2.
      seed: the seed of every point (the same shares and noise at each).
      out_dir: output directory (created).
      resume: keep the points already in ``out_dir/sweep.json`` (it must have
        been made with the same config apart from the swept keys, seed and
        ntrial); False starts afresh and overwrites it at the first point.
      threads: MuJoCo batch threads (0: all cores).
      progress: called with trial-steps done, `sweep_units` in total; on
        resume first once with the units of the kept points.
      client: a Dask client to run each point's chunks on (None: in-process).

    Returns:
      The points, their records, which ran and which were kept, the file paths.

    Raises:
      ConfigError: before any work, for a bad grid or point.
      ValueError: before any work, if resuming a sweep of another configuration.
    """
    points = sweep_points(config, grid, ntrial=ntrial)
    axes = tuple(keys for keys, _ in _axes(grid))
    swept = list(points[0].assignments)
    header = {"swept_keys": swept, "axes": [list(keys) for keys in axes], "n_trials": ntrial,
              "seed": seed, "config": _base(config, swept)}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    records = _resumed(out / SWEEP_JSON, header) if resume else {}
    kept = tuple(p.key for p in points if p.key in records)
    if kept and progress is not None:
        progress(sum(compare_units(p.config, ntrial=ntrial) for p in points if p.key in kept))
    names, ran, ideal_cache = list(config.agents.names), [], None
    for point in points:
        if point.key in records:
            continue
        start = time.perf_counter()
        ideal_config = dataclasses.replace(point.config, apparatus=ApparatusParams())
        try:
            if ideal_cache is None or ideal_cache[0] != ideal_config:
                ideal_cache = (ideal_config, _ideal(point.config, ntrial=ntrial, seed=seed,
                                                    progress=progress, client=client))
            elif progress is not None:
                progress(ntrial * point.config.trial.nstep)
            cmp = _compare_with(point.config, ideal_cache[1], ntrial=ntrial, seed=seed,
                                threads=threads, progress=progress, client=client)
            records[point.key] = _point_record(point, cmp, time.perf_counter() - start)
        except AnalysisError as err:
            records[point.key] = {"assignments": dict(point.assignments), "error": str(err),
                                  "wall_s": time.perf_counter() - start}
        ran.append(point.key)
        _write_sweep(out, header, records, names)
    order = [p.key for p in points] + [k for k in records if k not in {p.key for p in points}]
    records = {key: records[key] for key in order}
    _write_sweep(out, header, records, names)
    png = figures.plot_sweep(out / SWEEP_PNG, [p.assignments for p in points],
                             [_deviation(records[p.key]) for p in points], axes=axes)
    return SweepResult(axes=axes, points=points, results=records, ran=tuple(ran), kept=kept,
                       paths={"json": out / SWEEP_JSON, "csv": out / SWEEP_CSV, "png": png})
