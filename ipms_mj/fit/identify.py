"""Which fitted parameters the data identifies: flat directions, correlations, SEs.

A parameter is flagged as not identified when any of:

- it loads (|component| > `LOADING`) on a flat direction of the weighted
  Jacobian J: a right-singular vector whose singular value is below `FLAT`
  times the largest (the statistics barely change along it);
- its estimate correlates with another's beyond `CORRELATION` in absolute value;
- its SE in free (log) coordinates exceeds `RELATIVE_SE`: the data cannot tell
  the value from e times or 1/e times it.
"""

from __future__ import annotations

import numpy as np

from ipms_mj import analysis

FLAT = 1e-3
"""Singular value ratio below which a direction counts as flat."""
LOADING = 0.3
"""Component of a parameter on a flat direction that flags it."""
CORRELATION = 0.99
"""|correlation| between two estimates that flags both."""
RELATIVE_SE = 1.0
"""SE in log coordinates (a factor e) that flags a parameter."""
ZERO_COLUMN = 1e-10
"""A Jacobian column below this times the largest is zero: the statistics ignore it."""


def correlation(cov: np.ndarray) -> np.ndarray:
    """(P, P) correlation matrix of a covariance (0 where a variance is 0)."""
    sd = np.sqrt(np.diag(cov))
    scale = np.where(sd > 0, sd, np.inf)
    return cov / np.outer(scale, scale) + np.diag(sd == 0).astype(float)


def flags(params, jac: np.ndarray, cov: np.ndarray) -> dict[str, tuple[bool, str]]:
    """{key: (identified, reason)} per parameter, from the weighted Jacobian and covariance."""
    owner = np.repeat(np.arange(len(params)), [p.size for p in params])
    norms = np.linalg.norm(jac, axis=0)
    _, sv, vt = np.linalg.svd(jac / np.where(norms > 0, norms, 1.0), full_matrices=False)
    reasons: list[list[str]] = [[] for _ in params]
    for s, v in zip(sv, vt, strict=True):
        if s < FLAT * sv[0]:
            for j in np.flatnonzero(np.abs(v) > LOADING):
                reasons[owner[j]].append(f"on a flat direction (singular value ratio "
                                         f"{s / sv[0]:.1e})")
    corr = correlation(cov)
    for a in range(len(owner)):
        for b in range(len(owner)):
            if owner[a] != owner[b] and abs(corr[a, b]) > CORRELATION:
                reasons[owner[a]].append(f"correlation {corr[a, b]:+.3f} with "
                                         f"{params[owner[b]].key}")
    se = np.sqrt(np.diag(cov))
    for j in np.flatnonzero(se > RELATIVE_SE):
        reasons[owner[j]].append(f"SE {se[j]:.2g} in log coordinates (> {RELATIVE_SE:g})")
    return {p.key: (not r, "; ".join(dict.fromkeys(r)) or "ok")
            for p, r in zip(params, reasons, strict=True)}


def check_columns(params, jac: np.ndarray) -> None:
    """Fail naming a parameter whose Jacobian column `jac[:, j]` is zero.

    Raises:
      AnalysisError: ``--params: KEY does not change any statistic ...``.
    """
    owner = np.repeat(np.arange(len(params)), [p.size for p in params])
    norms = np.linalg.norm(jac, axis=0)
    for j in np.flatnonzero(norms <= ZERO_COLUMN * max(norms.max(), 1e-300)):
        raise analysis.AnalysisError(
            f"--params: {params[owner[j]].key} does not change any statistic of this "
            "configuration (not identifiable from these data)")
