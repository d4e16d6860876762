"""``ipms-mj export``: a run's trials as CSV or MATLAB .mat, in the formats ``analyze`` reads."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import scipy.io

from ipms_mj.atomic import atomic_open
from ipms_mj.cli.common import InputError
from ipms_mj.cli.rundir import check_out_file, check_run_dir, check_signals, load_run
from ipms_mj.trials import AGENT_SIGNALS, Trials

FORMATS = ("csv", "mat")
"""Values of ``--to``; each is also the output file's extension (analyze goes by it)."""
CSV_FLOAT = "%.17g"
"""Number format of the CSV: 17 significant digits read back to the same float64."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``export``."""
    exp = sub.add_parser(
        "export", help="write a run's trials as CSV or .mat",
        description="Write the trials of a run directory (trials.npz) as a long CSV or a "
                    "MATLAB .mat file, in the formats ipms-mj analyze reads (docs/analysis.md).")
    exp.add_argument("directory", type=Path, metavar="DIR", help="the run directory")
    exp.add_argument("--to", required=True, choices=FORMATS, help="the file format")
    exp.add_argument("--out", type=Path, metavar="FILE",
                     help="the file to write (default: DIR/trials.csv or DIR/trials.mat)")
    exp.add_argument("--signals", metavar="A,B,...",
                     help="the (ntrial, nstep, N) arrays to write (default: force for csv; "
                          f"for mat every array of trials.npz: {', '.join(AGENT_SIGNALS)}, ...)")


def export(args: argparse.Namespace) -> int:
    """Run ``export``: read the run, check the signals, write the file."""
    check_run_dir(args.directory)
    out = check_out_file(args.out if args.out is not None
                         else args.directory / f"trials.{args.to}", f".{args.to}")
    trials = load_run(args.directory)
    signals = None if args.signals is None else [s.strip() for s in args.signals.split(",")]
    if signals is not None:
        check_signals(signals, trials, flag="--signals")
    if args.to == "csv":
        kept = np.flatnonzero(~trials.failed)
        if not len(kept):
            raise InputError(f"{args.directory}: every trial failed: nothing to export")
        for k in trials.trial_index[trials.failed]:
            print(f"ipms-mj export: note: trial {k} failed in simulation: left out of the CSV",
                  file=sys.stderr)
        write_csv(out, trials.select(kept), signals or ["force"])
    else:
        write_mat(out, trials, signals)
    print(f"-> {out}")
    return 0


def write_csv(path: Path, trials: Trials, signals: list[str]) -> None:
    """Write `trials` as the long CSV of docs/analysis.md, atomically.

    Columns: ``trial`` (`Trials.trial_index`), ``time`` (s), then one per finger
    named after it when `signals` is ["force"], else ``SIGNAL.FINGER`` for
    each signal and finger. One row per sample, trial after trial.

    Args:
      path: the CSV file.
      trials: the batch (no failed trials: their samples are NaN).
      signals: names of (ntrial, nstep, nagent) arrays of `trials`, N.
    """
    names = list(trials.agent_names)
    header = names if signals == ["force"] else [f"{s}.{n}" for s in signals for n in names]
    with atomic_open(path, "w") as handle:
        handle.write(",".join(["trial", "time", *header]) + "\n")
        for row, trial in enumerate(trials.trial_index):
            block = np.column_stack([trials.t, *(getattr(trials, s)[row] for s in signals)])
            np.savetxt(handle, block, fmt=f"{int(trial)}" + f",{CSV_FLOAT}" * block.shape[1])


def write_mat(path: Path, trials: Trials, signals: list[str] | None) -> None:
    """Write `trials` as a MATLAB v5 .mat file (scipy.io.savemat), atomically.

    Variables: those of ``trials.npz`` (`Trials.arrays`) under the same names,
    ``agent_names`` a cell array of char vectors; with `signals`, of the
    per-trial signals and plant arrays only those. Failed trials are kept, marked
    in ``failed`` (analyze leaves them out).

    Args:
      path: the .mat file.
      trials: the batch.
      signals: names of (ntrial, nstep, nagent) arrays to write; None for all.
    """
    arrays = trials.arrays()
    if signals is not None:
        dropped = {*trials.signals, *trials.extra} - set(signals)
        arrays = {k: v for k, v in arrays.items() if k not in dropped}
    arrays["agent_names"] = np.array(list(trials.agent_names), dtype=object)
    with atomic_open(path, "wb") as handle:
        scipy.io.savemat(handle, arrays, do_compression=False, oned_as="column")
