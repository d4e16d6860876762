"""The start of a ``simulate`` or ``batch`` run and the provenance its ``run.json`` records."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ipms_mj import presets, provenance
from ipms_mj.cli import outdir
from ipms_mj.cli.common import InputError
from ipms_mj.runner import Plant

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
      The output directory (see `outdir.claim`).

    Raises:
      InputError: for ``--condition`` without ``--plant apparatus`` (it would
        change nothing), or an output directory `outdir.claim` refuses.
    """
    if args.condition is not None and args.plant is not Plant.APPARATUS:
        raise InputError(f"--condition {args.condition}: applies to the apparatus only, but "
                         f"the plant is {args.plant.value}; add --plant apparatus")
    out = outdir.claim(args)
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
