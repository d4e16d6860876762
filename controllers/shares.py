"""Sharing ratios s of each trial (model.md section 6), their config section; feasible shares.

With a task Jacobian beyond the total (`task.jacobian`), only shares on the
feasible set C s = d (`controllers.feasible`) let the team meet every target
at its shares. Fixed shares must lie on it (within the sum's tolerance) and
are projected onto it; a sampled draw (N(1/N, C_m) inside [0, 1]^N,
normalised) is moved to the nearest feasible point in the metric of C_m,
s <- s - C_m C^T (C C_m C^T)^-1 (C s - d) (for a Gaussian draw, exactly
the Gaussian conditioned on the feasible set), and redrawn if that leaves
[0, 1]^N. With J = 1_N^T every normalised draw is feasible: unchanged.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from controllers import checks
from controllers.feasible import ShareConstraints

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


def fixed(values, ntrial: int, feasible: ShareConstraints | None = None) -> np.ndarray:
    """The same shares for every trial, normalised to sum 1 (and made feasible): (ntrial, N)."""
    s = np.asarray(values, dtype=float)
    s = s / s.sum()
    if feasible is not None:
        s = feasible.project(s, np.eye(len(s)))
    return np.tile(s, (ntrial, 1))


def sample(rng: np.random.Generator, covariance: np.ndarray, *, max_draws: int,
           feasible: ShareConstraints | None = None) -> np.ndarray:
    """One trial's shares: N(1/N, C_m) truncated to [0, 1]^N by rejection, normalised.

    Args:
      rng: the trial's shares generator.
      covariance: (N, N) C_m.
      max_draws: attempts before giving up.
      feasible: the feasible set the normalised draw is projected onto (module
        docstring), or None (J = 1^T).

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
            s = s / s.sum()
            if feasible is None:
                return s
            s = feasible.project(s, covariance)
            if np.all((s >= 0.0) & (s <= 1.0)):
                return s
    raise SharesError(f"shares.max_draws = {max_draws} draws of N(1/N, shares.covariance) "
                      "all fell outside [0, 1]^N; raise shares.max_draws or shrink the covariance")
