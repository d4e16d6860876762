"""``ipms-mj analyze``: the analyses of docs/analysis.md on a force file."""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ipms_mj import analysis
from ipms_mj import config as config_mod
from ipms_mj.analysis import AnalysisConfig, AnalysisSettings, TeamOutput
from ipms_mj.atomic import write_json
from ipms_mj.cli.common import InputError
from ipms_mj.cli.labfile import load

ANALYSIS_DEFAULTS = AnalysisConfig()
"""Defaults of ``analyze``: those of the config's ``analysis`` section."""
STEP_WINDOW_S = AnalysisSettings().step_window
"""Samples of the step-response fit, s (the analysis default, clipped to the record)."""
INPUT_KEY = "input"
"""Key of ``--json``'s extras: the file, signal, step time (s), text trial labels and CSV
columns read."""
NAGENT = len(config_mod.AgentsConfig().names)
"""The fingers a lab file (CSV, .mat) must have without ``--fingers``: the config's agents."""


def _note(line: str) -> None:
    print(f"ipms-mj analyze: note: {line}", file=sys.stderr)


def _shift_to_step(data: analysis.ForceData, step_time_s: float | None) -> analysis.ForceData:
    """`data` with its times shifted so that the target's step, at `step_time_s` s, is at 0.

    Args:
      data: the loaded forces.
      step_time_s: the step's time in the record, s; None: it is at t = 0.

    Raises:
      InputError: if the step is outside the record, or the step-fit window
        (`STEP_WINDOW_S` after the step) holds no sample of it.
    """
    t0, t1 = float(data.t[0]), float(data.t[-1])
    if step_time_s is not None and not t0 <= step_time_s < t1:
        raise InputError(f"--step-time {step_time_s:g}: must lie within the record of "
                         f"{data.source}, [{t0:g}, {t1:g}) s")
    t = data.t - (step_time_s or 0.0)
    if t[0] >= STEP_WINDOW_S[1]:
        raise InputError(f"{data.source}: the record spans {t0:g}-{t1:g} s, so the step fit's "
                         f"window {STEP_WINDOW_S[0]:g}-{STEP_WINDOW_S[1]:g} s after the "
                         "target's step (at t = 0) lies before it; give the step's time in "
                         "the record with --step-time S")
    return data if step_time_s is None else dataclasses.replace(data, t=t)


def _check_filter(t: np.ndarray, filter_hz: float) -> None:
    """Fail fast unless the cut-off `filter_hz` (Hz, 0: none) suits the rate of `t` (s)."""
    if filter_hz:
        try:
            analysis.butterworth_sos((len(t) - 1) / (t[-1] - t[0]), cutoff_hz=filter_hz)
        except analysis.AnalysisError as err:
            raise InputError(f"--filter-hz: {err}") from None


def _load_jacobian(spec: str) -> np.ndarray | None:
    """The matrix of ``--jacobian``: None for "total", else a (k, N) array from the file.

    A file holds k rows (task variables) of N numbers (one per finger, in the
    data's finger order): ``.npy`` (a 1-D or 2-D float array), ``.csv``
    (comma-separated) or ``.txt`` (whitespace-separated); ``#`` starts a comment.

    Raises:
      InputError: naming the file, if it is missing, unreadable or not a finite matrix.
    """
    if spec == "total":
        return None
    path = Path(spec)
    suffix = path.suffix.lower()
    if suffix not in (".npy", ".csv", ".txt"):
        raise InputError(f"--jacobian {path}: expected 'total' or a .npy, .csv or .txt file")
    if not path.is_file():
        raise InputError(f"--jacobian {path}: no such file")
    try:
        if suffix == ".npy":
            jac = np.asarray(np.load(path, allow_pickle=False), dtype=np.float64)
        else:
            jac = np.loadtxt(path, delimiter="," if suffix == ".csv" else None, ndmin=2)
    except (OSError, ValueError) as err:
        raise InputError(f"--jacobian {path}: not a matrix of numbers ({err})") from None
    jac = np.atleast_2d(jac)
    if jac.ndim != 2 or jac.size == 0 or not np.isfinite(jac).all():
        raise InputError(f"--jacobian {path}: must be a finite (k, N) matrix, got shape "
                         f"{jac.shape}")
    return jac


def _check_jacobian(jac: np.ndarray, spec: str, agent_names: Sequence[str]) -> None:
    """Fail unless `jac` (k, N) has one column per finger and a usable rank."""
    if jac.shape[1] != len(agent_names):
        raise InputError(f"--jacobian {spec}: has {jac.shape[1]} columns, but the data has "
                         f"{len(agent_names)} fingers ({', '.join(agent_names)}): one column "
                         "per finger, in that order")
    try:
        analysis.subspaces(len(agent_names), jac)
    except analysis.AnalysisError as err:
        raise InputError(f"--jacobian {spec}: {err}") from None


def _check_json_out(path: Path | None) -> None:
    if path is None:
        return
    if path.is_dir():
        raise InputError(f"--json {path}: is a directory")
    if not path.parent.is_dir():
        raise InputError(f"--json {path}: directory {path.parent} does not exist")
    if not os.access(path.parent, os.W_OK):
        raise InputError(f"--json {path}: directory {path.parent} is not writable")


def _abbreviated(labels: Sequence[str], most: int = 6) -> list[str]:
    """`labels`, with "..." for all but the first and last few of a long list."""
    if len(labels) <= most:
        return list(labels)
    return [*labels[:most // 2], "...", *labels[-(most // 2):]]


def analyze(args: argparse.Namespace) -> int:
    """Run ``analyze``: load, check everything, summarise, write the JSON, print the report."""
    _check_json_out(args.json)
    jacobian = _load_jacobian(args.jacobian)
    data = _shift_to_step(load(args, nagent=NAGENT, signal=args.signal, say=_note),
                          args.step_time)
    if len(data.agent_names) < 2:
        raise InputError(f"{data.source}: the analyses need at least 2 fingers (a task and "
                         f"its null space), got {list(data.agent_names)}")
    for note in data.excluded:
        print(f"ipms-mj analyze: note: {note}", file=sys.stderr)
    analysis.window_slice(data.t, args.window_steady, name="--window-steady")
    analysis.window_slice(data.t, args.window_transient, name="--window-transient")
    _check_filter(data.t, args.filter_hz)
    if jacobian is not None:
        _check_jacobian(jacobian, args.jacobian, data.agent_names)
    if args.step_time is None and data.t[0] != 0:
        _note(f"the record starts at t = {data.t[0]:g} s; the analyses take the target's step "
              "at t = 0 s (the windows count from it): if the step is elsewhere, give its "
              "time in the record with --step-time S")
    if data.trial_labels is not None:
        print(f"ipms-mj analyze: note: {args.path} has text trial labels: trials "
              f"0-{len(data.trial_labels) - 1} are {', '.join(_abbreviated(data.trial_labels))} "
              "(in order of first appearance; also in the JSON's input.trial_labels)",
              file=sys.stderr)
    target = data.target_force_n if args.target is None else args.target
    if target is None:
        target = config_mod.TaskConfig().target_force_n
        print(f"ipms-mj analyze: note: {args.path} gives no target_force_n; using "
              f"{target:g} N per finger (the default)", file=sys.stderr)
    settings = dataclasses.replace(ANALYSIS_DEFAULTS, steady_s=tuple(args.window_steady),
                                   transient_s=tuple(args.window_transient),
                                   filter_hz=args.filter_hz, drop_outliers=args.drop_outliers,
                                   team_output=TeamOutput(args.team_output))
    # A trials.zarr streams chunk by chunk (memory: one chunk); a file is one chunk.
    summary = analysis.summarize_chunks(data.t, data.chunks(), settings.settings(data.t),
                                        target_force_n=target, agent_names=data.agent_names,
                                        jacobian=jacobian)
    summary[INPUT_KEY] = {"path": str(args.path), "signal": args.signal,
                          "step_time_s": args.step_time or 0.0,
                          "trial_labels": None if data.trial_labels is None
                          else list(data.trial_labels),
                          "time_column": data.time_column, "trial_column": data.trial_column}
    if args.json is not None:  # first: a closed stdout must not lose the numbers
        write_json(args.json, summary)
    print(analysis.format_report(summary))
    if args.json is not None:
        print(f"-> {args.json}")
    return 0
