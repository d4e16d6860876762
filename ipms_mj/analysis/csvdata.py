"""Reading a long-form CSV of finger forces (the CSV part of `ipms_mj.analysis.load_forces`).

The format (docs/lab-data.md section 1): a header, then one row per sample of
one trial, with a trial column (integer or text labels), a time column (s)
and force columns (N). The trial and time columns are the ones named (``--trial-column``,
``--time-column``), else the one header cell that is a common spelling
(`TRIAL_SPELLINGS`, `TIME_SPELLINGS`, any case). The separator is the one of
comma, semicolon and tab that occurs most often in the header line. Force
columns are either every other column, or, when every other column is named
``SIGNAL.FINGER`` (what ``ipms-mj export --signals a,b`` writes), those of one
signal. ``fingers`` chooses and orders them (other columns are never parsed,
so they may hold anything); without it their number must be ``nagent``.
"""

from __future__ import annotations

import csv
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ipms_mj.analysis.errors import AnalysisError, check_time

TRIAL_COLUMN = "trial"
TIME_COLUMN = "time"
TIME_SPELLINGS = (TIME_COLUMN, "time_s", "t", "t_s", "time (s)", "time [s]")
"""Header cells taken for the time column (s) when no ``--time-column`` names it; any case."""
TRIAL_SPELLINGS = (TRIAL_COLUMN, "trial_index", "trial_id", "trial_no", "trial_nr",
                   "trial_number")
"""Header cells taken for the trial column when no ``--trial-column`` names it; any case."""
SEPARATORS = (",", ";", "\t")
"""Candidate separators, in order of preference when the header has equal counts."""
LARGEST_LABEL = 2**53
"""Largest integer trial label (in magnitude): float64 holds every integer up to it exactly."""
ENCODING = "utf-8-sig"
"""Text encoding of a CSV (a byte-order mark, as spreadsheets write, is skipped)."""


def read_csv(path: Path, *, signal: str, fingers: Sequence[str] | None,
             nagent: int | None = None, time_column: str | None = None,
             trial_column: str | None = None) -> dict:
    """The columns of a long-form CSV, grouped by trial.

    Args:
      path: the file.
      signal: which ``SIGNAL.FINGER`` columns to read; for a CSV without such
        names it must be "force".
      fingers: the finger columns to read, in this order; None for all.
      nagent: without `fingers`, the number of finger columns required (the
        config's agents); None: any.
      time_column: the column of the times, s; None: the one `TIME_SPELLINGS` cell.
      trial_column: the column of the trial labels; None: the one `TRIAL_SPELLINGS` cell.

    Returns:
      Keyword arguments of `ForceData`: ``t`` (nstep,) s, ``force`` (ntrial,
      nstep, nagent) N, ``agent_names``, ``trial_ids``, ``trial_labels`` (None
      when the labels are integers, else the text labels with ids 0, 1, ... in
      order of first appearance), ``time_column``, ``trial_column`` and ``source``.

    Raises:
      AnalysisError: naming the file and the column, line or flag.
    """
    try:
        with path.open(newline="", encoding=ENCODING) as handle:
            first = handle.readline()
    except UnicodeDecodeError as err:
        raise AnalysisError(f"{path}: not UTF-8 text ({err.reason} at byte {err.start})") from None
    sep = max(SEPARATORS, key=first.count)
    header = [c.strip() for c in next(csv.reader([first], delimiter=sep), [])]
    if len(set(header)) != len(header):
        raise AnalysisError(f"{path}: repeated column names in the header {header}")
    trial_col = _find_column(path, header, trial_column, TRIAL_SPELLINGS, "--trial-column")
    time_col = _find_column(path, header, time_column, TIME_SPELLINGS, "--time-column")
    if trial_col == time_col:
        raise AnalysisError(f"{path}: the trial and time columns must differ, both are "
                            f"{trial_col!r}")
    columns, names = _force_columns(path, header, (trial_col, time_col), signal=signal,
                                    fingers=fingers, nagent=nagent)
    numeric = [header.index(time_col), *columns]
    try:
        with warnings.catch_warnings():  # numpy's note on blank lines (skipped): not the user's
            warnings.simplefilter("ignore", UserWarning)
            data = np.loadtxt(path, delimiter=sep, skiprows=1, ndmin=2, dtype=np.float64,
                              usecols=numeric, quotechar='"', encoding=ENCODING)
            labels = np.loadtxt(path, delimiter=sep, skiprows=1, ndmin=1, dtype=str,
                                usecols=header.index(trial_col), quotechar='"',
                                encoding=ENCODING)
    except ValueError as err:
        where = _first_bad_cell(path, sep, header, numeric, fingers is not None)
        raise AnalysisError(f"{path}: {where or err}") from err
    if data.shape[0] == 0:
        raise AnalysisError(f"{path}: no data rows")
    bad = ~np.isfinite(data)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise AnalysisError(f"{path}: column {header[numeric[col]]!r} must be finite, got "
                            f"{data[row, col]} at line {row + 2}")
    ids, labels_out, trial = _trial_numbers(path, trial_col, np.char.strip(labels))
    order = np.argsort(trial, kind="stable")  # group the trials, keep each one's row order
    _check_no_restart(path, time_col, data[order, 0], trial[order], order=order, ids=ids,
                      labels=labels_out)
    counts = np.bincount(trial)
    if (counts != counts[0]).any():
        k = int(np.flatnonzero(counts != counts[0])[0])
        raise AnalysisError(f"{path}: every trial must have the same samples; trial "
                            f"{_name(ids, labels_out, 0)} has {counts[0]} rows, trial "
                            f"{_name(ids, labels_out, k)} has {counts[k]}")
    rows = data[order].reshape(len(ids), counts[0], len(numeric))
    times = rows[:, :, 0]
    for k in range(len(ids)):
        check_time(times[k], counts[0],
                   name=f"{path}: column {time_col!r} of trial {_name(ids, labels_out, k)}")
    dt = (times[0, -1] - times[0, 0]) / (counts[0] - 1)
    off = np.abs(times - times[0])
    if (off > 0.01 * dt).any():
        k, j = np.argwhere(off > 0.01 * dt)[0]
        raise AnalysisError(
            f"{path}: every trial must share one time base (to 1 % of the {dt:.6g} s step); "
            f"trial {_name(ids, labels_out, k)} has time {times[k, j]:.9g} s at its sample "
            f"{j}, trial {_name(ids, labels_out, 0)} has {times[0, j]:.9g} s")
    return {"t": times[0].copy(), "force": np.ascontiguousarray(rows[:, :, 1:]),
            "agent_names": tuple(names), "trial_ids": ids, "trial_labels": labels_out,
            "time_column": time_col, "trial_column": trial_col,
            "source": str(path) if signal == "force" else f"{path} [{signal}]"}


def _check_no_restart(path: Path, column: str, times: np.ndarray, trial: np.ndarray, *,
                      order: np.ndarray, ids: tuple[int, ...],
                      labels: tuple[str, ...] | None) -> None:
    """Raise if a trial's times (grouped by trial, in file order) go back: a label of two trials.

    Args:
      path: the file, for the message.
      column: its time column, for the message.
      times: each row's time, s, grouped by trial.
      trial: each row's trial number, grouped likewise.
      order: each grouped row's row in the file (0: the first data line).
      ids: the trials' ids, for the message.
      labels: their text labels (or None), for the message.
    """
    back = np.flatnonzero((np.diff(times) < 0) & (trial[1:] == trial[:-1]))
    if not len(back):
        return
    j = int(back[0])
    k = int(trial[j])
    runs = 1 + int(np.count_nonzero(trial[back] == k))
    raise AnalysisError(
        f"{path}: column {column!r} of trial {_name(ids, labels, k)} goes back from "
        f"{times[j]:.9g} s to {times[j + 1]:.9g} s at line {int(order[j + 1]) + 2}: the label "
        f"seems to hold {runs} trials (of several subject pairs?); give each trial its own "
        "label (e.g. join the pair and the trial, 'P01-1'), or keep one pair's rows per file")


def _find_column(path: Path, header: list[str], given: str | None,
                 spellings: Sequence[str], flag: str) -> str:
    """The column `given` (by `flag`), else the one header cell among `spellings`, any case."""
    if given is not None:
        if given not in header:
            raise AnalysisError(f"{path}: {flag} {given}: no such column; the header is "
                                f"{header}")
        return given
    found = [c for c in header if c.lower() in spellings]
    if len(found) == 1:
        return found[0]
    if found:
        raise AnalysisError(f"{path}: columns {found} could each be the {spellings[0]} column; "
                            f"choose one with {flag} COL")
    raise AnalysisError(f"{path}: missing column {spellings[0]!r} (or another spelling: "
                        f"{', '.join(spellings[1:])}; any case); the header is {header}; "
                        f"name it with {flag} COL")


def _force_columns(path: Path, header: list[str], layout: tuple[str, str], *, signal: str,
                   fingers: Sequence[str] | None,
                   nagent: int | None) -> tuple[list[int], list[str]]:
    """Header positions of the force columns and the fingers' names.

    `layout` is (trial column, time column); without `fingers`, the force
    columns must number `nagent` (unless None).
    """
    others = [c for c in header if c not in layout]
    besides = f"besides {layout[0]!r} and {layout[1]!r}"
    if not others:
        raise AnalysisError(f"{path}: no finger columns {besides}; the header is {header}")
    grouped = all("." in c for c in others)
    if grouped:
        signals = sorted({c.split(".", 1)[0] for c in others})
        if signal not in signals:
            raise AnalysisError(f"{path}: --signal {signal!r}: no columns {signal}.FINGER; "
                                f"the file's signals are {signals}")
        available = {c.split(".", 1)[1]: header.index(c) for c in others
                     if c.split(".", 1)[0] == signal}
    elif signal != "force":
        raise AnalysisError(f"{path}: --signal {signal!r}: this CSV holds one signal (its "
                            "columns are not named SIGNAL.FINGER, e.g. measured.index); "
                            f"the header is {header}")
    else:
        available = {c: header.index(c) for c in others}
    if fingers is None:
        check_count(path, list(available), nagent,
                    what=f"columns {besides}" if not grouped else f"{signal}.FINGER columns")
    names = list(available) if fingers is None else list(fingers)
    check_fingers(path, names, list(available))
    return [available[n] for n in names], names


class FingerCountError(AnalysisError):
    """A lab file whose fingers, named without ``fingers``, are not the config's count.

    Attributes:
      found: the names of the fingers the file offers.
      nagent: the count they must have.
      what: how the message calls them ("columns besides 'trial' and 'time'").
      layout: a note on how the fingers were read (a .mat's axes), or "".
    """

    def __init__(self, path: Path | str, found: Sequence[str], nagent: int, *, what: str,
                 layout: str = ""):
        self.path, self.found, self.nagent, self.what = str(path), list(found), nagent, what
        self.layout = layout
        super().__init__(f"{self.head()}; name the finger columns, in the agents' order, "
                         f"with --fingers {','.join(['COL'] * nagent)}")

    def head(self) -> str:
        """The message without its remedy: what was found and what is needed."""
        shown = self.found if len(self.found) <= 12 else [*self.found[:3], "...",
                                                            self.found[-1]]
        return (f"{self.path}: {len(self.found)} {self.what}{self.layout}: {shown}, but "
                f"without --fingers a lab file must have {self.nagent} (the config's agents, "
                "agents.names)")


def check_count(path: Path | str, found: Sequence[str], nagent: int | None, *,
                what: str, layout: str = "") -> None:
    """Raise unless the `found` fingers (named without ``--fingers``) number `nagent`.

    Args:
      path: the file, for the message.
      found: the names of the fingers the file offers.
      nagent: the config's number of agents (``agents.names``); None: any number.
      what: how the message calls `found` ("columns besides 'trial' and 'time'").
      layout: a note on how the fingers were read, for the message.

    Raises:
      FingerCountError: if they are not `nagent`.
    """
    if nagent is not None and len(found) != nagent:
        raise FingerCountError(path, found, nagent, what=what, layout=layout)


def check_fingers(path: Path | str, chosen: Sequence[str], available: Sequence[str]) -> None:
    """Raise unless `chosen` (from ``--fingers``) are distinct names among `available`."""
    unknown = [n for n in chosen if n not in available]
    if unknown or len(set(chosen)) != len(chosen) or not chosen:
        raise AnalysisError(f"{path}: --fingers {','.join(chosen)}: must be distinct names "
                            f"among the file's fingers {list(available)}"
                            + (f"; unknown: {unknown}" if unknown else ""))


def _trial_numbers(path: Path, column: str, labels: np.ndarray) -> tuple:
    """Trial ids, text labels (or None) and each row's trial number 0..ntrial-1.

    Labels that are all numbers must be integers (sorted as numbers, the ids
    are the labels); any other labels are text, numbered in order of first
    appearance.
    """
    try:
        numbers = labels.astype(np.float64)
    except ValueError:
        names, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
        by_appearance = np.argsort(first)
        rank = np.argsort(by_appearance)  # each sorted name's place in order of appearance
        text = tuple(str(n) for n in names[by_appearance])
        return tuple(range(len(names))), text, rank[inverse]
    if not np.array_equal(numbers, np.round(numbers)):
        row = int(np.flatnonzero(numbers != np.round(numbers))[0])
        raise AnalysisError(f"{path}: column {column!r} must hold integers, got {numbers[row]} "
                            f"at line {row + 2} (or text labels such as 'S1T0')")
    if (np.abs(numbers) > LARGEST_LABEL).any():
        row = int(np.flatnonzero(np.abs(numbers) > LARGEST_LABEL)[0])
        raise AnalysisError(f"{path}: column {column!r} must hold integers within "
                            f"+-{LARGEST_LABEL} (2**53, exact as numbers), got {labels[row]} at "
                            f"line {row + 2}; write such labels as text (e.g. 'T{labels[row]}')")
    ids, inverse = np.unique(numbers, return_inverse=True)
    return tuple(int(i) for i in ids), None, inverse


def _name(ids: tuple[int, ...], labels: tuple[str, ...] | None, k: int) -> str:
    """How messages call the trial at position `k`."""
    return repr(labels[k]) if labels is not None else str(ids[k])


def _first_bad_cell(path: Path, sep: str, header: list[str], numeric: list[int],
                    fingers_given: bool) -> str | None:
    """Describe the first row of the wrong length or cell that is not a number."""
    with path.open(newline="", encoding=ENCODING) as handle:
        for line, row in enumerate(csv.reader(handle, delimiter=sep), start=1):
            if line == 1:
                continue
            if len(row) != len(header):
                return f"line {line} has {len(row)} fields, the header {len(header)}"
            for col in numeric:
                try:
                    float(row[col])
                except ValueError:
                    hint = _hint(row[col], col == numeric[0] or fingers_given)
                    return (f"column {header[col]!r} must hold numbers, got {row[col]!r} at "
                            f"line {line}{hint}")
    return None


def _hint(cell: str, chosen: bool) -> str:
    """Why a cell may not be a number: a decimal comma, or (unless `chosen`) not a finger."""
    try:
        float(cell.replace(",", "."))
    except ValueError:
        return "" if chosen else " (not a finger? choose the finger columns with --fingers)"
    return " (a decimal comma? write numbers with a decimal point)"
