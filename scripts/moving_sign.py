"""The experiment's finding as a target: the sign of the between-person covariance (moving.md).

The experiment (J Neurophysiol 126(5):1698, 2021) found the covariance of
the two coworkers' forces negative in FIXED and positive in MOVING. This
script measures, per condition and plant, that covariance (F_A = a_index +
a_middle, F_B = b_index + b_middle) and the synergy indices dV of force, of
moment and of both, with jackknife SDs over trials (`analysis.jackknife`),
as a function of how tightly the law holds the moment relative to the total
(``task.moment_bandwidth_ratio``) and of the beam feedback
(``task.beam_feedback``), plus the paper's one-task law as the reference. No
setting is chosen to produce a sign: every point of the grid is reported.

Runs (each `--trials` trials of the default, paper, configuration):

- law "total" (the paper's): ideal; apparatus FIXED; apparatus MOVING;
- law "force_moment" at each ratio: ideal; apparatus FIXED; apparatus MOVING
  with the beam feedback on and off (it only acts there: the ideal plant has
  no beam, and a locked beam does not tilt; `task.beam_feedback`'s docs).

The ideal plant has no condition (no beam); its rows stand for both.

    .venv/bin/python scripts/moving_sign.py --trials 40 --json /tmp/moving_sign.json

prints the markdown tables of docs/moving.md and writes every number to --json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

import numpy as np

from ipms_mj import config as config_mod
from ipms_mj.analysis.batch import summarize_trial_chunks
from ipms_mj.analysis.jackknife import jackknife, two_task_statistic
from ipms_mj.analysis.plan import make_plan
from ipms_mj.config import presets
from ipms_mj.runner import Plant, iter_chunks

TILT_LIMIT_RAD = 0.02
"""The issue's level-beam criterion: |tilt| below this over 2-23 s."""
TILT_WINDOW_S = (2.0, 23.0)
"""Window of the tilt criterion, s."""
RATIOS = (0.5, 1.0, 2.0, 4.0)
"""Default moment_bandwidth_ratio values: the moment's loop 2x slower to 4x faster."""


@dataclasses.dataclass(frozen=True)
class Point:
    """One run of the grid: its labels and its config assignments (``--set`` syntax)."""

    law: str
    ratio: float | None
    feedback: bool | None
    condition: str
    plant: Plant
    preset: str = presets.DEFAULT_PRESET

    def assignments(self) -> list[str]:
        out = [f"apparatus.condition='{self.condition}'", f"task.jacobian='{self.law}'"]
        if self.ratio is not None:
            out.append(f"task.moment_bandwidth_ratio={self.ratio}")
        if self.feedback is not None:
            out.append(f"task.beam_feedback={str(self.feedback).lower()}")
        return out


def grid(ratios: tuple[float, ...]) -> list[Point]:
    """The runs of the study, in the order of the tables.

    Last, the preset "moving-level" (the beam held level: its ratio and the PD's
    gains at that ratio) on the ideal plant and the apparatus in both conditions.
    """
    points = [Point("total", None, None, "fixed", Plant.IDEAL),
              Point("total", None, None, "fixed", Plant.APPARATUS),
              Point("total", None, None, "moving", Plant.APPARATUS)]
    for r in ratios:
        points += [Point("force_moment", r, False, "fixed", Plant.IDEAL),
                   Point("force_moment", r, False, "fixed", Plant.APPARATUS),
                   Point("force_moment", r, False, "moving", Plant.APPARATUS),
                   Point("force_moment", r, True, "moving", Plant.APPARATUS)]
    level = presets.LEVEL_RATIO
    points += [Point("force_moment", level, False, "fixed", Plant.IDEAL, "moving-level"),
               Point("force_moment", level, False, "fixed", Plant.APPARATUS, "moving-level"),
               Point("force_moment", level, True, "moving", Plant.APPARATUS, "moving-level")]
    return points


def measure(point: Point, *, ntrial: int, seed: int, chunk: int) -> dict:
    """Simulate one point chunk by chunk; its summary's two-task numbers, SDs and tilt."""
    cfg = config_mod.from_dict(config_mod.parse_set(point.assignments()),
                               presets.preset(point.preset))
    t = np.arange(cfg.trial.nstep) * cfg.trial.dt_s
    plan = make_plan(t, cfg.analysis.settings(t), target_force_n=cfg.task.target_force_n)
    steady, tilt_ok, tilt_max, kept = [], [], [], []
    tilt_cols = (t >= TILT_WINDOW_S[0] - 1e-9) & (t <= TILT_WINDOW_S[1] + 1e-9)

    def chunks():
        for trials in iter_chunks(cfg, ntrial=ntrial, seed=seed, plant=point.plant,
                                  chunk_size=chunk):
            ok = ~trials.failed
            steady.append(plan.filtered(trials.force[ok])[:, plan.steady_sl])
            kept.extend(trials.trial_index[ok].tolist())
            if "beam_angle" in trials.extra:
                tilt = np.abs(trials.extra["beam_angle"][ok][:, tilt_cols]).max(axis=1)
                tilt_max.extend(tilt.tolist())
                tilt_ok.extend((tilt < TILT_LIMIT_RAD).tolist())
            yield trials.trial_index, trials.force, trials.failed

    start = time.perf_counter()
    summary = summarize_trial_chunks(t, chunks(), cfg, agent_names=cfg.agents.names,
                                     between_persons=True)
    block = summary["between_persons"]
    sds = jackknife(np.concatenate(steady), two_task_statistic(block["lever_arms_m"]))
    return {
        **dataclasses.asdict(point), "plant": point.plant.value, "n_trials": summary["n_trials"],
        "failed": summary["failed_trials_excluded"], "rmse_mean_n": summary["rmse"]["mean"],
        "rmse_se_n": summary["rmse"]["se"],
        "tilt_below_limit_fraction": float(np.mean(tilt_ok)) if tilt_ok else None,
        "tilt_max_median_rad": float(np.median(tilt_max)) if tilt_max else None,
        "between_persons": block, "jackknife": sds,
        "wall_s": time.perf_counter() - start,
    }


def _pm(entry: dict, mode: str, name: str, spec: str = ".3f") -> str:
    cell = entry["jackknife"][mode][name]
    return "n/a" if cell["value"] is None else f"{cell['value']:{spec}} +- {cell['sd']:{spec}}"


def _label(row: dict) -> str:
    law = "total" if row["law"] == "total" else f"force+moment, ratio {row['ratio']:g}"
    if row.get("preset", presets.DEFAULT_PRESET) != presets.DEFAULT_PRESET:
        law += f" ({row['preset']})"
    fb = "" if row["feedback"] is None or row["condition"] == "fixed" or \
        row["plant"] == "ideal" else (", beam fb on" if row["feedback"] else ", beam fb off")
    cond = "-" if row["plant"] == "ideal" else row["condition"].upper()
    return f"| {law}{fb} | {row['plant']} | {cond} |"


def markdown(rows: list[dict]) -> str:
    """The two tables of docs/moving.md: covariance between persons, dV by task."""
    lines = ["| law | plant | condition | trials | RMSE avg (N) | "
             "beam level (tilt < 0.02 rad, 2-23 s) | "
             "cov(F_A, F_B) across (N^2) | corr across | cov trial means (N^2) | "
             "corr trial means |", "|---|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for row in rows:
        level = "-" if row["tilt_below_limit_fraction"] is None else \
            f"{100 * row['tilt_below_limit_fraction']:.0f} %"
        lines.append(f"{_label(row)} {row['n_trials']} | {row['rmse_mean_n']:.4f} | {level} | "
                     f"{_pm(row, 'across_trials', 'cov_ab_n2', '.4f')} | "
                     f"{_pm(row, 'across_trials', 'corr_ab', '.2f')} | "
                     f"{_pm(row, 'trial_means', 'cov_ab_n2', '.4f')} | "
                     f"{_pm(row, 'trial_means', 'corr_ab', '.2f')} |")
    lines += ["", "| law | plant | condition | dV force | dV moment | dV force+moment | "
              "dV force (trial means) | dV moment (trial means) |",
              "|---|---|---|---:|---:|---:|---:|---:|"]
    for row in rows:
        lines.append(f"{_label(row)} {_pm(row, 'across_trials', 'dv_force')} | "
                     f"{_pm(row, 'across_trials', 'dv_moment')} | "
                     f"{_pm(row, 'across_trials', 'dv_force_moment')} | "
                     f"{_pm(row, 'trial_means', 'dv_force')} | "
                     f"{_pm(row, 'trial_means', 'dv_moment')} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=40, help="trials per run (default 40)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--chunk", type=int, default=20, help="trials simulated at once")
    parser.add_argument("--ratios", default=",".join(f"{r:g}" for r in RATIOS),
                        help="task.moment_bandwidth_ratio values, comma-separated")
    parser.add_argument("--json", help="write every number here")
    args = parser.parse_args(argv)
    ratios = tuple(float(r) for r in args.ratios.split(",") if r.strip())
    rows = []
    for point in grid(ratios):
        rows.append(measure(point, ntrial=args.trials, seed=args.seed, chunk=args.chunk))
        print(f"{_label(rows[-1])} done in {rows[-1]['wall_s']:.1f} s", file=sys.stderr)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"trials": args.trials, "seed": args.seed, "rows": rows}, handle, indent=1)
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
