"""The one error type of the analyses, and the checks that raise it.

Every check names the argument (or file, or column), the allowed range and the
value it got, so a user can fix the input without reading the code.
"""

from __future__ import annotations

import enum
from typing import TypeVar

import numpy as np

from controllers import checks

_Choice = TypeVar("_Choice", bound=enum.Enum)


class AnalysisError(checks.CheckError):
    """Input the analyses cannot use: bad shape, NaN, a window outside the data, ...

    A `controllers.checks.CheckError`: the analyses' settings are checked by
    the same helpers as every settings type (a field's error names the field).
    """


def check_force(force: np.ndarray, *, name: str = "force") -> np.ndarray:
    """Return `force` as a float array after checking its shape and values.

    Args:
      force: (ntrial, nstep, nagent) finger forces, N.
      name: what to call the array in messages.

    Returns:
      The same data as a float64 array (no copy when it already is one).

    Raises:
      AnalysisError: if it is not 3-D, is empty, or holds NaN or inf (the
        message names the first bad trial, sample and finger).
    """
    force = np.asarray(force, dtype=np.float64)
    if force.ndim != 3:
        raise AnalysisError(
            f"{name} must have shape (ntrial, nstep, nagent), got shape {force.shape}"
        )
    if min(force.shape) == 0:
        raise AnalysisError(f"{name} must not be empty, got shape {force.shape}")
    bad = ~np.isfinite(force)
    if bad.any():
        trial, step, agent = np.argwhere(bad)[0]
        raise AnalysisError(
            f"{name} must be finite; {int(bad.sum())} samples are not, the first at "
            f"trial {trial}, sample {step}, finger {agent}: {force[trial, step, agent]}"
        )
    return force


def check_time(t: np.ndarray, nstep: int, *, name: str = "t") -> float:
    """Check a time base and return its sampling rate.

    Args:
      t: (nstep,) sample times, s: finite, increasing and uniform to 1 % of a
        sampling interval (a non-uniform base is an error, never resampled).
      nstep: the number of samples the force array has.
      name: what to call the array in messages.

    Returns:
      The sampling rate, Hz.

    Raises:
      AnalysisError: if `t` has the wrong length, fewer than 2 samples, is not
        finite, not increasing or not uniform.
    """
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1 or len(t) != nstep:
        raise AnalysisError(f"{name} must have shape ({nstep},) like the forces, got {t.shape}")
    if nstep < 2:
        raise AnalysisError(f"{name} must have at least 2 samples, got {nstep}")
    if not np.isfinite(t).all():
        raise AnalysisError(f"{name} must be finite, got NaN/inf at sample "
                            f"{int(np.flatnonzero(~np.isfinite(t))[0])}")
    dt = np.diff(t)
    # Uniform sampling: dt_k = (t[-1] - t[0]) / (nstep - 1) for every k, to 1 %.
    dt_mean = (t[-1] - t[0]) / (nstep - 1)
    worst = int(np.argmax(np.abs(dt - dt_mean)))
    if dt_mean <= 0 or abs(dt[worst] - dt_mean) > 0.01 * dt_mean:
        raise AnalysisError(
            f"{name} must be increasing and uniform (every step within 1 % of the mean "
            f"step {dt_mean:.6g} s); step {worst} ({t[worst]:.6g} s to {t[worst + 1]:.6g} s) "
            f"is {dt[worst]:.6g} s"
        )
    return float(1.0 / dt_mean)


def check_min_trials(ntrial: int, need: int, what: str) -> None:
    """Raise unless there are at least `need` trials for the statistic `what`."""
    if ntrial < need:
        raise AnalysisError(f"{what} needs at least {need} trials (ntrial >= {need}), got {ntrial}")


def check_choice(kind: type[_Choice], value: _Choice | str, *, name: str) -> _Choice:
    """The `kind` member for `value` (a member or its value string).

    Raises:
      AnalysisError: naming the argument and the allowed values.
    """
    return checks.choice(kind, name, value, error=AnalysisError)


def check_finite(value: float, *, name: str, positive: bool = False) -> float:
    """`value` as a float, if it is finite (and > 0 when `positive`).

    Raises:
      AnalysisError: naming the argument, the allowed range and the value.
    """
    check = checks.positive if positive else checks.finite
    return check(name, value, error=AnalysisError)
