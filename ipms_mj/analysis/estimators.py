"""Estimators of model inputs from force data (model.md sections 2 and 6)."""

from __future__ import annotations

import numpy as np

from ipms_mj.analysis.deviations import Deviations, covariance, trial_means
from ipms_mj.analysis.errors import AnalysisError, check_min_trials


def estimate_c_m(x: np.ndarray) -> np.ndarray:
    """C_m: within-trial covariance of the finger forces, averaged over trials.

    C_m = (1/K) sum_k cov_j(F[k, j, :]), each with ddof = 1: the covariance of
    deviations from each trial's mean with dof K (nstep - 1). It is in N^2,
    though the model uses C_m as the covariance of (unitless) sharing ratios;
    see `estimate_share_covariance` and docs/analysis.md.

    Args:
      x: (ntrial, nstep, nagent) forces in the steady-state window, N.

    Returns:
      (nagent, nagent) C_m, N^2.
    """
    return covariance(x, Deviations.WITHIN_TRIAL)


def estimate_r(x: np.ndarray) -> tuple[float, np.ndarray]:
    """R: variance of each finger's force within a trial, averaged over trials.

    R_i = (1/K) sum_k var_j(F[k, j, i]) (ddof = 1); R = mean_i R_i.

    Args:
      x: (ntrial, nstep, nagent) forces in the transient window, N.

    Returns:
      (R, R_i): R in N^2 and (nagent,) per-finger R_i, N^2.
    """
    per_finger = np.diag(covariance(x, Deviations.WITHIN_TRIAL)).copy()
    return float(per_finger.mean()), per_finger


def estimate_share_covariance(x: np.ndarray) -> np.ndarray:
    """Across-trial covariance of the sharing ratios, the inverse of model.md section 6.

    s[k, i] = mean_j F[k, j, i] / sum_i mean_j F[k, j, i]; returns cov_k(s) with
    ddof = 1. For simulated batches it recovers the C_m the shares were drawn
    with, up to the truncation to [0, 1] and the renormalisation.

    Args:
      x: (ntrial, nstep, nagent) forces in the steady-state window, N.

    Returns:
      (nagent, nagent) covariance of the shares, unitless.

    Raises:
      AnalysisError: with fewer than 2 trials, or a trial whose total mean
        force is not positive.
    """
    return share_covariance(trial_means(x))


def share_covariance(mean_n: np.ndarray) -> np.ndarray:
    """`estimate_share_covariance` from each trial's mean force.

    Args:
      mean_n: (ntrial, nagent) each trial's mean force over the steady window, N.

    Returns:
      (nagent, nagent) covariance of the shares, unitless.

    Raises:
      AnalysisError: with fewer than 2 trials, or a trial whose total mean
        force is not positive.
    """
    check_min_trials(mean_n.shape[0], 2, "the share covariance")
    total = mean_n.sum(axis=1, keepdims=True)
    if not (total > 0).all():
        k = int(np.flatnonzero(total[:, 0] <= 0)[0])
        raise AnalysisError(
            f"shares need a positive total force; trial {k} has total mean force "
            f"{total[k, 0]:.6g} N"
        )
    return np.cov(mean_n / total, rowvar=False, ddof=1)
