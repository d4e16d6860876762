"""Both plants on the same config and seed: the `Comparison`, `compare`, its cost and report."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ipms_mj import figures
from ipms_mj.analysis.batch import FAILED_KEY, summarize_trials
from ipms_mj.atomic import write_json, write_text
from ipms_mj.compare.between import BetweenPlants
from ipms_mj.compare.checks import check_config
from ipms_mj.compare.moving import two_task_rows
from ipms_mj.config import Config
from ipms_mj.runner import Plant, Progress
from ipms_mj.runner.engine import run_trials
from ipms_mj.trials import Trials

if TYPE_CHECKING:
    from distributed import Client

PLANTS = (Plant.IDEAL, Plant.APPARATUS)
"""The two plants, in the order they run and are reported."""


@dataclasses.dataclass(frozen=True)
class Comparison:
    """Both plants on the same config, seed, shares and noise, and how far apart they are.

    Attributes:
      config: the configuration both plants ran.
      seed: the run's seed.
      ideal: the ideal plant's trials.
      apparatus: the apparatus's trials.
      summaries: plant name ("ideal", "apparatus") -> its `summarize_trials` dict.
      between: the between-plant metrics.
    """

    config: Config
    seed: int
    ideal: Trials
    apparatus: Trials
    summaries: Mapping[str, dict]
    between: BetweenPlants

    def __post_init__(self):
        if tuple(self.summaries) != tuple(p.value for p in PLANTS):
            raise ValueError(f"Comparison.summaries: must have the keys ideal, apparatus, "
                             f"got {tuple(self.summaries)}")

    @property
    def n_trials(self) -> int:
        """Number of trials each plant ran."""
        return self.ideal.ntrial

    def to_json(self) -> dict[str, Any]:
        """The JSON-ready dict of ``compare.json`` (docs/compare.md)."""
        return {**self.summaries, "between_plants": self.between.to_dict(),
                "config": self.config.to_dict(), "seed": self.seed, "n_trials": self.n_trials}

    def to_markdown(self) -> str:
        """``compare.md``: every analysis number side by side, then the between-plant metrics."""
        return _comparison_markdown(self)

    def write(self, out_dir: str | os.PathLike[str]) -> dict[str, Path]:
        """Write ``compare.json``, ``compare.md`` and the PNG figures into `out_dir` (created).

        Returns:
          File kind -> path: ``json``, ``md``, ``team_average``, ``fingers``,
          ``between_plants``, ``synergy``.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "compare.json", self.to_json())
        write_text(out / "compare.md", self.to_markdown())
        windows = {"transient": self.config.analysis.transient_s,
                   "steady": self.config.analysis.steady_s}
        return {
            "json": out / "compare.json", "md": out / "compare.md",
            "team_average": figures.plot_team_average(out / "team_average.png", self.ideal,
                                                      self.apparatus),
            "fingers": figures.plot_fingers(out / "fingers.png", self.ideal, self.apparatus),
            "between_plants": figures.plot_between_plants(
                out / "between_plants.png", self.ideal, self.apparatus, windows_s=windows),
            "synergy": figures.plot_synergy(out / "synergy.png", self.summaries),
        }


def compare_units(config: Config, *, ntrial: int) -> int:
    """Progress units of `compare`: trial-steps of both plants, 2 ntrial nstep."""
    return 2 * ntrial * config.trial.nstep


def compare(config: Config, *, ntrial: int, seed: int, threads: int = 0,
            progress: Progress | None = None, client: Client | None = None) -> Comparison:
    """Run the ideal and the apparatus plant on the same trials and compare them.

    Args:
      config: the configuration of both plants (``apparatus`` for the apparatus).
      ntrial: trials per plant, >= 2.
      seed: the run's seed, >= 0 (trial k uses its k-th stream in both plants).
      threads: MuJoCo batch threads (0: all cores); results do not depend on it.
      progress: called with trial-steps done; `compare_units` in total.
      client: a Dask client to run the chunks on (None: in-process); the same results.

    Returns:
      Both batches, both summaries and the between-plant metrics.

    Raises:
      ConfigError: before any simulation, if either plant cannot run `config`.
      AnalysisError: if fewer than 2 trials of a plant remain to analyse.
    """
    check_config(config, ntrial=ntrial)
    ideal = _ideal(config, ntrial=ntrial, seed=seed, progress=progress, client=client)
    return _compare_with(config, ideal, ntrial=ntrial, seed=seed, threads=threads,
                         progress=progress, client=client)


def _ideal(config: Config, *, ntrial: int, seed: int, progress: Progress | None,
           client: Client | None = None) -> tuple[Trials, dict]:
    """The ideal plant's trials of `config` and their summary (the first half of `compare`)."""
    ideal = run_trials(config, ntrial=ntrial, seed=seed, plant=Plant.IDEAL, progress=progress,
                       client=client)
    return ideal, summarize_trials(ideal, config, between_persons=True)


def _compare_with(config: Config, ideal: tuple[Trials, dict], *, ntrial: int, seed: int,
                  threads: int, progress: Progress | None,
                  client: Client | None = None) -> Comparison:
    """`compare` given the ideal plant's trials and summary (which do not see ``apparatus``)."""
    app = run_trials(config, ntrial=ntrial, seed=seed, plant=Plant.APPARATUS, threads=threads,
                     progress=progress, client=client)
    return Comparison(config=config, seed=seed, ideal=ideal[0], apparatus=app,
                      summaries={"ideal": ideal[1],
                                 "apparatus": summarize_trials(app, config, between_persons=True)},
                      between=BetweenPlants.of(ideal[0], app, config.analysis))


# --- markdown -------------------------------------------------------------------------------


def _fmt(value: float | None) -> str:
    return "-" if value is None else f"{value:.4g}"


def _analysis_rows(summary: Mapping[str, Any]) -> list[tuple[str, str, float | None]]:
    """(quantity, unit, value) for every number of the summary schema but per-trial lists."""
    rows: list[tuple[str, str, float | None]] = [
        ("trials analysed", "", summary["n_trials"]),
        ("RMSE of the team output, mean", "N", summary["rmse"]["mean"]),
        ("RMSE of the team output, SE", "N", summary["rmse"]["se"])]
    pca = summary["pca"]
    for k, (pct, angle) in enumerate(zip(pca["explained_variance_pct"], pca["angle_deg"],
                                         strict=True)):
        rows += [(f"PCA PC{k + 1} explained variance", "%", pct),
                 (f"PCA PC{k + 1} angle to span{{1}}", "deg", angle)]
    for mode, ucm in summary["ucm"].items():
        rows += [(f"UCM {mode} V_UCM", "N^2", ucm["v_ucm"]),
                 (f"UCM {mode} V_ORT", "N^2", ucm["v_ort"]),
                 (f"UCM {mode} V_TOT", "N^2", ucm["v_tot"]),
                 (f"UCM {mode} dV", "", ucm["dv"]), (f"UCM {mode} dVz", "", ucm["dvz"])]
    fit = summary["step_fit"]
    rows += [(f"step fit {name} {stat}", unit, fit[name][stat])
             for name, unit in (("zeta", ""), ("omega_n", "rad/s")) for stat in ("mean", "sd")]
    rows.append(("R (transient variance)", "N^2", summary["estimates"]["transient_var_n2"]))
    names = summary.get("settings", {}).get("agent_names")
    c_m = summary["estimates"]["c_m"]
    names = names or [f"f{i}" for i in range(len(c_m))]
    rows += [(f"C_m[{names[i]}, {names[j]}]", "N^2", c_m[i][j])
             for i in range(len(c_m)) for j in range(i, len(c_m))]
    return rows + two_task_rows(summary)


def _comparison_markdown(cmp: Comparison) -> str:
    ideal, app = (_analysis_rows(cmp.summaries[p.value]) for p in PLANTS)
    analysis = cmp.config.analysis
    lines = [
        "# Ideal vs apparatus", "",
        f"{cmp.n_trials} trials per plant, seed {cmp.seed}, "
        f"{cmp.config.trial.duration_s:g} s at {cmp.config.trial.control_rate_hz:g} Hz; "
        f"apparatus {cmp.config.apparatus.condition.value}; steady window "
        f"{analysis.steady_s[0]:g}-{analysis.steady_s[1]:g} s, transient "
        f"{analysis.transient_s[0]:g}-{analysis.transient_s[1]:g} s; team output "
        f"{analysis.team_output.value}.", "",
        "## Analyses", "",
        "| quantity | unit | ideal | apparatus | apparatus - ideal |",
        "|---|---|---:|---:|---:|"]
    for (name, unit, a), (_, _, b) in zip(ideal, app, strict=True):
        delta = None if a is None or b is None else b - a
        lines.append(f"| {name} | {unit} | {_fmt(a)} | {_fmt(b)} | {_fmt(delta)} |")
    for plant in PLANTS:
        excluded = cmp.summaries[plant.value][FAILED_KEY]
        if excluded:
            lines += ["", f"{plant.value}: failed trials left out: {excluded}"]
    lines += ["", *_between_markdown(cmp.between)]
    return "\n".join(lines) + "\n"


def _between_markdown(between: BetweenPlants) -> list[str]:
    fingers = " | ".join(f"RMSE {name}" for name in between.agent_names)
    lines = ["## Between plants (apparatus - ideal true force, N)", "",
             f"{len(between.trial_ids)} trials compared"
             + (f"; left out (failed): {list(between.excluded_trial_ids)}"
                if between.excluded_trial_ids else "") + ".", "",
             f"| window | s | {fingers} | RMSE all fingers | RMSE team average | "
             "max abs finger | max abs team |",
             "|---|---|" + "---:|" * (len(between.agent_names) + 4)]
    for name, diff in between.windows.items():
        per_finger = " | ".join(_fmt(v) for v in diff.rmse_per_finger_n)
        lines.append(f"| {name} | {diff.window_s[0]:g}-{diff.window_s[1]:g} | {per_finger} | "
                     f"{_fmt(diff.rmse_fingers_n)} | {_fmt(diff.rmse_team_n)} | "
                     f"{_fmt(diff.max_abs_n)} | {_fmt(diff.max_abs_team_n)} |")
    return lines
