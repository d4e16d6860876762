"""Sharing ratios s of each trial (model.md section 6), consistent with the task targets.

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

import numpy as np

from controllers.feasible import ShareConstraints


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
