"""Run directories read back (``export``, ``plot``): the one place they load a run."""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np

from ipms_mj import store
from ipms_mj import trials as trials_mod
from ipms_mj.cli.common import InputError


def load_run(directory: Path) -> trials_mod.Trials:
    """The trials of the run in `directory` (what ``batch`` or ``simulate --out`` wrote).

    The one function through which ``export`` and ``plot`` read a run: its
    ``trials.zarr`` or ``trials.npz`` (`ipms_mj.store.load_trials`).

    Raises:
      InputError: naming the directory, if it is not one or holds no readable run.
    """
    path = check_run_dir(directory)
    try:
        return store.load_trials(path)
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as err:
        raise InputError(f"{path}: not a readable run ({err})") from None


def check_run_dir(directory: Path) -> Path:
    """The trials of the run directory `directory`, if there are any (quick: no reading).

    Returns:
      ``directory/trials.zarr`` if present, else ``directory/trials.npz``.

    Raises:
      InputError: naming the directory, if it is not one or holds no trials.
    """
    if not directory.is_dir():
        raise InputError(f"{directory}: not a directory (expected a run directory written by "
                         "ipms-mj batch or simulate)")
    for name in (store.ZARR_NAME, store.NPZ_NAME):
        if (directory / name).exists():
            return directory / name
    raise InputError(f"{directory}: no {store.ZARR_NAME} or {store.NPZ_NAME} (expected a run "
                     "directory written by ipms-mj batch or simulate)")


def agent_arrays(trials: trials_mod.Trials) -> list[str]:
    """Names of the (ntrial, nstep, nagent) arrays of `trials`: signals, then plant extras."""
    shape = (trials.ntrial, trials.nstep, trials.nagent)
    return [*trials.signals, *(k for k, v in trials.extra.items() if np.shape(v) == shape)]


def check_signals(names: list[str], trials: trials_mod.Trials, *, flag: str) -> None:
    """Raise unless `names` are distinct (ntrial, nstep, nagent) arrays of `trials`."""
    allowed = agent_arrays(trials)
    unknown = [n for n in names if n not in allowed]
    if unknown or len(set(names)) != len(names) or not names:
        raise InputError(f"{flag} {','.join(names)}: must be distinct names among "
                         f"{', '.join(allowed)}" + (f"; unknown: {unknown}" if unknown else ""))


def check_out_file(path: Path, suffix: str) -> Path:
    """`path` (``--out``), if it ends in `suffix` and its directory exists and is writable.

    Raises:
      InputError: naming ``--out`` and what is wrong.
    """
    if path.suffix.lower() != suffix:
        raise InputError(f"--out {path}: must end in {suffix}")
    if path.is_dir():
        raise InputError(f"--out {path}: is a directory")
    if not path.parent.is_dir() or not os.access(path.parent, os.W_OK):
        raise InputError(f"--out {path}: directory {path.parent} does not exist or is not "
                         "writable")
    return path
