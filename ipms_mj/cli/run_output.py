"""Where a run writes, and the files every run writes: ``--out``, run.json, summary.json.

A run refuses an ``--out`` that holds another run's files (one line naming
them, exit 2) unless ``--overwrite``, which removes those files first; a
command that resumes (``sweep --resume``) keeps them. Only files a run writes
(`RUN_FILES`) are looked at or removed, never anything else in the directory.
``simulate`` and ``batch`` start with `start` (checks, ``--out``, the run's
id), show one `run_progress` bar over the simulation and the writing, and
end with `write_run_json`, `write_summary` and `exit_status`.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ipms_mj import analysis
from ipms_mj import config as config_mod
from ipms_mj.analysis.batch import FAILED_KEY
from ipms_mj.atomic import write_json
from ipms_mj.cli.common import (
    EXIT_TRIALS_FAILED,
    SUMMARY_NAME,
    InputError,
    ProgressBar,
    prepare_out,
)
from ipms_mj.config import presets
from ipms_mj.runner import Plant
from ipms_mj.store import provenance

RUN_FILES = (
    "trials.npz", "trials.zarr", "run.json", "summary.json", "recording.rrd",  # simulate, batch
    "compare.json", "compare.md", "team_average.png", "fingers.png", "between_plants.png",
    "synergy.png",  # compare
    "sweep.json", "sweep.csv", "sweep.png",  # sweep
    "reproduce.json", "reproduce.md",  # reproduce
)
"""Names of the files (and the ``trials.zarr`` store) any command writes in its ``--out``."""


def previous_run_files(out: Path) -> list[Path]:
    """The files of `RUN_FILES` present in `out`, in that order."""
    return [out / name for name in RUN_FILES if (out / name).exists()]


def claim(args: argparse.Namespace) -> Path:
    """Create ``args.out`` for this run, or refuse it if it holds another run's files.

    With ``--overwrite`` the earlier run's files are only listed here (in
    ``args.earlier_files``): `clear_earlier` removes them once every check
    has passed, so a refused command leaves the earlier run whole.

    Args:
      args: the command's arguments: ``out``; ``overwrite`` (replace the earlier
        run's files) and ``resume`` (keep them) where the command has them.

    Returns:
      The output directory, existing and writable.

    Raises:
      InputError: naming ``--out`` and the files found, when the directory
        holds files of an earlier run and neither ``--overwrite`` nor
        ``--resume`` was given; or when both were.
    """
    overwrite, resume = getattr(args, "overwrite", False), getattr(args, "resume", False)
    if overwrite and resume:
        raise InputError("--overwrite: cannot be combined with --resume (resume keeps the "
                         "earlier run's files, overwrite removes them)")
    out = prepare_out(args.out)
    found = [] if resume else previous_run_files(out)
    if found and not overwrite:
        hint = "--overwrite to replace them, --resume to continue" if hasattr(
            args, "resume") else "--overwrite to replace them"
        raise InputError(f"--out {out}: holds an earlier run's files ("
                         + ", ".join(p.name for p in found)
                         + f"); choose another directory or give {hint}")
    args.earlier_files = found
    return out


def clear_earlier(args: argparse.Namespace) -> None:
    """Remove the earlier run's files that `claim` listed: the run's work starts now."""
    for path in getattr(args, "earlier_files", ()):
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)
    args.earlier_files = []


WRITE_UNITS_PER_STEP = 1.6
"""Progress units of writing ``trials.npz`` and ``summary.json`` per trial-step simulated.

Measured on the project's 2-core machine, 182 ideal trials x 23 s: the
simulation 2.4 s, ``Trials.save`` 2.7 s, the summary 1.4 s, so writing and
analysis take about 1.6 times the ideal simulation (1.1 + 0.6, split so in
`SAVE_SHARE`). On the apparatus, whose simulation is ~20x slower, the bar
simply finishes faster than it predicted. A ``batch`` into ``trials.zarr`` writes
its chunks beside the simulation and gives these units to the summary's pass
over the chunks.
"""
SAVE_SHARE = 1.0 / 1.6
"""Part of `WRITE_UNITS_PER_STEP` that ``Trials.save`` takes (the rest: the summary)."""


def start(args: argparse.Namespace) -> Path:
    """Check the plant options, claim ``--out`` and give the run its id.

    Sets ``args.run_id`` (a fresh `provenance.new_run_id`), which every file
    of the run carries.

    Returns:
      The output directory (see `claim`).

    Raises:
      InputError: for ``--condition`` without ``--plant apparatus`` (it would
        change nothing), or an output directory `claim` refuses.
    """
    if args.condition is not None and args.plant is not Plant.APPARATUS:
        raise InputError(f"--condition {args.condition}: applies to the apparatus only, but "
                         f"the plant is {args.plant.value}; add --plant apparatus")
    out = claim(args)
    args.run_id = provenance.new_run_id()
    return out


def preset_used(args: argparse.Namespace) -> str | None:
    """The preset the run's config was built on, or None for a ``--config`` run without one.

    ``--preset P`` gives P; neither ``--preset`` nor ``--config`` gives the
    default preset; a ``--config`` file alone gives None (the file's values
    over the defaults, which are the paper's).
    """
    if args.preset is not None:
        return args.preset
    return None if args.config is not None else presets.DEFAULT_PRESET


def run_record(args: argparse.Namespace) -> dict[str, Any]:
    """The provenance keys of ``run.json`` beside the schema ones.

    Returns:
      ``run_id``; ``argv`` (the command line, program name first);
      ``config_file`` (``{"path", "sha256"}`` of ``--config``, or None);
      ``set`` (the ``--set`` assignments, in order); ``git`` (the source
      checkout's ``commit`` and ``dirty``, both None outside a checkout).
    """
    config_file = None
    if args.config is not None:
        config_file = {"path": str(Path(args.config).resolve()),
                       "sha256": provenance.file_sha256(args.config)}
    return {
        "run_id": args.run_id,
        "argv": ["ipms-mj", *getattr(args, "argv", [])],
        "config_file": config_file,
        "set": [item for group in args.assignments for item in group],
        "git": provenance.git_state(),
    }


def write_summary(out: Path, summarize: Callable[[], dict], *, command: str = "batch",
                  run_id: str | None = None) -> None:
    """Write ``summary.json`` (with the run's ``run_id``) and print what it left out and why.

    Args:
      out: the run's directory.
      summarize: makes the summary dict (`analysis.batch.summarize_trials` or
        its streaming form); an AnalysisError it raises is printed, not raised.
      command: the command's name, for messages.
      run_id: the run's id.
    """
    path = out / SUMMARY_NAME
    try:
        summary = {"run_id": run_id, **summarize()}
    except analysis.AnalysisError as err:
        path.unlink(missing_ok=True)  # never leave a summary of another run beside the trials
        print(f"ipms-mj {command}: {SUMMARY_NAME} not written: {err}", file=sys.stderr)
        return
    write_json(path, summary)
    print(f"summary of {summary['n_trials']} trial(s) -> {path}")
    outliers = summary["trials"]["outliers"]
    verb = "dropped" if outliers["dropped"] else "kept"
    for reason in outliers["reasons"]:
        print(f"  outlier, {verb}: {reason}")
    if summary[FAILED_KEY]:
        print(f"  left out {len(summary[FAILED_KEY])} failed trial(s): {summary[FAILED_KEY]}")


def write_run_json(out: Path, cfg: config_mod.Config, args: argparse.Namespace, *,
                   n_trials: int, failures: dict[int, str], wall_s: float,
                   extra: dict | None = None) -> None:
    """Write ``run.json``: the run's id, command, plant, seed, trials, failures, provenance."""
    write_json(out / "run.json", {
        "run_id": args.run_id,
        "command": args.command,
        "plant": args.plant.value,
        "preset": preset_used(args),
        "seed": args.seed,
        "n_trials": n_trials,
        "wall_time_s": wall_s,
        "failed_trials": {str(k): v for k, v in sorted(failures.items())},
        **(extra or {}),
        "versions": provenance.versions(),
        **run_record(args),
        "config": cfg.to_dict(),
    })


def exit_status(failures: dict[int, str], ntrial: int) -> int:
    """Print the failed trials' messages (stderr); EXIT_TRIALS_FAILED if there were any."""
    for message in failures.values():
        print(f"failed: {message}", file=sys.stderr)
    if failures:
        print(f"{len(failures)} of {ntrial} trials failed; the others were written",
              file=sys.stderr)
        return EXIT_TRIALS_FAILED
    return 0


def run_progress(cfg: config_mod.Config, args: argparse.Namespace, ntrial: int) -> ProgressBar:
    """A progress bar over the whole run: simulation, then writing and the summary."""
    steps = ntrial * cfg.trial.nstep
    return ProgressBar(round(steps * (1 + WRITE_UNITS_PER_STEP)),
                       f"{args.plant.value} x{ntrial}")
