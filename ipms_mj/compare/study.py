"""The published simulation study reproduced on both plants: its tables and their markdown."""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from ipms_mj.analysis.batch import FAILED_KEY, summarize_trials
from ipms_mj.compare.checks import check_config
from ipms_mj.compare.comparison import PLANTS, compare_units
from ipms_mj.compare.moving import between_persons_markdown, two_task_tables
from ipms_mj.compare.paper_entries import Predictions, paper_entries
from ipms_mj.compare.side_by_side import side_by_side_markdown
from ipms_mj.config import Config, ConfigError
from ipms_mj.plants.params import Condition
from ipms_mj.runner import Progress
from ipms_mj.runner.engine import run_trials

if TYPE_CHECKING:
    from distributed import Client

TABLE_KEYS = ("n_trials", "rmse", "pca", "ucm", FAILED_KEY)
"""Keys of a plant's entry in `reproduce`: the study's tables, from its summary."""


def reproduce_units(config: Config, *, ntrial: int) -> int:
    """Progress units of `reproduce`: trial-steps of both plants, 2 ntrial nstep."""
    return compare_units(config, ntrial=ntrial)


def study_tables(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The study's three tables from one plant's `summarize_trials` dict.

    Returns:
      ``n_trials`` analysed, ``rmse`` {mean, se (N), team_output}, ``pca``
      {explained_variance_pct (%), angle_deg (deg), per PC; trial_means}, ``ucm``
      {across_trials, pooled, trial_means: {v_ucm, v_ort, v_tot (N^2), dv, dvz}}, the
      failed trials left out and the outliers dropped: the summary's own numbers;
      ``between_persons`` (and ``ucm_force_moment``) where the summary has them.
    """
    tables = {key: summary[key] for key in TABLE_KEYS}
    tables["rmse"] = {"mean": summary["rmse"]["mean"], "se": summary["rmse"]["se"],
                      "team_output": summary["settings"]["team_output"]}
    outliers = summary["trials"]["outliers"]
    tables["outliers_dropped"] = outliers["trial_ids"] if outliers["dropped"] else []
    return {**tables, **two_task_tables(summary)}


def _check_study(config: Config) -> None:
    """The study's design: the lever FIXED and shares sampled per trial."""
    if config.apparatus.condition is not Condition.FIXED:
        raise ConfigError("apparatus.condition: must be 'fixed' to reproduce the study, "
                          f"got {config.apparatus.condition.value!r}")
    if config.shares.fixed:
        raise ConfigError("shares.fixed: must be empty (shares sampled per trial) to reproduce "
                          f"the study, got {list(config.shares.fixed)}")


def reproduce(config: Config, *, ntrial: int = 182, seed: int = 0, threads: int = 0,
              progress: Progress | None = None, client: Client | None = None) -> dict[str, Any]:
    """Re-run the published simulation study on both plants and return its tables.

    One plant at a time (its batch is dropped once summarised, so memory
    holds one batch): `summarize_trials`, then `study_tables`; then the paper
    side by side with the exact prediction (`paper_entries`).

    Args:
      config: the study's configuration (the ``paper`` preset): apparatus
        FIXED, shares sampled per trial.
      ntrial: trials per plant, >= 2 (the study kept 182).
      seed: the run's seed.
      threads: MuJoCo batch threads (0: all cores).
      progress: called with trial-steps done; `reproduce_units` in total.
      client: a Dask client to run the chunks on (None: in-process); the same tables.

    Returns:
      JSON-ready ``{"n_trials", "seed", "config", "plants": {"ideal": tables,
      "apparatus": tables}, "wall_s": {"ideal", "apparatus"}}`` (`study_tables`;
      wall_s: each plant's simulation and analysis, s) and `paper_entries`'
      ``published``, ``predicted``, ``ideal``, ``apparatus`` (summary schema)
      and ``side_by_side`` (the rows).

    Raises:
      ConfigError: before any work, if `config` is not the study's design or cannot run.
      AnalysisError: if fewer than 2 trials of a plant remain to analyse.
    """
    _check_study(config)
    check_config(config, ntrial=ntrial)
    predictions = Predictions(config)
    predictions(ntrial)  # a config the prediction cannot take fails before any simulation
    plants, wall_s, summaries = {}, {}, {}
    for plant in PLANTS:
        start = time.perf_counter()
        trials = run_trials(config, ntrial=ntrial, seed=seed, plant=plant, threads=threads,
                            progress=progress, client=client)
        summaries[plant.value] = summarize_trials(trials, config, between_persons=True)
        plants[plant.value] = study_tables(summaries[plant.value])
        del trials  # free this batch before the next plant allocates its own
        wall_s[plant.value] = time.perf_counter() - start
    return {"n_trials": ntrial, "seed": seed, "config": config.to_dict(), "plants": plants,
            "wall_s": wall_s, **paper_entries(predictions, summaries, ntrial=ntrial)}


def _fmt(value: float | None, spec: str) -> str:
    """`value` by `spec`, or "n/a" for a statistic that needs two or more trials."""
    return "n/a" if value is None else format(value, spec)


def reproduce_markdown(result: Mapping[str, Any]) -> str:
    """``reproduce.md``: the paper side by side, then each plant's RMSE, PCA and UCM tables.

    The side-by-side section is `side_by_side_markdown`; the tables have one
    column group per plant.
    """
    plants = result["plants"]
    names = list(plants)
    analysis = result["config"]["analysis"]
    steady = analysis["steady_s"]
    lines = ["# The simulation study, reproduced", "",
             f"{result['n_trials']} trials per plant, seed {result['seed']}; steady-state "
             f"window {steady[0]:g}-{steady[1]:g} s; apparatus "
             f"{result['config']['apparatus']['condition']}.", ""]
    for name in names:
        left = plants[name][FAILED_KEY] + plants[name]["outliers_dropped"]
        if left:
            lines += [f"{name}: trials left out (failed or outliers): {left}", ""]
    lines += side_by_side_markdown(result["side_by_side"], names,
                                   n_trials=result["n_trials"]).splitlines()
    lines += ["", "## Each plant's numbers", ""]
    lines += ["## Table 1. Steady-state RMSE of the team output", "",
              "| plant | trials analysed | team output | RMSE (N), mean +- SE |",
              "|---|---:|---|---:|"]
    lines += [f"| {name} | {plants[name]['n_trials']} | {plants[name]['rmse']['team_output']} "
              f"| {plants[name]['rmse']['mean']:.4f} +- {_fmt(plants[name]['rmse']['se'], '.4f')} |"
              for name in names]
    lines += ["", "## Table 2. PCA of the steady-state finger forces", "",
              "| PC | " + " | ".join(f"{n} explained (%) | {n} angle to span{{1}} (deg)"
                                     for n in names) + " |",
              "|---|" + "---:|---:|" * len(names)]
    npc = len(plants[names[0]]["pca"]["explained_variance_pct"])
    for k in range(npc):
        cells = " | ".join(f"{plants[n]['pca']['explained_variance_pct'][k]:.2f} | "
                           f"{plants[n]['pca']['angle_deg'][k]:.2f}" for n in names)
        lines.append(f"| PC{k + 1} | {cells} |")
    lines += ["", "## Table 3. UCM analysis (total force), steady-state window", "",
              "| plant | deviations | V_UCM (N^2) | V_ORT (N^2) | V_TOT (N^2) | dV | dVz |",
              "|---|---|---:|---:|---:|---:|---:|"]
    for name in names:
        for mode, ucm in plants[name]["ucm"].items():
            if ucm["dv"] is None:  # across trials, with one trial left
                lines.append(f"| {name} | {mode} | n/a | n/a | n/a | n/a | n/a |")
                continue
            dvz = ("inf" if ucm["dv"] > 0 else "-inf") if ucm["dvz"] is None else \
                f"{ucm['dvz']:.3f}"
            lines.append(f"| {name} | {mode} | {ucm['v_ucm']:.4g} | {ucm['v_ort']:.4g} | "
                         f"{ucm['v_tot']:.4g} | {ucm['dv']:.3f} | {dvz} |")
    moving = between_persons_markdown(plants)
    return "\n".join(lines + ([""] + moving if moving else [])) + "\n"
