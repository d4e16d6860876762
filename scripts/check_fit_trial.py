"""Calibration of fit-trial's standard errors by simulation (docs/fit.md).

    python scripts/check_fit_trial.py [--trials 12] [--seed 4]

Simulates trials at planted parameters (the setting of tests/test_fit_trial.py),
fits each with `ipms_mj.fit.fit_trial` and prints the z-scores (fit - planted) / SE,
their RMS per parameter (1 if the SEs are right) and the fraction with |z| > 2
(4.6 % if they are right), for the reported SEs and for the white-noise ones.
"""

from __future__ import annotations

import argparse

import numpy as np

from ipms_mj import config as config_mod
from ipms_mj import runner
from ipms_mj.fit import fit_trial

BASE = {"noise": {"process_var": 0.001, "measurement_var": 0.01},
        "trial": {"duration_s": 24.0, "control_rate_hz": 50.0}}
SHARES = [0.40, 0.15, 0.12, 0.33]
PLANTED = {"task": {"desired_form": "zeta_wn", "zeta": 0.6, "omega_n_rad_s": 6.0},
           "consensus": {"eta": 4.0}, "shares": {"fixed": SHARES}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument("--seed", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    base = config_mod.from_dict(BASE)
    truth = np.array([0.6, 6.0, 4.0, *SHARES])
    trials = runner.run(config_mod.from_dict(PLANTED, base), ntrial=args.trials, seed=args.seed)
    z, z_white = [], []
    for k in range(args.trials):
        fit = fit_trial(trials.t, trials.force[k], base, repeats=args.repeats)
        z.append((fit.values - truth) / fit.se)
        z_white.append((fit.values - truth) / fit.se_white)
        print(f"trial {k}: z = {np.round(z[-1], 2)}", flush=True)
    print("parameters", ", ".join(fit.names))
    for label, zs in (("reported SE", np.array(z)), ("white-noise SE", np.array(z_white))):
        print(f"{label}: RMS z per parameter {np.round(np.sqrt((zs**2).mean(axis=0)), 2)}, "
              f"overall {np.sqrt((zs**2).mean()):.2f}, |z| > 2 in {(np.abs(zs) > 2).mean():.1%}")


if __name__ == "__main__":
    main()
