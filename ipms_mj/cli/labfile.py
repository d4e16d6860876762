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
    from ipms_mj.analysis.csvdata import TIME_COLUMN, TRIAL_COLUMN  # noqa: PLC0415

    data = store.load_forces(Path(args.path), signal=signal, fingers=args.fingers,
                             nagent=nagent, time_column=args.time_column,
                             trial_column=args.trial_column)
    for what, column, given, usual in (("trial labels", data.trial_column, args.trial_column,
                                        TRIAL_COLUMN),
                                       ("time", data.time_column, args.time_column,
                                        TIME_COLUMN)):
        if column is not None and given is None and column != usual:
            say(f"reading {what} from column {column!r}")
    return data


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
