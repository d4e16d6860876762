"""Ideal versus apparatus: side-by-side comparison, sweeps of the apparatus, the study reproduced.

Both plants run on the same config and seed, so trial k of each draws the
same shares and the same noise (`ipms_mj.runner`): every difference between
them is the apparatus's physics. Definitions, units and file formats are in
docs/compare.md. Nothing here prints or parses arguments; long calls take a
``progress`` callback (`ipms_mj.runner.Progress`) that receives a number of
units done (trial-steps; `compare_units`, `sweep_units`, `reproduce_units`
give the totals).

Modules, one job each:

- `checks`: `check_config`, fail fast before any simulation.
- `between`: `PlantDifference`, `BetweenPlants`, the between-plant metrics.
- `comparison`: `Comparison`, `compare` and its ``compare.md``.
- `grid`: a sweep's grid checked and expanded into `SweepPoint` s.
- `sweep_files`: a sweep's point records, ``sweep.json``/``sweep.csv``, resuming.
- `sweeps`: `sweep`, `SweepResult`, `sweep_units`.
- `study`: `reproduce`, `study_tables`, `reproduce_markdown`.
- `side_by_side`: the paper side by side, rows, ratios, z-scores, verdicts, markdown.
- `paper_entries`: reproduce.json's ``published``, ``predicted`` and plant keys, and the rows.
"""

from ipms_mj.analysis.batch import FAILED_KEY, summarize_trials
from ipms_mj.compare.between import WINDOWS, BetweenPlants, PlantDifference
from ipms_mj.compare.checks import check_config
from ipms_mj.compare.comparison import PLANTS, Comparison, compare, compare_units
from ipms_mj.compare.grid import GridKey, SweepPoint, sweep_points
from ipms_mj.compare.study import (
    TABLE_KEYS,
    reproduce,
    reproduce_markdown,
    reproduce_units,
    study_tables,
)
from ipms_mj.compare.sweep_files import DEVIATION_KEY, SWEEP_CSV, SWEEP_JSON, SWEEP_PNG
from ipms_mj.compare.sweeps import SweepResult, sweep, sweep_units

__all__ = [
    "DEVIATION_KEY",
    "FAILED_KEY",
    "PLANTS",
    "SWEEP_CSV",
    "SWEEP_JSON",
    "SWEEP_PNG",
    "TABLE_KEYS",
    "WINDOWS",
    "BetweenPlants",
    "Comparison",
    "GridKey",
    "PlantDifference",
    "SweepPoint",
    "SweepResult",
    "check_config",
    "compare",
    "compare_units",
    "reproduce",
    "reproduce_markdown",
    "reproduce_units",
    "study_tables",
    "summarize_trials",
    "sweep",
    "sweep_points",
    "sweep_units",
]
