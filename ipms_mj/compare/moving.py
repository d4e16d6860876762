"""The seesaw's two tasks in `compare` and `reproduce`: the covariance between persons, dV by task.

From a summary's ``between_persons`` and ``ucm_force_moment``
(`ipms_mj.analysis.two_task`): rows for ``compare.md``, the entries of a
plant in ``reproduce.json`` and a table for ``reproduce.md``. The sign of
``cov_ab_n2`` is the experiment's finding (negative FIXED, positive MOVING;
docs/moving.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

KEYS = ("between_persons", "ucm_force_moment")
"""Summary keys a plant's entry in ``reproduce.json`` carries, where the summary has them."""

_MODES = ("across_trials", "trial_means")
"""The deviation modes the tables show (all three are in the JSON)."""


def two_task_tables(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The `KEYS` of a summary that has them, as they are."""
    return {key: summary[key] for key in KEYS if key in summary}


def two_task_rows(summary: Mapping[str, Any]) -> list[tuple[str, str, float | None]]:
    """(quantity, unit, value) rows of ``compare.md``: covariance between persons, dV by task."""
    block = summary.get("between_persons")
    if block is None:
        return []
    rows: list[tuple[str, str, float | None]] = []
    for mode in _MODES:
        stats = block[mode] or dict.fromkeys(("cov_ab_n2", "var_a_n2", "var_b_n2", "corr_ab"))
        rows += [(f"persons {mode} cov(F_A, F_B)", "N^2", stats["cov_ab_n2"]),
                 (f"persons {mode} var F_A", "N^2", stats["var_a_n2"]),
                 (f"persons {mode} var F_B", "N^2", stats["var_b_n2"]),
                 (f"persons {mode} corr(F_A, F_B)", "", stats["corr_ab"])]
        rows += [(f"dV {task} {mode}", "", dv[mode]) for task, dv in block["dv"].items()]
    return rows


def between_persons_markdown(plants: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Lines of ``reproduce.md``'s table of the covariance between persons and dV by task."""
    if not all("between_persons" in tables for tables in plants.values()):
        return []
    lines = ["## Between persons: cov(F_A, F_B) and dV by task, steady-state window", "",
             "F_A = a_index + a_middle, F_B = b_index + b_middle (docs/moving.md).", "",
             "| plant | deviations | cov(F_A, F_B) (N^2) | corr | dV force | dV moment | "
             "dV force+moment |", "|---|---|---:|---:|---:|---:|---:|"]
    for name, tables in plants.items():
        block = tables["between_persons"]
        for mode in _MODES:
            if block[mode] is None:
                lines.append(f"| {name} | {mode} | n/a | n/a | n/a | n/a | n/a |")
                continue
            dv = [block["dv"][task][mode] for task in ("force", "moment", "force_moment")]
            corr = block[mode]["corr_ab"]
            lines.append(f"| {name} | {mode} | {block[mode]['cov_ab_n2']:.4g} | "
                         f"{'n/a' if corr is None else format(corr, '.3f')} | "
                         + " | ".join(f"{v:.3f}" for v in dv) + " |")
    return lines
