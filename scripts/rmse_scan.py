"""Monte Carlo scan of what could give the paper's steady-state RMSE (docs/reproduction.md).

Each variant is an ideal-plant batch of the paper preset with config
overrides, analysed with one choice of signal (true or measured force) and
filter; it prints the RMSE's mean, SE and SD across trials for the team
average and the team sum (the sum's per-trial RMSE is N times the average's),
and the trial-mean UCM (V_UCM, V_ORT in N^2, dV) and PC4 (%).

    .venv/bin/python scripts/rmse_scan.py --trials 182 --seed 1 \\
        "base" "rate100:trial.control_rate_hz=100" "euler:noise.discretization=euler"

A variant is ``NAME[:KEY=VALUE[;KEY=VALUE...]]`` with ``--set`` syntax, plus
two analysis-only keys: ``signal=measured`` and ``analysis.filter_hz=F``
(0: none; this one is also a config key). Output: one line per variant and
signal, and ``--json OUT`` for all numbers.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from ipms_mj import config as config_mod
from ipms_mj.analysis import AnalysisSettings, summarize
from ipms_mj.runner import run


def _variant(text: str) -> tuple[str, list[str], str]:
    """``NAME:K=V;K=V`` -> (name, config assignments, signal)."""
    name, _, rest = text.partition(":")
    assignments = [a for a in rest.split(";") if a]
    signals = [a.partition("=")[2] for a in assignments if a.startswith("signal=")]
    return name, [a for a in assignments if not a.startswith("signal=")], \
        signals[-1] if signals else "force"


def scan(variants: list[str], *, ntrial: int, seed: int) -> list[dict]:
    """RMSE (N) of each variant: mean, SE and SD across trials, average and sum."""
    rows = []
    for text in variants:
        name, assignments, signal = _variant(text)
        cfg = config_mod.from_dict(config_mod.parse_set(assignments))
        start = time.perf_counter()
        trials = run(cfg, ntrial=ntrial, seed=seed)
        force = trials.signals[signal]
        summary = summarize(trials.t, force, cfg.analysis.settings(trials.t),
                            target_force_n=cfg.task.target_force_n, team_output="average",
                            # the analysis defaults, whatever the variant's config says:
                            drop_outliers=AnalysisSettings.drop_outliers,
                            outlier_threshold_n=AnalysisSettings.outlier_threshold_n)
        per_trial = np.asarray(summary["rmse"]["per_trial"])
        n = cfg.nagent
        row = {"variant": name, "set": assignments, "signal": signal, "n_trials": ntrial,
               "seed": seed, "wall_s": time.perf_counter() - start}
        for team, scale in (("average", 1.0), ("sum", float(n))):
            row[team] = {"mean": float(scale * per_trial.mean()),
                         "se": float(scale * per_trial.std(ddof=1) / np.sqrt(ntrial)),
                         "sd": float(scale * per_trial.std(ddof=1))}
        tm = summary["ucm"]["trial_means"]
        row["trial_means"] = {**{k: tm[k] for k in ("v_ucm", "v_ort", "dv")},
                              "pc4_pct": summary["pca"]["trial_means"][
                                  "explained_variance_pct"][-1]}
        rows.append(row)
        print(f"{name:>18} [{signal:>8}] average {row['average']['mean']:.4f} +- "
              f"{row['average']['se']:.4f} (SD {row['average']['sd']:.4f}) | sum "
              f"{row['sum']['mean']:.4f} +- {row['sum']['se']:.4f} "
              f"(SD {row['sum']['sd']:.4f}) | trial means V_UCM {tm['v_ucm']:.4f} V_ORT "
              f"{tm['v_ort']:.5f} dV {tm['dv']:.4f} PC4 {row['trial_means']['pc4_pct']:.3f} %",
              flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("variants", nargs="+", metavar="NAME[:KEY=VALUE;...]")
    parser.add_argument("--trials", type=int, default=182)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", metavar="OUT")
    args = parser.parse_args()
    rows = scan(args.variants, ntrial=args.trials, seed=args.seed)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as out:
            json.dump(rows, out, indent=1)


if __name__ == "__main__":
    main()
