"""Is the beam level? Issue 16's acceptance for one apparatus configuration.

Runs `--trials` apparatus trials (seed `--seed`) of a preset's configuration
(`--preset`, default the paper's) with `--set KEY=VALUE` overrides and prints
one JSON line: the fraction of trials whose max |tilt| stays below 0.02 rad
over 2 s .. the end, the median max |tilt| (rad), the tilt's SD over that
window (rad), and the mean over trials of the team average's RMSE against its
target over the same window (N), the last three over the trials that did not
fail; a failed trial counts as not level, and the failures are counted with
their first message.

    .venv/bin/python scripts/beam_level.py --trials 182 --set apparatus.condition=moving \
        --set task.jacobian=force_moment
    .venv/bin/python scripts/beam_level.py --trials 182 --preset moving-level
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from ipms_mj import config as config_mod
from ipms_mj import runner
from ipms_mj.analysis.rmse import rmse_per_trial
from ipms_mj.config import presets
from ipms_mj.runner import Plant

LEVEL_RAD = 0.02
"""Issue 16: |tilt| below this over the window."""
START_S = 2.0
"""The window's start, s."""


def main() -> None:
    """Run and print the JSON line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=182)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--preset", default=presets.DEFAULT_PRESET, choices=presets.PRESETS)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    cfg = config_mod.from_dict(config_mod.parse_set(args.set), presets.preset(args.preset))
    run = runner.run(cfg, ntrial=args.trials, seed=args.seed, plant=Plant.APPARATUS)
    window, ok = run.t >= START_S, ~run.failed
    angle = run.extra["beam_angle"][ok][:, window]
    tilt = np.abs(angle).max(axis=1)
    rmse = rmse_per_trial(run.force[ok][:, window], cfg.task.target_force_n)
    print(json.dumps({"preset": args.preset, "set": args.set, "trials": args.trials,
                      "failed": int(run.failed.sum()),
                      "first_failure": next(iter(run.failures.values()), ""),
                      "level_fraction": float(np.sum(tilt < LEVEL_RAD) / args.trials),
                      "median_max_tilt_rad": float(np.median(tilt)),
                      "tilt_sd_rad": float(np.std(angle)),
                      "rmse_average_n": float(np.mean(rmse))}), flush=True)


if __name__ == "__main__":
    main()
