"""Shared pieces of the command line: argument types, config options, progress, outputs.

Light to import (nothing beyond the standard library): the parser is built from it
(`ipms_mj.cli.parser`); what a command runs imports the rest on use.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ipms_mj.cli import defaults
from ipms_mj.entry import EXIT_INTERRUPTED, EXIT_TERMINATED  # noqa: F401 (exit codes live here too)

if TYPE_CHECKING:  # each imports numba, MuJoCo or rerun (slow): only when a command runs
    from ipms_mj import config as config_mod
    from ipms_mj.record import LiveView
    from ipms_mj.runner import Plant
    from ipms_mj.trials import Trials

EXIT_RUN_STOPPED = 1
"""A run stopped by the file system (e.g. a full disk); the chunks it finished are kept."""

EXIT_BAD_INPUT = 2


EXIT_TRIALS_FAILED = 3


RECORDING_NAME = "recording.rrd"
"""File name of the recording `simulate` writes in its output directory by default."""


SUMMARY_NAME = "summary.json"
"""File name of the analysis summary `batch` writes in its output directory."""


PLOT_NAME = "batch.png"
"""Default file name of `plot`'s figure, in the run directory."""


REPRODUCE_JSON, REPRODUCE_MD = "reproduce.json", "reproduce.md"
"""File names `reproduce` writes in its output directory."""


class InputError(Exception):
    """Bad input found before any work started."""


def _int_at_least(text: str, low: int) -> int:
    from ipms_mj.runner import at_least  # noqa: PLC0415 (the runner's own check, on use)

    try:
        return at_least(text, low)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def nonnegative_int(text: str) -> int:
    """Argument type: an integer >= 0 (`ipms_mj.runner.at_least`)."""
    return _int_at_least(text, 0)


def positive_int(text: str) -> int:
    """Argument type: an integer >= 1 (`ipms_mj.runner.at_least`)."""
    return _int_at_least(text, 1)


def _float(text: str, *, minimum: float, strict: bool) -> float:
    bound = f"a finite number {'>' if strict else '>='} {minimum:g}"
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {bound}, got {text!r}") from None
    if not math.isfinite(value) or value < minimum or (strict and value == minimum):
        raise argparse.ArgumentTypeError(f"must be {bound}, got {text!r}")
    return value


def nonnegative_float(text: str) -> float:
    """Argument type: a finite number >= 0."""
    return _float(text, minimum=0.0, strict=False)


def positive_float(text: str) -> float:
    """Argument type: a finite number > 0."""
    return _float(text, minimum=0.0, strict=True)


def config_args(parser: argparse.ArgumentParser, *, file_flag: str = "--config") -> None:
    """Add --preset, --config (named `file_flag`, stored as ``config``), --set and --condition."""
    group = parser.add_argument_group("configuration (applied in this order)")
    group.add_argument("--preset", choices=list(defaults.PRESETS),
                       help=f"named parameter set (default: {defaults.DEFAULT_PRESET})")
    group.add_argument(file_flag, dest="config", type=Path, metavar="FILE",
                       help="TOML file of overrides (as printed by 'config show')")
    group.add_argument("--set", dest="assignments", action="append", nargs="+", default=[],
                       metavar="KEY=VALUE",
                       help="override one field, e.g. --set consensus.eta=6 "
                            "shares.fixed='[0.3,0.2,0.2,0.3]' (keys as 'config show' prints)")
    group.add_argument("--condition", choices=list(defaults.CONDITIONS),
                       help="apparatus condition, a shortcut for --set apparatus.condition=..., "
                            "applied last")


def resolve_config(args: argparse.Namespace) -> config_mod.Config:
    """Preset (default: paper), then --config file, then --set, then --condition, validated."""
    from ipms_mj import config as config_mod  # noqa: PLC0415 (numba, SciPy: on use)
    from ipms_mj.config import presets  # noqa: PLC0415

    cfg = presets.preset(args.preset or presets.DEFAULT_PRESET)
    if args.config is not None:
        cfg = config_mod.load(args.config, cfg)
    assignments = [item for group in args.assignments for item in group]
    if assignments:
        cfg = config_mod.from_dict(config_mod.parse_set(assignments), cfg)
    if args.condition is not None:
        cfg = config_mod.from_dict({"apparatus": {"condition": args.condition}}, cfg)
    return cfg


def plant(text: str) -> Plant:
    """Argument type: a `ipms_mj.runner.Plant` by its value (the runner is imported on use)."""
    if text not in defaults.PLANTS:
        choices = ", ".join(map(repr, defaults.PLANTS))
        raise argparse.ArgumentTypeError(f"invalid choice: {text!r} (choose from {choices})")
    from ipms_mj.runner import Plant  # noqa: PLC0415 (MuJoCo, numba: once a run is parsed)

    return Plant(text)


def run_args(parser: argparse.ArgumentParser, *, default_out: str,
              default_plant: str = "ideal") -> None:
    """Add the options of a run: --plant, --seed, --threads, --out and the config."""
    parser.add_argument("--plant", type=plant, default=default_plant,
                        metavar="{" + ",".join(defaults.PLANTS) + "}",
                        help=f"which plant closes the loop (default: {default_plant})")
    parser.add_argument("--seed", type=nonnegative_int, default=0,
                        help="seed of the run; trial k uses its k-th stream (default: 0)")
    parser.add_argument("--threads", type=nonnegative_int, default=0,
                        help="MuJoCo batch threads of the apparatus plant (default: 0, all "
                             "cores); results do not depend on it")
    parser.add_argument("--out", type=Path, default=Path(default_out), metavar="DIR",
                        help="output directory (created; default: %(default)s)")
    config_args(parser)


def add_overwrite(parser: argparse.ArgumentParser) -> None:
    """Add ``--overwrite`` to a command that writes into ``--out`` (`run_output.claim`)."""
    parser.add_argument("--overwrite", action="store_true",
                        help="replace the files of an earlier run in DIR (only files a run "
                             "writes are removed; without it such a DIR is refused)")


def dask_args(parser: argparse.ArgumentParser) -> None:
    """Add --workers and --scheduler: where the chunks run (default: in this process)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=positive_int, metavar="N",
                       help="run the chunks on a local Dask cluster of N worker processes, "
                            "one thread each (default: in this process)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the chunks on the Dask cluster at ADDRESS, e.g. "
                            "tcp://host:8786 (docs/scaling.md; for batch, its workers must see "
                            "--out)")


class ProgressBar:
    """A progress bar on stderr, drawn only when stderr is a terminal.

    An instance is a `ipms_mj.runner.Progress` callback: called with the
    number of units (e.g. trial-steps) just done.
    """

    def __init__(self, total: int, label: str):
        """Start a bar for `total` units of work."""
        self.total, self.done, self.label = total, 0, label
        self.enabled = sys.stderr.isatty()
        self._start = time.perf_counter()
        self._last = 0.0

    def __call__(self, amount: int) -> None:
        """Advance by `amount` units."""
        self.done += amount
        now = time.perf_counter()
        if not self.enabled or (now - self._last < 0.1 and self.done < self.total):
            return
        self._last = now
        frac = min(1.0, self.done / self.total)
        elapsed = now - self._start
        eta = elapsed / frac - elapsed if frac > 0 else 0.0
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  "
                         f"{elapsed:6.1f} s elapsed, {eta:6.1f} s left")
        if self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    def finish(self) -> None:
        """Complete the bar (the work it counted on was skipped or is done)."""
        if self.done < self.total:
            self(self.total - self.done)


_MADE_DIRS: list[Path] = []
"""Directories this command created (`make_dirs`), outermost first."""


def make_dirs(path: Path) -> None:
    """``mkdir -p`` `path`, remembering the directories it creates for `end_made_dirs`.

    Raises:
      OSError: from the file system.
    """
    _MADE_DIRS.extend(reversed([p for p in (path, *path.parents) if not p.exists()]))
    path.mkdir(parents=True, exist_ok=True)


def end_made_dirs(*, remove: bool) -> None:
    """Forget the directories `make_dirs` created; with `remove`, first remove them.

    Only those still empty go, innermost first: a command that refused its
    input (`remove`) leaves nothing behind.
    """
    while _MADE_DIRS:
        path = _MADE_DIRS.pop()
        if remove:
            with contextlib.suppress(OSError):  # not empty, or never made
                path.rmdir()


def prepare_out(path: Path) -> Path:
    """Create the output directory `path`, or fail naming --out."""
    try:
        make_dirs(path)
    except OSError as err:
        raise InputError(f"--out {path}: cannot create directory: {err.strerror}") from None
    if not os.access(path, os.W_OK):
        raise InputError(f"--out {path}: directory is not writable")
    return path


def rrd_file(text: str) -> Path:
    """Argument type of ``--rrd``: a file's path (one ending in a separator names a directory)."""
    if text.endswith(("/", os.sep)) or Path(text).is_dir():
        raise argparse.ArgumentTypeError(
            f"must name a file, got the directory {text!r} (e.g. "
            f"{str(Path(text) / RECORDING_NAME)!r})")
    return Path(text)


def recorded_run_args(parser: argparse.ArgumentParser) -> None:
    """Add --rrd PATH and --no-rrd, of a command that records by default (`default_rrd`)."""
    rrd = parser.add_mutually_exclusive_group()
    rrd.add_argument("--rrd", type=rrd_file, metavar="PATH",
                     help=f"write the recording to PATH (default: DIR/{RECORDING_NAME})")
    rrd.add_argument("--no-rrd", action="store_true", help="write no recording")


def default_rrd(args: argparse.Namespace, out: Path) -> Path | None:
    """The recording of `recorded_run_args`, checked (`checked_rrd`): --rrd, else out/recording.rrd.

    Returns:
      The path, or None with --no-rrd.
    """
    return None if args.no_rrd else checked_rrd(args.rrd or out / RECORDING_NAME)


def checked_rrd(path: Path) -> Path:
    """`path`, its directory created, once a recording can be written there (imports rerun)."""
    from ipms_mj import record  # noqa: PLC0415 (rerun's import is slow: only when recording)

    try:
        with contextlib.suppress(OSError):  # check_writable names what is wrong
            make_dirs(path.parent)
        return record.check_writable(path)
    except ValueError as err:
        raise InputError(f"--rrd: {err}") from None


@contextlib.contextmanager
def live_warning() -> Iterator[None]:
    """Around a recording: a live viewer that lost data is a warning line, not an error."""
    from ipms_mj import record  # noqa: PLC0415 (rerun's import is slow: only when recording)

    try:
        yield
    except record.LiveStreamError as err:  # raised once the file is complete
        print(f"warning: {err}; the file is complete", file=sys.stderr)


def scene(trials: Trials, config: config_mod.Config) -> dict:
    """``model=`` and ``qpos=`` of `record_trials` when the plant reported joint positions.

    Trials of the apparatus plant carry ``qpos`` (ntrial, nstep, nq) in
    `Trials.extra`; the ideal plant's do not, and need no MuJoCo model.
    """
    if "qpos" not in trials.extra:
        return {}
    from ipms_mj.plants import mjcf  # noqa: PLC0415 (MuJoCo: on use)

    return {"model": mjcf.build_model(config.apparatus), "qpos": trials.extra["qpos"]}


def write_recording(path: Path, trials: Trials, config: config_mod.Config,
            trial_ids: Sequence[int], *, run_id: str | None = None,
            live: LiveView | None = None) -> None:
    """Write the recording of `trial_ids` (values of `Trials.trial_index`) to `path`.

    `run_id` becomes the recording's id and its ``ipms_mj`` ``run_id`` property.
    With a `live` view (`live_view`) the recording is streamed to it as well.
    """
    from ipms_mj import record  # noqa: PLC0415 (rerun's import is slow: only when recording)

    with live_warning():
        record.record_trials(path, trials, trial_ids=trial_ids, recording_id=run_id,
                             display_rate_hz=config.recording.display_rate_hz,
                             steady_window_s=config.analysis.steady_s,
                             live=live, **scene(trials, config))
    print(f"recording of trial(s) {list(trial_ids)} -> {path}")
