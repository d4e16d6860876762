"""Sharing ratios s of each trial (model.md section 6), and their config section."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from controllers import checks

PAPER_SHARE_COVARIANCE = (
    (0.0242, 0.0038, -0.0069, -0.0106),
    (0.0038, 0.0217, -0.0072, -0.0087),
    (-0.0069, -0.0072, 0.0270, -0.0015),
    (-0.0106, -0.0087, -0.0015, 0.0335),
)
"""C_m of model.md section 6."""

SHARE_SUM_TOLERANCE = 1e-3
"""|sum(s) - 1| allowed for fixed shares before they are normalised: published
shares are printed to 4 decimals (the representative trial's sum to 0.9999)."""


@dataclasses.dataclass(frozen=True)
class SharesConfig:
    """Sharing ratios s, model.md section 6.

    Attributes:
      fixed: if non-empty, every trial uses these N shares (each in [0, 1],
        sum 1 within `SHARE_SUM_TOLERANCE`, then normalised to sum exactly 1).
        If empty, shares are drawn per trial: N(1/N, covariance) truncated to
        [0, 1]^N by rejection, then normalised to sum 1.
      covariance: C_m, N x N, symmetric positive definite. The default is the
        paper's C_m, for N = 4 only: with another number of agents it must be
        set (even with fixed shares), or the config is refused naming it.
      max_draws: rejection-sampling attempts per trial before giving up.
    """

    SECTION: ClassVar[str] = "shares"
    fixed: tuple[float, ...] = ()
    covariance: tuple[tuple[float, ...], ...] = PAPER_SHARE_COVARIANCE
    max_draws: int = 10_000

    def __post_init__(self):
        s = self.SECTION
        fixed = np.array(self.fixed, dtype=float)
        if fixed.size:
            if fixed.ndim != 1 or not np.all((fixed >= 0) & (fixed <= 1)):
                checks.fail("fixed", "shares each in [0, 1]", list(self.fixed), section=s)
            if abs(fixed.sum() - 1.0) > SHARE_SUM_TOLERANCE:
                checks.fail("fixed", f"shares summing to 1 (+- {SHARE_SUM_TOLERANCE:g})",
                            list(self.fixed), section=s)
        checks.matrix("covariance", self.covariance, section=s)
        checks.spd("covariance", self.covariance, section=s)
        if self.max_draws < 1:
            checks.fail("max_draws", "an integer >= 1", self.max_draws, section=s)


class SharesError(RuntimeError):
    """Rejection sampling found no share vector inside [0, 1]^N."""


def fixed(values, ntrial: int) -> np.ndarray:
    """The same shares for every trial, normalised to sum 1: (ntrial, N)."""
    s = np.asarray(values, dtype=float)
    return np.tile(s / s.sum(), (ntrial, 1))


def sample(rng: np.random.Generator, covariance: np.ndarray, *, max_draws: int) -> np.ndarray:
    """One trial's shares: N(1/N, C_m) truncated to [0, 1]^N by rejection, normalised.

    Args:
      rng: the trial's shares generator.
      covariance: (N, N) C_m.
      max_draws: attempts before giving up.

    Returns:
      (N,) shares summing to 1.

    Raises:
      SharesError: if no draw of max_draws fell inside [0, 1]^N.
    """
    n = covariance.shape[0]
    chol = np.linalg.cholesky(covariance)
    for _ in range(max_draws):
        s = 1.0 / n + chol @ rng.standard_normal(n)
        if np.all((s >= 0.0) & (s <= 1.0)):
            return s / s.sum()
    raise SharesError(f"shares.max_draws = {max_draws} draws of N(1/N, shares.covariance) "
                      "all fell outside [0, 1]^N; raise shares.max_draws or shrink the covariance")
