"""``ipms-mj plot``: a PNG of a run's batch (`ipms_mj.figures.batch.plot_batch`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ipms_mj import config as config_mod
from ipms_mj.cli.common import InputError, positive_int
from ipms_mj.cli.rundir import check_out_file, check_run_dir, check_signals, load_run
from ipms_mj.figures.batch import BATCH_SIZE_PX, plot_batch

PLOT_NAME = "batch.png"
"""Default file name of the figure, in the run directory."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``plot``."""
    plt = sub.add_parser(
        "plot", help="draw a run's batch as a PNG",
        description="Draw the batch of a run directory: the team average with its "
                    "across-trial band (mean +- SD) against the desired response and the "
                    "target, each finger, and the across-trial UCM/ORT variance over time.")
    plt.add_argument("directory", type=Path, metavar="DIR", help="the run directory")
    plt.add_argument("--out", type=Path, metavar="FILE.png",
                     help=f"the PNG to write (default: DIR/{PLOT_NAME})")
    plt.add_argument("--signal", default="force", metavar="NAME",
                     help="the (ntrial, nstep, N) array to draw: force, measured, estimate, "
                          "... (default: %(default)s)")
    plt.add_argument("--size", type=positive_int, nargs=2, metavar=("W", "H"),
                     default=BATCH_SIZE_PX, help="size of the PNG, pixels (default: "
                                                 f"{BATCH_SIZE_PX[0]} {BATCH_SIZE_PX[1]})")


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
