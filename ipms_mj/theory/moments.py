"""Exact expectations of the analysis's covariance estimators, in mode coordinates.

Trial k's filtered force at window sample j, in mode coordinates, is
y~_kj = mu_j + H_j (s~_k - E s~) + e_kj: mu_j the mean (shares at their mean),
H_j = diag(h_j) the share response (zero in mode 0), e the Gaussian noise,
independent across modes with variance v_m(j), and s~ = V^T s. Then, with W
window samples and K trials (docs/analysis.md section 4 for the estimators):

    C_j = diag(v(j)) + H_j S H_j                      per-sample covariance (S = Cov(s~))
    T   = diag(var of the window mean) + Hbar S Hbar  covariance of the trial means
    E[across_trials] = mean_j C_j
    E[pooled]        = (K sum_j dmu_j dmu_j^T + K sum_j C_j - W T) / (K W - 1)
    E[within_trial]  = (sum_j dmu_j dmu_j^T + sum_j C_j - W T) / (W - 1)     (C_m)
    E[trial_means]   = T
with dmu_j = mu_j - mean_j mu_j: every one exact (linear in the moments).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ipms_mj.theory.mode_moments import ClassMoments
from ipms_mj.theory.modes import Modes
from ipms_mj.theory.share_moments import ShareMoments


@dataclasses.dataclass(frozen=True)
class WindowMoments:
    """The window's moments in mode coordinates.

    Attributes:
      mean: (W, N) mean mode coordinates at each window sample, N.
      response: (W, N) share response h_m(j) per unit share coordinate, N.
      noise_var: (W, N) noise variance of each mode at each sample, N^2.
      noise_var_mean: (N,) noise variance of each mode's window mean, N^2.
      share_cov: (N, N) Cov(V^T s).
    """

    mean: np.ndarray
    response: np.ndarray
    noise_var: np.ndarray
    noise_var_mean: np.ndarray
    share_cov: np.ndarray

    def per_sample_sum(self) -> np.ndarray:
        """(N, N) sum_j C_j."""
        h = self.response
        return np.diag(self.noise_var.sum(axis=0)) + (h.T @ h) * self.share_cov

    def trial_mean_cov(self) -> np.ndarray:
        """(N, N) T, the covariance of the trial means."""
        hbar = self.response.mean(axis=0)
        return np.diag(self.noise_var_mean) + np.outer(hbar, hbar) * self.share_cov

    def mean_scatter(self) -> np.ndarray:
        """(N, N) sum_j dmu_j dmu_j^T."""
        dev = self.mean - self.mean.mean(axis=0)
        return dev.T @ dev


def window_moments(cm: ClassMoments, modes: Modes, shares: ShareMoments,
                   window: slice) -> WindowMoments:
    """Assemble the modes' window moments from the classes and the shares."""
    cls = modes.mode_class
    share_mean = modes.basis.T @ shares.mean
    response = cm.mean[cls, window].T.copy()
    response[:, 0] = 0.0  # mode 0 does not see the shares (1^T L = 0)
    mean = response * share_mean
    mean[:, 0] = cm.mean[0, window]
    return WindowMoments(mean, response, cm.var[cls].T, cm.var_mean[cls],
                         modes.basis.T @ shares.cov @ modes.basis)


def expected_covariances(wm: WindowMoments, ntrial: int) -> dict[str, np.ndarray]:
    """E of each estimator, (N, N) in mode coordinates, N^2.

    Keys: across_trials, pooled, within_trial (C_m), trial_means.
    """
    width = len(wm.mean)
    total, scatter, trial = wm.per_sample_sum(), wm.mean_scatter(), wm.trial_mean_cov()
    return {
        "across_trials": total / width,
        "pooled": (ntrial * scatter + ntrial * total - width * trial) / (ntrial * width - 1),
        "within_trial": (scatter + total - width * trial) / (width - 1),
        "trial_means": trial,
    }


def team_error(wm: WindowMoments, *, nagent: int, target_force_n: float,
               team_output: str) -> tuple[np.ndarray, np.ndarray]:
    """Mean (W,) and variance (W,) of the team output minus its target, N and N^2.

    The team output, average (vs y_t) or sum (vs N y_t), is mode 0 scaled by
    1/sqrt(N) or sqrt(N); it does not depend on the shares.
    """
    scale = 1.0 / np.sqrt(nagent) if team_output == "average" else np.sqrt(nagent)
    target = target_force_n if team_output == "average" else nagent * target_force_n
    return scale * wm.mean[:, 0] - target, scale**2 * wm.noise_var[:, 0]
