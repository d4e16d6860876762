"""The one validation style of every settings type: an error naming key, range and value.

Each settings type (the law's sections in `controllers.settings`, the
apparatus's `ApparatusParams`, the analyses' settings, the config's own
sections) checks itself in ``__post_init__`` with these helpers, so that a bad
value gives one line: ``section.key: must be ALLOWED, got VALUE``, or
``key must be ALLOWED, got VALUE`` for a type used outside a configuration.
The configuration qualifies the latter with its section (`CheckError.within`).
Here, at the lowest floor, so that every owner can import it (no ipms_mj, no
MuJoCo).
"""

from __future__ import annotations

import enum
import math
from typing import Any, NoReturn, TypeVar

import numpy as np

_Choice = TypeVar("_Choice", bound=enum.Enum)


def _message(section: str | None, key: str, allowed: str, got: Any) -> str:
    if section:
        return f"{section}.{key}: must be {allowed}, got {got!r}"
    return f"{key} must be {allowed}, got {got!r}"


class CheckError(ValueError):
    """A value out of range: the message names the key, the allowed range and the value.

    Args:
      message: a free-form message; None builds it from the fields.
      section: the config section of the key, or None outside a configuration.
      key: the field's name.
      allowed: what it must be ("a finite number > 0").
      got: the value given.
    """

    def __init__(self, message: str | None = None, *, section: str | None = None,
                 key: str | None = None, allowed: str | None = None, got: Any = None):
        if message is None:
            message = _message(section, key or "?", allowed or "?", got)
        super().__init__(message)
        self.section, self.key, self.allowed, self.got = section, key, allowed, got

    def within(self, section: str) -> CheckError:
        """This error as a `ConfigError` of config section `section`.

        A field's error without a section gains it (``key must be`` becomes
        ``section.key: must be``); any other error is returned unchanged.
        """
        if self.section is not None or self.key is None:
            return self
        return ConfigError(section=section, key=self.key, allowed=self.allowed, got=self.got)


class ConfigError(CheckError):
    """A configuration value is missing, unknown or out of range."""


def fail(key: str, allowed: str, got: Any, *, section: str | None = None,
         error: type[CheckError] = ConfigError) -> NoReturn:
    """Raise `error` naming ``section.key``, the allowed range and the value got."""
    raise error(section=section, key=key, allowed=allowed, got=got)


def _real(value: Any) -> float | None:
    """`value` as a float if it is a real number (not a bool or a string), else None."""
    if isinstance(value, (bool, str, bytes)):
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def finite(key: str, value: Any, *, section: str | None = None,
           error: type[CheckError] = ConfigError) -> float:
    """`value` as a float if it is a finite number."""
    number = _real(value)
    if number is None or not math.isfinite(number):
        fail(key, "a finite number", value, section=section, error=error)
    return number


def _at_most(most: float) -> str:
    return "" if most == math.inf else f" and <= {most:g}"


def positive(key: str, value: Any, *, section: str | None = None,
             error: type[CheckError] = ConfigError, most: float = math.inf) -> float:
    """`value` as a float if it is a finite number > 0 (and <= `most`)."""
    number = _real(value)
    if number is None or not (math.isfinite(number) and 0 < number <= most):
        fail(key, f"a finite number > 0{_at_most(most)}", value, section=section, error=error)
    return number


def nonnegative(key: str, value: Any, *, section: str | None = None,
                error: type[CheckError] = ConfigError, most: float = math.inf) -> float:
    """`value` as a float if it is a finite number >= 0 (and <= `most`)."""
    number = _real(value)
    if number is None or not (math.isfinite(number) and 0 <= number <= most):
        fail(key, f"a finite number >= 0{_at_most(most)}", value, section=section, error=error)
    return number


def choice(kind: type[_Choice], key: str, value: Any, *, section: str | None = None,
              error: type[CheckError] = ConfigError) -> _Choice:
    """The member of the enum `kind` for `value` (a member or its value string)."""
    try:
        return kind(value)
    except ValueError:
        allowed = [member.value for member in kind]
        fail(key, f"one of {allowed}", value, section=section, error=error)


def flag(key: str, value: Any, *, section: str | None = None,
         error: type[CheckError] = ConfigError) -> bool:
    """`value` if it is True or False."""
    if not isinstance(value, bool):
        fail(key, "True or False", value, section=section, error=error)
    return value


def matrix(key: str, value: Any, shape: tuple[int, int] | None = None, *,
           section: str | None = None, error: type[CheckError] = ConfigError) -> np.ndarray:
    """`value` as a finite float matrix, of `shape` if given (else any 2-D)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        fail(key, "a matrix of numbers", value, section=section, error=error)
    if arr.ndim != 2 or (shape is not None and arr.shape != shape):
        want = f"a {shape[0]}x{shape[1]} matrix" if shape else "a square matrix"
        fail(key, want, value, section=section, error=error)
    if not np.all(np.isfinite(arr)):
        fail(key, "finite", value, section=section, error=error)
    return arr


def spd(key: str, value: Any, *, semi: bool = False, section: str | None = None,
        error: type[CheckError] = ConfigError) -> np.ndarray:
    """`value` as a symmetric positive-definite (semi-definite if `semi`) matrix."""
    arr = matrix(key, value, section=section, error=error)
    if arr.shape[0] != arr.shape[1]:
        fail(key, "a square matrix", value, section=section, error=error)
    if not np.allclose(arr, arr.T, rtol=0, atol=1e-12 * max(1.0, np.abs(arr).max())):
        fail(key, "symmetric", value, section=section, error=error)
    eig_min = float(np.linalg.eigvalsh(arr).min())
    if (eig_min < 0) if semi else (eig_min <= 0):
        kind = "positive semi-definite" if semi else "positive definite"
        fail(key, f"{kind} (smallest eigenvalue {eig_min:.3g})", value, section=section,
             error=error)
    return arr


def floats(key: str, value: Any, n: int, *, section: str | None = None,
           error: type[CheckError] = ConfigError) -> tuple[float, ...]:
    """`value` as a tuple of `n` finite floats."""
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        fail(key, f"{n} finite numbers", value, section=section, error=error)
    if len(out) != n or not all(math.isfinite(v) for v in out):
        fail(key, f"{n} finite numbers", value, section=section, error=error)
    return out
