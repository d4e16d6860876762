"""The argument parser of every subcommand, built from light modules only.

``ipms-mj --help`` and ``ipms-mj CMD --help`` answer without importing
MuJoCo, numba, SciPy, NumPy, matplotlib, zarr or Dask (tests/test_cli_help.py):
this module declares the options, `ipms_mj.cli.main` imports a command's
module only to run it. Values owned elsewhere come from `ipms_mj.cli.defaults`.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ipms_mj.cli import defaults
from ipms_mj.cli.common import (
    PLOT_NAME,
    RECORDING_NAME,
    REPRODUCE_JSON,
    REPRODUCE_MD,
    SUMMARY_NAME,
    add_overwrite,
    config_args,
    dask_args,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
    recorded_run_args,
    rrd_file,
    run_args,
)
from ipms_mj.cli.labfile import add_column_args
from ipms_mj.cli.live import live_args

EXPORT_FORMATS = ("csv", "mat")
"""Values of ``export --to``; each is also the output file's extension (analyze goes by it)."""
PREDICT_TRIALS = 182
"""K of ``predict``'s default: the paper's number of trials."""


class _Version(argparse.Action):
    """``--version``: asks git for the commit only when given (not on every parse)."""

    def __call__(self, parser, namespace, values, option_string=None):
        from ipms_mj.store import provenance  # noqa: PLC0415 (zarr, MuJoCo: only when asked)

        print(provenance.version_string())
        parser.exit()



def _window_arg(parser: argparse.ArgumentParser | argparse._ArgumentGroup, flag: str,
                default: tuple[float, float], what: str) -> None:
    """Add a window option ``flag A B`` (s) with its default in the help."""
    parser.add_argument(flag, type=nonnegative_float, nargs=2, metavar=("A", "B"),
                        default=default,
                        help=f"{what}, s (default: {default[0]:g} {default[1]:g})")

def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="ipms-mj",
        description="Inter-personal motor synergy: the collaboration control model on ideal "
                    "double integrators and on a MuJoCo seesaw apparatus.")
    parser.add_argument("--version", action=_Version, nargs=0,
                        help="print the package version (and git commit) and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    cfg = sub.add_parser("config", help="show the resolved configuration",
                         description="Configuration tools.")
    cfg_sub = cfg.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    show = cfg_sub.add_parser("show", help="print the fully resolved config as TOML",
                              description="Print the fully resolved config as TOML; the output "
                                          "loads back with --config.")
    config_args(show)
    simulate_parser(sub)
    batch_parser(sub)
    analyze_parser(sub)
    export_parser(sub)
    plot_parser(sub)
    study_parsers(sub)
    predict_parser(sub)
    fit_parsers(sub)
    return parser


def simulate_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``simulate``."""
    sim = sub.add_parser("simulate", help="run one trial (default: on the apparatus)",
                         description="Run one trial, by default on the MuJoCo apparatus, and "
                                     f"write DIR/trials.npz, DIR/run.json, DIR/{SUMMARY_NAME} "
                                     f"and a Rerun recording, DIR/{RECORDING_NAME}.")
    recorded_run_args(sim)
    live_args(sim)
    run_args(sim, default_out="runs/simulate", default_plant="apparatus")
    add_overwrite(sim)


def batch_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``batch``."""
    zarr_name, npz_name = defaults.ZARR_NAME, defaults.NPZ_NAME
    batch = sub.add_parser(
        "batch", help="run many trials",
        description=f"Run a batch of trials, chunk by chunk, into DIR/{zarr_name} "
                    f"(or DIR/{npz_name} with --format npz), and write DIR/run.json and "
                    f"DIR/{SUMMARY_NAME} (the analyses, with the config's analysis section). "
                    "docs/scaling.md: the store, --resume and Dask.")
    batch.add_argument("--trials", type=positive_int, default=182,
                       help="number of trials (default: %(default)s, the study's kept trials)")
    batch.add_argument("--chunk", type=positive_int, default=256,
                       help="trials simulated together, one store chunk, one Dask task (memory "
                            "vs. speed; results do not depend on it; default: %(default)s)")
    batch.add_argument("--format", choices=("zarr", "npz"), default="zarr",
                       help=f"zarr: {zarr_name}, chunked, compressed, resumable "
                            f"(default); npz: one {npz_name}, all trials in memory")
    batch.add_argument("--signals", metavar="A,B,...",
                       help="signals to store (zarr; default: all the plant returns, "
                            "task and moment included; must include force)")
    batch.add_argument("--dtype", choices=defaults.DTYPES, default="float64",
                       help="dtype of the stored signals (zarr; default: %(default)s)")
    batch.add_argument("--resume", action="store_true",
                       help=f"finish the interrupted batch in DIR/{zarr_name}: only its "
                            "missing chunks run (same config, seed, trials, chunk, signals)")
    batch.add_argument("--rrd", type=rrd_file, metavar="PATH",
                       help="also write a Rerun recording of some trials to PATH")
    batch.add_argument("--rrd-trials", type=nonnegative_int, nargs="+", metavar="K",
                       help="trials to record, indices 0 .. TRIALS-1 (default: 0; needs --rrd)")
    live_args(batch)
    dask_args(batch)
    run_args(batch, default_out="runs/batch")
    add_overwrite(batch)


def _finite_float(text: str) -> float:
    """Argument type: a finite number."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def analyze_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``analyze``."""
    ana = sub.add_parser(
        "analyze", help="analyse finger forces from a file",
        description="Run the analyses of docs/analysis.md (RMSE, PCA, UCM, step fit, C_m, R) "
                    "on the finger forces of PATH and print a report.")
    ana.add_argument("path", type=Path, metavar="PATH",
                     help="trials.npz, trials.zarr (or a batch's directory), an NPZ or a .mat file "
                          "of t (nstep,) s and force (ntrial, nstep, N) N, or a long CSV "
                          "(comma, semicolon or tab) with a trial column, a time column (s) and "
                          "one column per finger (N); docs/analysis.md")
    lab = ana.add_argument_group("the data (lab recordings)")
    lab.add_argument("--signal", default="force", metavar="NAME",
                     help="the (ntrial, nstep, N) array of an NPZ or .mat file (force, "
                          "measured, estimate, ...), or the NAME.FINGER columns of a CSV "
                          "(default: %(default)s)")
    add_column_args(lab)
    lab.add_argument("--target", type=positive_float, metavar="N",
                     help="per-finger target y_t, N (default: the file's target_force_n, else "
                          f"{defaults.TARGET_FORCE_N:g} N)")
    lab.add_argument("--step-time", type=_finite_float, metavar="S",
                     help="time of the target's step in the record, s: times are shifted so "
                          "that the step is at 0, where the windows are counted from "
                          "(default: the step is at t = 0 of the file)")
    lab.add_argument("--team-output", choices=list(defaults.TEAM_OUTPUTS),
                     default=defaults.TEAM_OUTPUT,
                     help="the RMSE's team output: average (vs y_t) or sum (vs N y_t) "
                          "(default: %(default)s)")
    _window_arg(ana, "--window-steady", defaults.STEADY_S, "steady-state window")
    _window_arg(ana, "--window-transient", defaults.TRANSIENT_S, "transient window (for R)")
    flt = ana.add_mutually_exclusive_group()
    flt.add_argument("--filter-hz", type=positive_float, metavar="F",
                     default=defaults.FILTER_HZ,
                     help="zero-phase Butterworth low-pass cut-off, Hz (default: %(default)g)")
    flt.add_argument("--no-filter", dest="filter_hz", action="store_const", const=0.0,
                     help="analyse the forces unfiltered")
    ana.add_argument("--drop-outliers", action="store_true",
                     help="drop trials in which some finger's mean force is below "
                          f"{defaults.OUTLIER_FORCE_N:g} N (reported either way)")
    ana.add_argument("--jacobian", default="total", metavar="total|FILE",
                     help="task Jacobian of the UCM: total force (default), or a (k, N) "
                          "matrix in a .npy, .csv (commas) or .txt (spaces) file, one column "
                          "per finger in the data's order")
    ana.add_argument("--json", type=Path, metavar="OUT",
                     help="also write the numbers as JSON to OUT (its directory must exist)")


def export_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``export``."""
    exp = sub.add_parser(
        "export", help="write a run's trials, or a lab's file, as CSV or .mat",
        description="Write the trials of a run directory (trials.zarr or trials.npz), or the "
                    "forces of a lab's CSV or .mat file, as a long CSV or a MATLAB .mat file, "
                    "in the formats ipms-mj analyze reads (docs/analysis.md).")
    exp.add_argument("path", type=Path, metavar="DIR",
                     help="the run directory, or a lab's .csv or .mat file")
    exp.add_argument("--to", required=True, choices=EXPORT_FORMATS, help="the file format")
    exp.add_argument("--out", type=Path, metavar="FILE",
                     help="the file to write (default: DIR/trials.csv or DIR/trials.mat; for "
                          "a lab file, its name with the other suffix beside it)")
    exp.add_argument("--signals", metavar="A,B,...",
                     help="the (ntrial, nstep, N) arrays to write (default: force for csv; "
                          f"for mat every array of trials.npz: {', '.join(defaults.AGENT_SIGNALS)}"
                          ", ...; a lab file has force only)")
    add_column_args(exp.add_argument_group(
        "a lab file's columns", f"for a lab file only; without --fingers it must have "
                                f"{defaults.LAB_AGENTS} fingers"))


def plot_parser(sub: argparse._SubParsersAction) -> None:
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
    size = defaults.BATCH_SIZE_PX
    plt.add_argument("--size", type=positive_int, nargs=2, metavar=("W", "H"),
                     default=size, help=f"size of the PNG, pixels (default: {size[0]} {size[1]})")


def _study_args(parser: argparse.ArgumentParser, *, trials: int, out: str) -> None:
    parser.add_argument("--trials", type=positive_int, default=trials,
                        help="trials per plant (default: %(default)s)")
    parser.add_argument("--seed", type=nonnegative_int, default=0,
                        help="seed; both plants get the same shares and noise (default: 0)")
    parser.add_argument("--threads", type=nonnegative_int, default=0,
                        help="MuJoCo batch threads (default: 0, all cores)")
    parser.add_argument("--out", type=Path, default=Path(out), metavar="DIR",
                        help="output directory (created; default: %(default)s)")
    add_overwrite(parser)
    dask_args(parser)
    config_args(parser)


def study_parsers(sub: argparse._SubParsersAction) -> None:
    """Register ``compare``, ``sweep`` and ``reproduce``."""
    cmp = sub.add_parser(
        "compare", help="ideal plant vs apparatus on the same config, seeds and noise",
        description="Run both plants on the same config, seeds, shares and noise; write "
                    "DIR/compare.json, DIR/compare.md, figures (PNG) and a recording of both "
                    f"plants, DIR/{RECORDING_NAME}.")
    recorded_run_args(cmp)
    live_args(cmp)
    _study_args(cmp, trials=10, out="runs/compare")

    swp = sub.add_parser(
        "sweep", help="compare the plants over a grid of parameters",
        description="Compare the plants at every point of a grid and write DIR/sweep.csv, "
                    "DIR/sweep.json and DIR/sweep.png (deviation against each swept value). "
                    "KEY=V1,V2,... sweeps one config key; K1,K2=A1:B1,A2:B2 varies two keys "
                    "together; several grids form their cartesian product. Values are TOML.")
    swp.add_argument("grid", nargs="+", metavar="KEY=V1,V2,...",
                     help="e.g. apparatus.contact_stiffness_n_per_m=500,5000,50000")
    swp.add_argument("--resume", action="store_true",
                     help="keep the finished points of an interrupted sweep in DIR")
    _study_args(swp, trials=5, out="runs/sweep")

    rep = sub.add_parser(
        "reproduce", help="the published simulation study, on both plants",
        description="Simulate the study's trials with per-trial sampled shares on the ideal "
                    f"plant and on the apparatus (FIXED); write DIR/{REPRODUCE_JSON} and "
                    f"DIR/{REPRODUCE_MD}: the paper's numbers side by side with the exact "
                    "prediction and both plants (docs/reproduction.md), and the study's three "
                    "tables (RMSE, PCA, UCM).")
    _study_args(rep, trials=182, out="runs/reproduce")


def predict_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``predict``."""
    pred = sub.add_parser(
        "predict", help="exact expected summary numbers of an ideal batch, with sampling SDs",
        description="Predict, without simulating, the expected value of every quadratic "
                    "number of an ideal batch's summary.json (UCM, PCA, RMSE, C_m; "
                    "per sample, pooled and trial means) and its sampling SD for K trials "
                    "(docs/theory.md says which numbers are exact).")
    config_args(pred)
    pred.add_argument("--trials", type=int, default=PREDICT_TRIALS, metavar="K",
                      help="number of trials K of the batch, >= 2 (default: %(default)s)")
    pred.add_argument("--json", type=Path, metavar="OUT",
                      help="also write the prediction as JSON to OUT (its directory must exist)")


def _fit_base_args(parser: argparse.ArgumentParser) -> None:
    """The configuration of what is not fitted (--base FILE), and the fitted config written out."""
    config_args(parser, file_flag="--base")
    parser.add_argument("--config", dest="config_out", type=Path, metavar="OUT.toml",
                        help="write the fitted model as a config TOML (runs with "
                             "'batch --config OUT.toml')")
    parser.add_argument("--json", type=Path, metavar="OUT", help="write the results as JSON")


def _fit_filter_args(parser: argparse.ArgumentParser) -> None:
    flt = parser.add_mutually_exclusive_group()
    flt.add_argument("--filter-hz", type=positive_float, metavar="F",
                     default=defaults.FILTER_HZ,
                     help="zero-phase Butterworth low-pass of data and model alike, Hz "
                          "(default: %(default)g)")
    flt.add_argument("--no-filter", dest="filter_hz", action="store_const", const=0.0,
                     help="fit the forces unfiltered")


def _fit_data_args(parser: argparse.ArgumentParser) -> None:
    data = parser.add_argument_group("the data (lab recordings)")
    add_column_args(data)
    data.add_argument("--step-time", type=_finite_float, metavar="S",
                      help="time of the target's step in the record, s (a sample's): the fit "
                           "starts there, with times counted from it (default: the record "
                           "starts with the step, at t = 0)")


def fit_parsers(sub: argparse._SubParsersAction) -> None:
    """Register ``fit-trial`` (and ``fit``)."""
    one = sub.add_parser(
        "fit-trial", help="fit zeta, wn, eta and the shares to one trial (Table I)",
        description="Fit task.zeta, task.omega_n_rad_s, consensus.eta and the N shares to one "
                    "trial's finger forces (the noise-free run as the conditional mean), with "
                    "standard errors, then the paper's Table I: RMSE between the trial and "
                    "the mean of 5 simulations at the fit. docs/fit.md.")
    one.add_argument("path", type=Path, metavar="DATA",
                     help="a batch directory or force file, as for 'analyze'")
    one.add_argument("--trial", required=True, metavar="LABEL",
                     help="the trial's label in DATA, as analyze names it: an integer "
                          "(trial_index, or the CSV's integer labels) or a CSV's text label")
    _fit_data_args(one)
    one.add_argument("--window", type=nonnegative_float, nargs=2, metavar=("A", "B"),
                     help="fit (and RMSE) window, s (default: the whole trial)")
    _fit_filter_args(one)
    one.add_argument("--repeats", type=positive_int, default=20,
                     help="Table I repeats, each the mean of --per-repeat simulations "
                          "(default: %(default)s)")
    one.add_argument("--per-repeat", type=positive_int, default=5,
                     help="simulations averaged per repeat (default: %(default)s, the paper's)")
    one.add_argument("--seed", type=nonnegative_int, default=0,
                     help="seed of the simulations (default: 0)")
    one.add_argument("--png", type=Path, metavar="OUT.png",
                     help="draw the trial, the fit and the simulations' band")
    _fit_base_args(one)

    study = sub.add_parser(
        "fit", help="fit study-level parameters to a set of trials by exact moments",
        description="Estimate model parameters (default: " + ", ".join(defaults.FIT_DEFAULT)
                    + ") from a set of trials by weighted least squares on the data's "
                    "statistics (mean step response of the team average, across-trial "
                    "covariance per sample and of trial means, within-trial covariance) "
                    "against the model's exact moments, with standard errors, a grade of "
                    "how well the data identify each parameter and the fit's p-value. "
                    "docs/fit.md.")
    study.add_argument("path", type=Path, metavar="DATA",
                       help="a batch directory or force file, as for 'analyze'")
    _fit_data_args(study)
    study.add_argument("--params", metavar="KEY,KEY,...",
                       help="config keys to fit, from " + ", ".join(defaults.FIT_PARAMS)
                            + " (default: the first five)")
    _window_arg(study, "--window-steady", defaults.STEADY_S,
                "steady-state window of the covariances")
    _window_arg(study, "--window-step", defaults.STEP_WINDOW_S,
                "window of the mean step response")
    _fit_filter_args(study)
    study.add_argument("--bootstrap", type=nonnegative_int, default=0, metavar="N",
                       help="also refit N >= 2 studies simulated at the fit (parametric "
                            "bootstrap SEs; each costs about half a fit; default: 0, none)")
    study.add_argument("--seed", type=nonnegative_int, default=0,
                       help="seed of the simulated studies: the reweighting one and the "
                            "bootstrap's (default: 0)")
    _fit_base_args(study)
