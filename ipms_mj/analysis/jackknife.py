"""Sampling SDs of the two-task numbers (`two_task`): the jackknife over trials.

For a statistic theta of the steady window's covariance, theta_(k) is its
value without trial k and

    SD = sqrt( (K - 1) / K  sum_k (theta_(k) - mean_k theta_(k))^2 ).

Each leave-one-out covariance is a downdate, not a recomputation. Across
trials, with d_kj = x_kj - m_j the deviation of trial k from the across-trial
mean at sample j and D_k = sum_j d_kj d_kj^T:

    C_(k) = ( T (K - 1) C - K / (K - 1) D_k ) / ( T (K - 2) ),

since removing trial k lowers the scatter at sample j by K / (K - 1) d_kj d_kj^T;
for the trial means, with e_k = xbar_k - mean_k xbar_k:

    C_(k) = ( (K - 1) C - K / (K - 1) e_k e_k^T ) / (K - 2).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ipms_mj.analysis.errors import check_min_trials
from ipms_mj.analysis.two_task import between_persons, persons, task_jacobians
from ipms_mj.analysis.ucm import subspaces, ucm_from_covariance

Statistic = Callable[[np.ndarray], dict[str, float]]
"""A function of a (N, N) covariance, N^2, returning named numbers."""


def leave_one_out(steady: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Mode -> (C (N, N), C_(k) (K, N, N)): the covariances and their leave-one-out values, N^2.

    Args:
      steady: (K, T, N) filtered forces in the steady window, N; K >= 3.
    """
    ntrial, nsteady, _ = steady.shape
    check_min_trials(ntrial, 3, "the jackknife")
    dev = steady - steady.mean(axis=0)
    scatter = np.einsum("kji,kjl->kil", dev, dev)  # D_k
    across = scatter.sum(axis=0) / (nsteady * (ntrial - 1))
    means = steady.mean(axis=1)
    e = means - means.mean(axis=0)
    trial_means = e.T @ e / (ntrial - 1)
    w = ntrial / (ntrial - 1)
    loo_across = ((nsteady * (ntrial - 1)) * across - w * scatter) / (nsteady * (ntrial - 2))
    loo_means = ((ntrial - 1) * trial_means - w * np.einsum("ki,kl->kil", e, e)) / (ntrial - 2)
    return {"across_trials": (across, loo_across), "trial_means": (trial_means, loo_means)}


def two_task_statistic(lever_arms_m: Sequence[float]) -> Statistic:
    """cov_ab_n2, corr_ab and dv_<task> (`two_task.TASKS`) of a covariance, for `lever_arms_m`."""
    a, b = persons(lever_arms_m)
    subs = {name: subspaces(len(a), jac) for name, jac in task_jacobians(lever_arms_m).items()}

    def statistic(cov: np.ndarray) -> dict[str, float]:
        between = between_persons(cov, a, b)
        out = {"cov_ab_n2": between["cov_ab_n2"], "corr_ab": between["corr_ab"]}
        out.update({f"dv_{name}": ucm_from_covariance(cov, sub).dv
                    for name, sub in subs.items()})
        return out

    return statistic


def jackknife(steady: np.ndarray, statistic: Statistic) -> dict[str, dict[str, dict[str, float]]]:
    """Mode -> name -> {"value", "sd"}: each statistic of the window and its jackknife SD.

    Args:
      steady: (K, T, N) filtered forces in the steady window, N; K >= 3.
      statistic: the numbers to compute from each covariance.
    """
    out = {}
    for mode, (cov, loo) in leave_one_out(steady).items():
        value = statistic(cov)
        values = [statistic(c) for c in loo]
        k = len(loo)
        out[mode] = {}
        for name, v in value.items():
            samples = np.array([s[name] for s in values], dtype=float)
            sd = float(np.sqrt((k - 1) / k * np.sum((samples - samples.mean()) ** 2)))
            out[mode][name] = {"value": v, "sd": sd}
    return out
