"""Loading force data: ``trials.npz``, a plain NPZ, a MATLAB ``.mat`` file or a long-form CSV.

Accepted files (docs/lab-data.md section 1):

- ``trials.npz`` written by `ipms_mj.trials.Trials.save`: arrays ``t`` and
  ``force`` (or another ``(ntrial, nstep, nagent)`` signal such as ``measured``),
  with ``target_force_n``, ``agent_names`` and ``trial_index`` read too. Trials
  marked ``failed`` are left out, with a note in `ForceData.excluded` (their
  samples are NaN).
- a plain NPZ with just ``t`` (nstep,) in s and ``force`` (ntrial, nstep, nagent)
  in N (``agent_names``, ``target_force_n``, ``trial_index``, ``failed`` optional).
- a ``.mat`` file (MATLAB v4 to v7, read by `scipy.io.loadmat`) with the same
  variables as a plain NPZ; ``agent_names`` a cell array of char vectors or a
  char matrix, as is an optional ``trial_labels`` (text trial labels, one per
  trial, as ``ipms-mj export`` writes them). MATLAB's v7.3 files (HDF5) are
  refused with a line saying how to save them.
- CSV in long form (`ipms_mj.analysis.csvdata`): columns ``trial`` (integer or
  text labels), ``time`` (s) and one per finger (N); comma, semicolon or tab.

``fingers`` chooses and orders the fingers of any of them. The lab formats,
CSV and .mat, are checked further: without ``fingers`` their finger count
must be ``nagent`` (the config's agents), and no finger may be (nearly) a
linear combination of the others (`ipms_mj.analysis.collinear`). The sampling rate
comes from the time base. Every trial must share one uniform time base (to
1 % of a sampling interval): anything else is an error, never a silent
resample.
"""

from __future__ import annotations

import dataclasses
import os
import zipfile
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import scipy.io

from ipms_mj.analysis.collinear import check_independent
from ipms_mj.analysis.csvdata import check_count, check_fingers, read_csv
from ipms_mj.analysis.errors import AnalysisError, check_force, check_time

SUFFIXES = (".npz", ".mat", ".csv")
"""File types `load_forces` reads."""
LAB_SUFFIXES = (".mat", ".csv")
"""The lab formats, whose finger count and independence `load_forces` checks."""
OPTIONAL_ARRAYS = ("agent_names", "target_force_n", "trial_index", "failed")
"""Arrays of an NPZ or variables of a .mat file read beside ``t`` and the signal."""


@dataclasses.dataclass(frozen=True)
class ForceData:
    """Finger forces of a batch of trials on one time base.

    Attributes:
      t: (nstep,) sample times, s, uniform.
      force: (ntrial, nstep, nagent) finger forces, N, finite.
      agent_names: nagent finger names.
      trial_ids: ntrial trial labels (for a CSV, in increasing order; for text
        labels 0, 1, ... in order of first appearance).
      target_force_n: per-finger target y_t, N, if the file says (CSV does not).
      source: where the data came from, for messages.
      excluded: why trials of the file were left out (a failed simulation).
      trial_labels: the text label of each trial of a CSV with text labels
        ("S1T0") or of a .mat's ``trial_labels``, else None (the ids are the labels).
      time_column: the CSV column the times came from (None: not a CSV).
      trial_column: the CSV column the trial labels came from (None: not a CSV).
    """

    t: np.ndarray
    force: np.ndarray
    agent_names: tuple[str, ...]
    trial_ids: tuple[int, ...]
    target_force_n: float | None
    source: str
    excluded: tuple[str, ...] = ()
    trial_labels: tuple[str, ...] | None = None
    time_column: str | None = None
    trial_column: str | None = None

    def __post_init__(self):
        check_force(self.force, name=f"{self.source}: force")
        check_time(self.t, self.force.shape[1], name=f"{self.source}: t")
        ntrial, _, nagent = self.force.shape
        if len(self.agent_names) != nagent:
            raise AnalysisError(f"{self.source}: {len(self.agent_names)} agent_names for "
                                f"{nagent} fingers: {list(self.agent_names)}")
        if len(self.trial_ids) != ntrial:
            raise AnalysisError(f"{self.source}: {len(self.trial_ids)} trial ids for "
                                f"{ntrial} trials")

    @property
    def fs_hz(self) -> float:
        """Sampling rate, Hz."""
        return float((len(self.t) - 1) / (self.t[-1] - self.t[0]))

    def chunks(self) -> Iterator[tuple[tuple[int, ...], np.ndarray]]:
        """The trials as one chunk, (trial_ids, force): what `summarize_chunks` reads."""
        yield self.trial_ids, self.force


def load_forces(path: str | os.PathLike[str], *, signal: str = "force",
                fingers: Sequence[str] | None = None, nagent: int | None = None,
                time_column: str | None = None,
                trial_column: str | None = None) -> ForceData:
    """Load finger forces from an NPZ (``trials.npz`` or plain), a ``.mat`` or a CSV file.

    Args:
      path: a ``.npz``, ``.mat`` or ``.csv`` file.
      signal: the (ntrial, nstep, nagent) array (NPZ) or variable (.mat) to
        read, N; for a CSV, its ``SIGNAL.FINGER`` columns (a CSV of plain
        finger columns holds "force").
      fingers: the fingers to analyse, by name, in this order; None for all.
      nagent: without `fingers`, the finger count a CSV or .mat file must have
        (the config's agents); None: any.
      time_column: a CSV's column of the times, s; None: the one header cell
        among the common spellings (`ipms_mj.analysis.csvdata`). Only for a CSV.
      trial_column: a CSV's column of the trial labels; None: likewise.

    Returns:
      The forces and their time base.

    Raises:
      AnalysisError: naming the file (and array, variable, column, row or
        flag) for a missing file, an unknown extension, missing arrays or
        columns, unparseable or NaN values, a non-uniform or mismatched time
        base, another finger count than `nagent`, or (CSV, .mat) a finger
        column that is (nearly) a combination of the others.
    """
    path = Path(path)
    if path.is_dir():
        raise AnalysisError(f"{path}: is a directory, expected a .npz, .mat or .csv file "
                            "(e.g. DIR/trials.npz)")
    if not path.is_file():
        raise AnalysisError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix != ".csv":
        check_no_columns(path, time_column=time_column, trial_column=trial_column)
    if suffix == ".csv":
        data = ForceData(target_force_n=None, **read_csv(
            path, signal=signal, fingers=fingers, nagent=nagent, time_column=time_column,
            trial_column=trial_column))
    elif suffix == ".npz":
        data = _from_arrays(path, signal, _read_npz(path, signal))
        run_file = _is_run_file(path)
        if fingers is None and not run_file:
            check_count(path, data.agent_names, nagent, what=f"fingers in {signal!r}",
                        layout=_layout_note(data.force.shape, nagent))
        data = select_fingers(data, fingers, path=path)
    elif suffix == ".mat":
        data = _from_arrays(path, signal, _read_mat(path, signal))
        if fingers is None:
            check_count(path, data.agent_names, nagent, what=f"fingers in {signal!r}",
                        layout=_layout_note(data.force.shape, nagent))
        data = select_fingers(data, fingers, path=path)
    else:
        raise AnalysisError(f"{path}: unknown extension {path.suffix!r}, expected "
                            f"{', '.join(SUFFIXES)}")
    if suffix in LAB_SUFFIXES or (suffix == ".npz" and not run_file):
        check_independent(data.force, data.agent_names, source=data.source)
    return data


def _is_run_file(path: Path) -> bool:
    """Whether the NPZ at `path` is a run's ``trials.npz`` (it holds `Trials.save`'s arrays).

    A run holds its own agents (any count, noise-free ones included); any other
    NPZ is a lab's file, checked like a CSV or .mat.
    """
    with np.load(path, allow_pickle=False) as npz:
        return {"shares", "desired", "failed"} <= set(npz.files)


def check_no_columns(path: Path, *, time_column: str | None, trial_column: str | None) -> None:
    """Raise if ``--time-column`` or ``--trial-column`` is given for a file that is not a CSV."""
    for flag, value in (("--time-column", time_column), ("--trial-column", trial_column)):
        if value is not None:
            raise AnalysisError(f"{path}: {flag} {value}: names a CSV column; this file is "
                                "not a CSV (its times are the array 't', its trials "
                                "'trial_index')")


def select_fingers(data: ForceData, fingers: Sequence[str] | None, *, path: Path) -> ForceData:
    """`data` restricted to `fingers` (names, in this order); None keeps every finger.

    Raises:
      AnalysisError: naming `path`, for a finger the data does not have.
    """
    if fingers is None:
        return data
    check_fingers(path, fingers, data.agent_names)
    columns = [data.agent_names.index(name) for name in fingers]
    return dataclasses.replace(data, force=np.ascontiguousarray(data.force[:, :, columns]),
                               agent_names=tuple(fingers))


def _layout_note(shape: tuple[int, int, int], nagent: int | None) -> str:
    """How a .mat's (ntrial, nstep, nagent) array was read; the transposition it may need."""
    note = f" (read as (ntrial, nstep, nagent) = {shape}"
    if shape[0] == nagent:
        note += (f"; ambiguous: if axis 0's {shape[0]} are the fingers, save the array as "
                 "(ntrial, nstep, nagent), numpy F.transpose(2, 1, 0), MATLAB "
                 "permute(F, [3 2 1])")
    return note + ")"


def _check_layout(path: Path, signal: str, shape: tuple[int, ...], nstep: int) -> None:
    """Raise unless axis 1 of the signal's `shape` holds the `nstep` samples of ``t``.

    Raises:
      AnalysisError: stating the layout (ntrial, nstep, nagent), the shape got and,
        when another axis has ``t``'s length, that axis.
    """
    if shape[1] == nstep:
        return
    axes = [a for a in (0, 2) if shape[a] == nstep]
    why = (f"its axis {axes[0]} has the {nstep} samples of 't'" if axes
           else f"no axis has the {nstep} samples of 't'")
    raise AnalysisError(f"{path}: array {signal!r} must have shape (ntrial, nstep, nagent) "
                        f"with nstep = {nstep}, the length of 't'; got {shape}: {why}")


def _read_npz(path: Path, signal: str) -> dict[str, np.ndarray]:
    """``t``, the signal and the `OPTIONAL_ARRAYS` present in an NPZ."""
    try:
        npz = np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile) as err:
        raise AnalysisError(f"{path}: not a readable NPZ file ({err})") from err
    if not isinstance(npz, np.lib.npyio.NpzFile):
        raise AnalysisError(f"{path}: not an NPZ archive (a single .npy array)")
    with npz:
        missing = sorted({"t", signal} - set(npz.files))
        if missing:
            raise AnalysisError(f"{path}: missing arrays {missing}; it has {sorted(npz.files)}")
        return {k: npz[k] for k in ("t", signal, *OPTIONAL_ARRAYS) if k in npz.files}


def _read_mat(path: Path, signal: str) -> dict[str, np.ndarray]:
    """``t``, the signal and the `OPTIONAL_ARRAYS` of a .mat file, as NPZ would give them."""
    try:
        mat = scipy.io.loadmat(path, squeeze_me=False, chars_as_strings=True)
    except NotImplementedError:  # scipy's answer to a v7.3 (HDF5) file
        raise AnalysisError(f"{path}: a MATLAB v7.3 (HDF5) file, which scipy cannot read; "
                            "save it in MATLAB with save(FILE, ..., '-v7')") from None
    except (OSError, ValueError, TypeError) as err:
        raise AnalysisError(f"{path}: not a readable .mat file ({err})") from None
    names = sorted(k for k in mat if not k.startswith("__"))
    missing = sorted({"t", signal} - set(names))
    if missing:
        raise AnalysisError(f"{path}: missing variables {missing}; it has {names}")
    arrays = {"t": _vector(path, "t", mat["t"]), signal: mat[signal]}
    for name in ("agent_names", "trial_labels"):
        if name in mat:
            arrays[name] = np.array(_strings(path, name, mat[name]))
    for name in ("target_force_n", "trial_index", "failed"):
        if name in mat:
            arrays[name] = _vector(path, name, mat[name])
    if "target_force_n" in arrays:
        if arrays["target_force_n"].size != 1:
            raise AnalysisError(f"{path}: variable 'target_force_n' must be a scalar, got "
                                f"shape {mat['target_force_n'].shape}")
        arrays["target_force_n"] = arrays["target_force_n"][0]
    return arrays


def _vector(path: Path, name: str, value: np.ndarray) -> np.ndarray:
    """A MATLAB vector (1, n) or (n, 1) as shape (n,)."""
    value = np.asarray(value)
    if value.dtype.kind not in "biuf" or sum(d > 1 for d in value.shape) > 1:
        raise AnalysisError(f"{path}: variable {name!r} must be a numeric vector, got "
                            f"{value.dtype} of shape {value.shape}")
    return value.reshape(-1)


def _strings(path: Path, name: str, value: np.ndarray) -> list[str]:
    """Names from a cell array of char vectors or a char matrix (rows padded with blanks)."""
    value = np.asarray(value)
    if value.dtype.kind == "U":
        return [str(s).rstrip() for s in value.reshape(-1)]
    if value.dtype == object and all(np.asarray(c).dtype.kind == "U" and np.asarray(c).size == 1
                                     for c in value.reshape(-1)):
        return [str(np.asarray(c).reshape(-1)[0]) for c in value.reshape(-1)]
    raise AnalysisError(f"{path}: variable {name!r} must be a cell array of char vectors "
                        f"or a char matrix, got {value.dtype} of shape {value.shape}")


def _from_arrays(path: Path, signal: str, arrays: dict[str, np.ndarray]) -> ForceData:
    """A `ForceData` from the arrays of an NPZ or a .mat file, without its failed trials."""
    force = arrays[signal]
    if force.ndim != 3:
        raise AnalysisError(f"{path}: array {signal!r} must have shape (ntrial, nstep, "
                            f"nagent), got {force.shape}")
    _check_layout(path, signal, force.shape, np.size(arrays["t"]))
    ntrial, _, nagent = force.shape
    for name in ("trial_index", "failed", "trial_labels"):
        if name in arrays and np.shape(arrays[name]) != (ntrial,):
            raise AnalysisError(f"{path}: array {name!r} must have shape ({ntrial},) like the "
                                f"trials of {signal!r}, got {np.shape(arrays[name])}")
    ids = tuple(int(i) for i in arrays.get("trial_index", np.arange(ntrial)))
    failed = np.asarray(arrays.get("failed", np.zeros(ntrial, dtype=bool)), dtype=bool)
    excluded = tuple(f"trial {ids[k]} failed in simulation (array 'failed'): left out"
                     for k in np.flatnonzero(failed))
    if failed.all():
        raise AnalysisError(f"{path}: every trial failed in simulation (array 'failed')")
    names = arrays.get("agent_names", np.array([f"f{i}" for i in range(nagent)]))
    target = arrays.get("target_force_n")
    labels = arrays.get("trial_labels")
    return ForceData(t=np.asarray(arrays["t"], dtype=np.float64),
                     force=np.asarray(force[~failed], dtype=np.float64),
                     agent_names=tuple(str(n) for n in names),
                     trial_ids=tuple(i for i, bad in zip(ids, failed, strict=True) if not bad),
                     target_force_n=None if target is None else float(target),
                     source=f"{path} [{signal}]", excluded=excluded,
                     trial_labels=None if labels is None
                     else tuple(str(n) for n, bad in zip(labels, failed, strict=True) if not bad))
