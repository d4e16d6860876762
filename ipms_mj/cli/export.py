"""``ipms-mj export``: a run's trials or a lab's file as CSV or .mat, the formats analyze reads."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import scipy.io

from ipms_mj.analysis.dataio import LAB_SUFFIXES
from ipms_mj.atomic import atomic_open
from ipms_mj.cli import labfile
from ipms_mj.cli.common import InputError
from ipms_mj.cli.defaults import LAB_AGENTS
from ipms_mj.cli.rundir import check_out_file, check_run_dir, check_signals, load_run
from ipms_mj.trials import Trials

CSV_FLOAT = "%.17g"
"""Number format of the CSV: 17 significant digits read back to the same float64."""


def export(args: argparse.Namespace) -> int:
    """Run ``export``: read the run or lab file, check the signals, write the file."""
    if args.path.suffix.lower() in LAB_SUFFIXES and not args.path.is_dir():
        return _export_lab_file(args)
    if (args.fingers, args.time_column, args.trial_column) != (None, None, None):
        raise InputError(f"{args.path}: --fingers, --time-column and --trial-column are "
                         "for a lab's .csv or .mat file, not a run directory")
    check_run_dir(args.path)
    out = check_out_file(args.out if args.out is not None
                         else args.path / f"trials.{args.to}", f".{args.to}")
    trials = load_run(args.path)
    signals = None if args.signals is None else [s.strip() for s in args.signals.split(",")]
    if signals is not None:
        check_signals(signals, trials, flag="--signals")
    if args.to == "csv":
        kept = np.flatnonzero(~trials.failed)
        if not len(kept):
            raise InputError(f"{args.path}: every trial failed: nothing to export")
        for k in trials.trial_index[trials.failed]:
            print(f"ipms-mj export: note: trial {k} failed in simulation: left out of the CSV",
                  file=sys.stderr)
        write_csv(out, trials.select(kept), signals or ["force"])
    else:
        write_mat(out, trials, signals)
    print(f"-> {out}")
    return 0


def _export_lab_file(args: argparse.Namespace) -> int:
    """Export a lab's CSV or .mat file: its forces, as the flags choose the columns."""
    source = args.path
    if args.out is None and source.with_suffix(f".{args.to}").exists():
        raise InputError(f"{source.with_suffix(f'.{args.to}')}: exists (a lab's file is never "
                         "replaced unasked); name the file to write with --out")
    out = check_out_file(args.out if args.out is not None
                         else source.with_suffix(f".{args.to}"), f".{args.to}")
    if out.resolve() == source.resolve():
        raise InputError(f"--out {out}: is the input file; name another")
    if args.signals is not None and [s.strip() for s in args.signals.split(",")] != ["force"]:
        raise InputError(f"--signals {args.signals}: a lab file holds the force only")
    data = labfile.load(args, nagent=LAB_AGENTS,
                        say=lambda text: print(f"ipms-mj export: note: {text}", file=sys.stderr))
    labels = data.trial_labels
    if args.to == "csv":
        _write_long_csv(out, data.t, data.trial_ids if labels is None else labels,
                        list(data.agent_names), [data.force])
    else:
        arrays = {"t": data.t, "force": data.force,
                  "trial_index": np.asarray(data.trial_ids, dtype=np.int64),
                  "agent_names": np.array(list(data.agent_names), dtype=object)}
        if labels is not None:
            arrays["trial_labels"] = np.array(list(labels), dtype=object)
            print(f"ipms-mj export: note: {source} has text trial labels: trial_index is "
                  f"0-{len(labels) - 1} in order of first appearance, the labels are in "
                  "trial_labels", file=sys.stderr)
        if data.target_force_n is not None:
            arrays["target_force_n"] = np.float64(data.target_force_n)
        with atomic_open(out, "wb") as handle:
            scipy.io.savemat(handle, arrays, do_compression=False, oned_as="column")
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
    _write_long_csv(path, trials.t, trials.trial_index, header,
                    [getattr(trials, s) for s in signals])


def _write_long_csv(path: Path, t: np.ndarray, trial_ids, header: list[str],
                    arrays: list[np.ndarray]) -> None:
    """Write the long CSV: ``trial``, ``time`` (s), then `header`, one row per sample.

    Args:
      path: the CSV file, written atomically.
      t: (nstep,) times, s.
      trial_ids: ntrial trial labels, integers or text.
      header: the names of the columns of `arrays`, in order.
      arrays: (ntrial, nstep, k) arrays whose columns, side by side, are `header`.
    """
    with atomic_open(path, "w") as handle:
        handle.write(",".join(["trial", "time", *header]) + "\n")
        for row, trial in enumerate(trial_ids):
            block = np.column_stack([t, *(a[row] for a in arrays)])
            np.savetxt(handle, block, fmt=_label_cell(trial) + f",{CSV_FLOAT}" * block.shape[1])


def _label_cell(label: int | str) -> str:
    """A trial label as a CSV cell in a `np.savetxt` format: quoted if it holds a comma or quote."""
    text = str(label)
    if any(c in text for c in ',"\n'):
        text = '"' + text.replace('"', '""') + '"'
    return text.replace("%", "%%")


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
