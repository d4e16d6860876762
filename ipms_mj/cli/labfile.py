"""The data options of the commands that read a lab's file: ``analyze``, ``fit``, ``fit-trial``."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from ipms_mj.cli.common import InputError
from ipms_mj.cli.defaults import TIME_SPELLINGS, TRIAL_SPELLINGS

if TYPE_CHECKING:  # SciPy, zarr: only when a command reads its data
    from ipms_mj import analysis
    from ipms_mj.store.reader import StoredForces


def names(text: str) -> tuple[str, ...]:
    """Argument type: comma-separated names, none empty."""
    out = tuple(n.strip() for n in text.split(","))
    if not all(out):
        raise argparse.ArgumentTypeError(f"must be comma-separated names, got {text!r}")
    return out


def add_column_args(group: argparse._ArgumentGroup) -> None:
    """Add --fingers, --time-column and --trial-column to `group`."""
    group.add_argument("--fingers", type=names, metavar="COL,COL,...",
                       help="the finger columns (CSV) or agent_names to read, in this order "
                            "(default: every finger, a CSV's every column besides the trial and "
                            "time columns; a CSV or .mat file must then have as many as the "
                            "config's agents, agents.names)")
    group.add_argument("--time-column", metavar="COL",
                       help="a CSV's column of the times, s (default: the one column named "
                            f"{', '.join(TIME_SPELLINGS)}, in any case)")
    group.add_argument("--trial-column", metavar="COL",
                       help="a CSV's column of the trial labels (default: the one column named "
                            f"{', '.join(TRIAL_SPELLINGS)}, in any case)")


def load(args: argparse.Namespace, *, nagent: int, say: Callable[[str], None],
         signal: str = "force") -> analysis.ForceData | StoredForces:
    """The forces of ``args.path`` as the column options choose them.

    Says (through `say`) which columns the times and the trial labels came
    from when they were found by a spelling other than ``time`` and ``trial``.

    Args:
      args: the parsed command line (``path``, ``fingers``, ``time_column``,
        ``trial_column``).
      nagent: the config's number of agents, which a lab file's fingers must
        number without ``--fingers``.
      say: prints a note line on stderr.
      signal: the signal to read.
    """
    from ipms_mj import store  # noqa: PLC0415 (zarr, SciPy: on use)
    from ipms_mj.analysis.csvdata import (  # noqa: PLC0415
        TIME_COLUMN,
        TRIAL_COLUMN,
        FingerCountError,
    )

    try:
        data = store.load_forces(Path(args.path), signal=signal, fingers=args.fingers,
                                 nagent=nagent, time_column=args.time_column,
                                 trial_column=args.trial_column)
    except FingerCountError as err:
        raise InputError(err.head() + _count_remedy(getattr(args, "command", "analyze"),
                                                    len(err.found), nagent)) from None
    for what, column, given, usual in (("trial labels", data.trial_column, args.trial_column,
                                        TRIAL_COLUMN),
                                       ("time", data.time_column, args.time_column,
                                        TIME_COLUMN)):
        if column is not None and given is None and column != usual:
            say(f"reading {what} from column {column!r}")
    return data


def _count_remedy(command: str, found: int, nagent: int) -> str:
    """What `command` can do about a lab file of `found` fingers where `nagent` are needed."""
    if command in ("fit", "fit-trial"):
        agents = f"give the model {found} agents with --set agents.names=[...]"
        if found < nagent:
            return f"; the fit's model has one agent per finger: {agents}"
        return (f"; choose {nagent} of them, in the agents' order, with --fingers "
                f"{','.join(['COL'] * nagent)}, or {agents}")
    count = ("any number: export reads no config" if command == "export"
             else "2 or more")
    return f"; choose the finger columns, in order, with --fingers COL,COL,... ({count})"


def at_step(data: analysis.ForceData | StoredForces, step_time_s: float | None
            ) -> analysis.ForceData | StoredForces:
    """The forces from the target's step on, their times counted from it (what a fit models).

    Args:
      data: the loaded forces.
      step_time_s: the step's time in the record, s, the time of one of its
        samples (the samples before it are left out); None: the record starts
        with the step, at t = 0.

    Raises:
      InputError: naming the time column (or array), for a record that does not
        start at t = 0 without `step_time_s`, or a step time that is no sample's.
    """
    from ipms_mj import analysis  # noqa: PLC0415 (SciPy: on use)
    from ipms_mj.fit.setup import TIME_ZERO_TOLERANCE  # noqa: PLC0415

    t = data.t
    dt = (t[-1] - t[0]) / (len(t) - 1)
    tolerance = TIME_ZERO_TOLERANCE * dt
    if step_time_s is None:
        if abs(t[0]) > tolerance:
            where = ("array 't'" if data.time_column is None
                     else f"column {data.time_column!r}")
            raise InputError(f"{data.source}: {where} starts at {t[0]:.6g} s, but the fit "
                             "takes the target's step at t = 0 s; give the step's time in the "
                             "record with --step-time S (the samples before it are left out)")
        return data
    k = round((step_time_s - t[0]) / dt)
    if not 0 <= k < len(t) - 1 or abs(t[k] - step_time_s) > tolerance:
        raise InputError(f"--step-time {step_time_s:g}: must be the time of a sample of "
                         f"{data.source} ({t[0]:g} to {t[-1]:g} s every {dt:.6g} s)")
    return analysis.ForceData(
        t=t[k:] - t[k], force=data.force[:, k:], agent_names=data.agent_names,
        trial_ids=data.trial_ids, target_force_n=data.target_force_n, source=data.source,
        excluded=data.excluded, trial_labels=data.trial_labels,
        time_column=data.time_column, trial_column=data.trial_column)


def check_agents(data: analysis.ForceData | StoredForces, nagent: int) -> None:
    """Fail unless the data's fingers are as many as the config's `nagent` agents (a fit's model).

    Raises:
      InputError: naming the fingers and saying how to match them.
    """
    if len(data.agent_names) != nagent:
        raise InputError(f"{data.source}: {len(data.agent_names)} fingers "
                         f"{list(data.agent_names)}, but the config has {nagent} agents "
                         f"(agents.names): choose {nagent} with --fingers, or set as many "
                         "agents with --set agents.names=[...]")
