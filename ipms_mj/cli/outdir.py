"""Output directories: one run per directory, unless the user says otherwise.

A run refuses an ``--out`` that holds another run's files (one line naming
them, exit 2) unless ``--overwrite``, which removes those files first; a
command that resumes (``sweep --resume``) keeps them. Only files a run writes
(`RUN_FILES`) are looked at or removed, never anything else in the directory.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from ipms_mj.cli.common import InputError, prepare_out

RUN_FILES = (
    "trials.npz", "trials.zarr", "run.json", "summary.json", "recording.rrd",  # simulate, batch
    "compare.json", "compare.md", "team_average.png", "fingers.png", "between_plants.png",
    "synergy.png",  # compare
    "sweep.json", "sweep.csv", "sweep.png",  # sweep
    "reproduce.json", "reproduce.md",  # reproduce
)
"""Names of the files (and the ``trials.zarr`` store) any command writes in its ``--out``."""


def add_overwrite(parser: argparse.ArgumentParser) -> None:
    """Add ``--overwrite`` to a command that writes into ``--out``."""
    parser.add_argument("--overwrite", action="store_true",
                        help="replace the files of an earlier run in DIR (only files a run "
                             "writes are removed; without it such a DIR is refused)")


def previous_run_files(out: Path) -> list[Path]:
    """The files of `RUN_FILES` present in `out`, in that order."""
    return [out / name for name in RUN_FILES if (out / name).exists()]


def claim(args: argparse.Namespace) -> Path:
    """Create ``args.out`` for this run, or refuse it if it holds another run's files.

    Args:
      args: the command's arguments: ``out``; ``overwrite`` (remove the earlier
        run's files first) and ``resume`` (keep them) where the command has them.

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
    for path in found:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()
    return out
