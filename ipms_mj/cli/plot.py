"""``ipms-mj plot``: a PNG of a run's batch (`ipms_mj.figures.batch.plot_batch`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ipms_mj import config as config_mod
from ipms_mj.cli.common import PLOT_NAME, InputError
from ipms_mj.cli.rundir import check_out_file, check_run_dir, check_signals, load_run
from ipms_mj.figures.batch import plot_batch


def _steady_window(directory: Path) -> tuple[float, float]:
    """The run's steady window, s: its run.json's ``analysis.steady_s``, else the default."""
    try:
        steady = json.loads((directory / "run.json").read_text())["config"]["analysis"][
            "steady_s"]
        return float(steady[0]), float(steady[1])
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        return tuple(config_mod.AnalysisConfig().steady_s)


def plot(args: argparse.Namespace) -> int:
    """Run ``plot``: check the arguments, read the run, draw the PNG."""
    check_run_dir(args.directory)
    out = check_out_file(args.out if args.out is not None else args.directory / PLOT_NAME,
                         ".png")
    if min(args.size) < 100:
        raise InputError(f"--size {args.size[0]} {args.size[1]}: must be at least 100 100 "
                         "pixels")
    trials = load_run(args.directory)
    check_signals([args.signal], trials, flag="--signal")
    if trials.failed.all():
        raise InputError(f"{args.directory}: every trial failed: nothing to draw")
    steady = _steady_window(args.directory)
    inside = trials.t[0] <= steady[0] < steady[1] <= trials.t[-1]
    kept = int((~trials.failed).sum())
    title = (f"{args.directory}: '{args.signal}' of {kept} trials"
             + (f" ({trials.ntrial - kept} failed, left out)" if kept < trials.ntrial else ""))
    plot_batch(out, trials, signal=args.signal, steady_window_s=steady if inside else None,
               title=title, size_px=tuple(args.size))
    print(f"-> {out}")
    return 0
