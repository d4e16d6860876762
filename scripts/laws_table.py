"""The three laws side by side: predicted and simulated synergy numbers (docs/laws.md).

For each law (consensus, independent, central) and condition, FIXED (the
paper preset: the total force) and MOVING (preset moving-level: force and
moment, the beam held level), it gives V_UCM, V_ORT and dV of the total
force, per sample (across trials, averaged over the steady window) and of
the trial means, cov(F_A, F_B) (F_A = A's two fingers, F_B = B's) both
ways, and the RMSE (root of the mean square of the team average's error):

- predicted: `ipms_mj.theory.predict` (ideal plant, exact expectations);
- simulated: `--trials` ideal trials, and `--apparatus-trials` apparatus
  trials in the condition's own beam (FIXED locked, MOVING free).

Forces are analysed unfiltered (analysis.filter_hz = 0, as the full-state
path requires), steady window 16-23 s.

    .venv/bin/python scripts/laws_table.py --trials 60 --apparatus-trials 16 --json /tmp/laws.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from ipms_mj import config as config_mod
from ipms_mj import theory
from ipms_mj.analysis.ucm import subspaces, ucm_from_covariance
from ipms_mj.config import presets
from ipms_mj.runner import Plant, run
from ipms_mj.theory.full_state import window_of

LAWS = ("consensus", "independent", "central")
CONDITIONS = {"FIXED": ("paper", "fixed"), "MOVING": ("moving-level", "moving")}
PERSON_A, PERSON_B = np.array([1.0, 1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0, 1.0])


def configure(law: str, condition: str, extra: list[str]) -> config_mod.Config:
    """The config of one law in one condition (unfiltered analysis), plus `extra` assignments."""
    preset, beam = CONDITIONS[condition]
    sets = [f"law.kind='{law}'", "analysis.filter_hz=0", f"apparatus.condition='{beam}'",
            *extra]
    return config_mod.from_dict(config_mod.parse_set(sets), presets.preset(preset))


def numbers(across: np.ndarray, means: np.ndarray, rms: float) -> dict:
    """The table's numbers from the two covariances (N^2) and the RMSE (N)."""
    sub = subspaces(len(across))
    out = {"rmse_n": rms}
    for key, cov in (("sample", across), ("trial_means", means)):
        res = ucm_from_covariance(cov, sub)
        out[key] = {"v_ucm": float(res.v_ucm), "v_ort": float(res.v_ort), "dv": float(res.dv),
                    "cov_ab_n2": float(PERSON_A @ cov @ PERSON_B)}
    return out


def predicted(cfg: config_mod.Config, ntrial: int) -> dict:
    """The exact expectations of `ntrial` ideal trials."""
    result = theory.predict(cfg, ntrial=ntrial)
    cov = result["covariances"]
    return numbers(np.array(cov["across_trials"]), np.array(cov["trial_means"]),
                   result["rmse"]["root_mean_square"])


def simulated(cfg: config_mod.Config, ntrial: int, plant: Plant) -> dict:
    """The same numbers from `ntrial` simulated trials (failed ones dropped)."""
    trials = run(cfg, ntrial=ntrial, seed=1, plant=plant, signals=("force",))
    force = trials.signals["force"][~trials.failed][:, window_of(cfg)]
    dev = force - force.mean(axis=0)
    across = np.einsum("kji,kjl->il", dev, dev) / (len(force) - 1) / force.shape[1]
    means = np.cov(force.mean(axis=1), rowvar=False)
    error = force.mean(axis=2) - cfg.task.target_force_n
    return {**numbers(across, means, float(np.sqrt(np.mean(error**2)))),
            "n_trials": len(force), "n_failed": int(trials.failed.sum())}


def _row(label: str, entry: dict) -> str:
    s, m = entry["sample"], entry["trial_means"]
    return (f"| {label} | {s['v_ucm']:.3f} | {s['v_ort']:.4f} | {s['dv']:.2f} | "
            f"{m['v_ucm']:.3f} | {m['v_ort']:.4f} | {m['dv']:.2f} | {s['cov_ab_n2']:+.3f} | "
            f"{m['cov_ab_n2']:+.3f} | {entry['rmse_n']:.3f} | {entry.get('n_trials', '-')} | "
            f"{entry.get('n_failed', '-')} |")


def markdown(results: dict) -> str:
    """One table per condition."""
    lines = []
    for condition, rows in results.items():
        lines += [f"**{condition}**", "",
                  "| law, source | V_UCM | V_ORT | dV | V_UCM (means) | V_ORT (means) | "
                  "dV (means) | cov(F_A,F_B) | cov (means) | RMSE (N) | trials | failed |",
                  "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        lines += [_row(label, entry) for label, entry in rows.items()]
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=60, help="ideal trials per law")
    parser.add_argument("--apparatus-trials", type=int, default=16,
                        help="apparatus trials per law (0: none)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a config assignment for every run (e.g. shares.fixed=[...])")
    parser.add_argument("--json", help="write every number here")
    parser.add_argument("--laws", default=",".join(LAWS),
                        help=f"the laws to run, comma-separated (default: {','.join(LAWS)})")
    args = parser.parse_args(argv)
    results: dict = {}
    for condition in CONDITIONS:
        rows = results.setdefault(condition, {})
        for law in args.laws.split(","):
            cfg = configure(law, condition, args.set)
            start = time.perf_counter()
            rows[f"{law}, predicted"] = predicted(cfg, args.trials)
            rows[f"{law}, ideal"] = simulated(cfg, args.trials, Plant.IDEAL)
            if args.apparatus_trials:
                rows[f"{law}, apparatus"] = simulated(cfg, args.apparatus_trials,
                                                      Plant.APPARATUS)
            print(f"{condition} {law}: {time.perf_counter() - start:.1f} s", file=sys.stderr)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"trials": args.trials, "apparatus_trials": args.apparatus_trials,
                       "set": args.set, "results": results}, handle, indent=1)
    print(markdown(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
