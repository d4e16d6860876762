"""How well the data identify each fitted parameter: a grade, and the fit's p-value.

Each parameter is graded (docs/fit.md argues the thresholds) by its relative
SE (SE / value; for C_m the largest over its diagonal, the variances) and its
largest |correlation| with another parameter's coordinate:

- ``identified``: relative SE <= `IDENTIFIED_RELATIVE_SE` and |correlation|
  <= `IDENTIFIED_CORRELATION`;
- ``weak``: relative SE <= `WEAK_RELATIVE_SE` and |correlation| <=
  `WEAK_CORRELATION`;
- ``not identified``: otherwise, or when it loads (|component| > `LOADING`)
  on a flat direction of the column-normalised weighted Jacobian (singular
  value below `FLAT` times the largest: the statistics barely change along it).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import stats

from ipms_mj import analysis

IDENTIFIED_RELATIVE_SE = 0.2
"""Relative SE up to which a parameter is identified: a 95 % interval within +-40 %."""
WEAK_RELATIVE_SE = 0.5
"""Relative SE up to which it is weak: beyond, the 95 % interval reaches from about
zero to twice the value."""
IDENTIFIED_CORRELATION = 0.9
"""|correlation| up to which it is identified: beyond, its SE with the partner held
fixed is below sqrt(1 - 0.9^2) = 0.44 of its SE: the data pin a combination more
than each."""
WEAK_CORRELATION = 0.99
"""|correlation| up to which it is weak: beyond, the conditional SE is below 0.14 of
the SE: only the combination is determined."""
FLAT = 1e-3
"""Singular value ratio below which a direction counts as flat."""
LOADING = 0.3
"""Component of a parameter on a flat direction that makes it not identified."""
ZERO_COLUMN = 1e-10
"""A Jacobian column below this times the largest is zero: the statistics ignore it."""
IDENTIFIED, WEAK, NOT_IDENTIFIED = "identified", "weak", "not identified"


@dataclasses.dataclass(frozen=True)
class Grade:
    """How well one parameter is identified.

    Attributes:
      grade: `IDENTIFIED`, `WEAK` or `NOT_IDENTIFIED`.
      relative_se: SE / value (C_m: the largest over its diagonal).
      correlation: its largest |correlation| with another parameter (0 if alone).
      partner: that parameter's key, or None.
      why: what set the grade, for a person.
    """

    grade: str
    relative_se: float
    correlation: float
    partner: str | None
    why: str


def correlation(cov: np.ndarray) -> np.ndarray:
    """(P, P) correlation matrix of a covariance (0 where a variance is 0)."""
    sd = np.sqrt(np.diag(cov))
    scale = np.where(sd > 0, sd, np.inf)
    return cov / np.outer(scale, scale) + np.diag(sd == 0).astype(float)


def grades(params, relative_se: list[float], jac: np.ndarray,
           cov: np.ndarray) -> dict[str, Grade]:
    """{key: Grade} per parameter.

    Args:
      params: the fitted parameters (`ipms_mj.fit.params.Param`), P free coordinates.
      relative_se: each parameter's SE / value.
      jac: (nstat, P) weighted Jacobian in free coordinates.
      cov: (P, P) the free coordinates' covariance.
    """
    owner = np.repeat(np.arange(len(params)), [p.size for p in params])
    norms = np.linalg.norm(jac, axis=0)
    _, sv, vt = np.linalg.svd(jac / np.where(norms > 0, norms, 1.0), full_matrices=False)
    flat: list[str | None] = [None] * len(params)
    for s, v in zip(sv, vt, strict=True):
        for j in np.flatnonzero((np.abs(v) > LOADING) & (s < FLAT * sv[0])):
            flat[owner[j]] = f"on a flat direction (singular value ratio {s / sv[0]:.1e})"
    corr = np.abs(correlation(cov))
    out = {}
    for i, param in enumerate(params):
        others = corr[np.ix_(owner == i, owner != i)]
        rho = float(others.max()) if others.size else 0.0
        partner = (params[owner[owner != i][np.argmax(others.max(axis=0))]].key
                   if others.size else None)
        rel = float(relative_se[i])
        why = (f"relative SE {rel:.2g}"
               + (f", |correlation| {rho:.2f} with {partner}" if partner else ""))
        if flat[i] is not None:
            grade, why = NOT_IDENTIFIED, f"{flat[i]}; {why}"
        elif rel <= IDENTIFIED_RELATIVE_SE and rho <= IDENTIFIED_CORRELATION:
            grade = IDENTIFIED
        elif rel <= WEAK_RELATIVE_SE and rho <= WEAK_CORRELATION:
            grade = WEAK
        else:
            grade = NOT_IDENTIFIED
        out[param.key] = Grade(grade, rel, rho, partner, why)
    return out


def chi2_reference(jac: np.ndarray, corr: np.ndarray) -> tuple[float, float]:
    """Mean and variance of chi2 = sum r^2 at the fit if the model is right.

    The weighted residuals are r = -(I - H) e, H = J (J^T J)^-1 J^T, e ~ N(0, R)
    the statistics' standardised errors (R their correlation matrix), so chi2 =
    e^T (I - H) e: mean tr(M), variance 2 tr(M^2), M = (I - H) R. With R = I
    that is chi-square with nstat - P degrees of freedom.

    Args:
      jac: (nstat, P) weighted Jacobian.
      corr: (nstat, nstat) R.
    """
    hat = jac @ np.linalg.pinv(jac.T @ jac) @ jac.T
    m = (np.eye(len(hat)) - hat) @ corr
    return float(np.trace(m)), float(2.0 * np.sum(m * m.T))


def p_value(chi2: float, mean: float, variance: float) -> float:
    """P(chi2 or more | the model), chi2's law matched by a scaled chi-square.

    a * chi-square(nu) with the same mean and variance (Satterthwaite):
    a = variance / (2 mean), nu = 2 mean^2 / variance; with mean = nu and
    variance = 2 nu (uncorrelated statistics) it is chi-square(nu) itself.
    """
    scale, dof = variance / (2.0 * mean), 2.0 * mean ** 2 / variance
    return float(stats.chi2.sf(chi2 / scale, dof))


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
