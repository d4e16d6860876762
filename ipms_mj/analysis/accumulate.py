"""Everything `summarize` needs from the trials, gathered one chunk of trials at a time.

Each analysis is per trial (filter, outlier test, RMSE, step fit, trial mean)
or a sum over trials (covariances), so one pass over the chunks suffices and
memory is one chunk plus O(steady samples x nagent + nagent^2 + ntrial nagent).
Sums are updated trial by trial in trial order, so the result does not depend
on how the trials are split into chunks (to the last bit, given per-trial
results that do not depend on their neighbours).

The covariances use sums that stay accurate when V_ORT is ~1e-3 of V_TOT:

- within-trial scatter: each trial's deviations from its own mean (two-pass);
- pooled scatter = within-trial scatter + T x scatter of the trial means, an
  identity (the cross term sum_j (x_kj - m_k) is zero);
- across-trials scatter at each sample: Welford's update, one trial at a time.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ipms_mj.analysis.deviations import trial_means
from ipms_mj.analysis.errors import check_min_trials
from ipms_mj.analysis.outliers import find_outliers
from ipms_mj.analysis.plan import Plan
from ipms_mj.analysis.rmse import rmse_per_trial
from ipms_mj.analysis.stepfit import StepFit, fit_step
from ipms_mj.analysis.ucm import Subspaces


@dataclasses.dataclass(frozen=True)
class Totals:
    """The per-trial results and covariances of the analysed trials (K of them).

    Attributes:
      n_in: trials read, outliers included.
      ids: (K,) labels of the analysed trials.
      outlier_ids: labels of the outlier trials (dropped or not).
      outlier_reasons: one sentence per outlier.
      rmse: (K,) RMSE of the team output per trial, N.
      fit: the step fits, arrays (K,).
      means: (K, nagent) each trial's mean force over the steady window, N.
      c_m: (nagent, nagent) within-trial covariance, steady window, N^2 (dof K (T - 1)).
      r_per_finger: (nagent,) within-trial variance, transient window, N^2.
      pooled: (nagent, nagent) pooled covariance, steady window, N^2 (dof K T - 1).
      trial_means: (nagent, nagent) covariance of `means`, N^2 (dof K - 1); None if K < 2.
      across: (nagent, nagent) across-trials covariance averaged over the
        steady window's samples, N^2 (dof T (K - 1)); None if K < 2.
      across_directions: (T, nagent) across-trial variance at each steady
        sample along `Subspaces.basis`, N^2; None if K < 2.
    """

    n_in: int
    ids: list[int]
    outlier_ids: list[int]
    outlier_reasons: list[str]
    rmse: np.ndarray
    fit: StepFit
    means: np.ndarray
    c_m: np.ndarray
    r_per_finger: np.ndarray
    pooled: np.ndarray
    trial_means: np.ndarray | None
    across: np.ndarray | None
    across_directions: np.ndarray | None


def _add_in_order(total: np.ndarray, parts: np.ndarray) -> None:
    """Add each of `parts` to `total` in turn (an order that chunking cannot change)."""
    for part in parts:
        total += part


def _within_scatter(x: np.ndarray, means: np.ndarray) -> np.ndarray:
    """(k, nagent, nagent) sum_j dev dev^T per trial, dev = x[k, j] - means[k], N^2."""
    dev = x - means[:, np.newaxis, :]
    return np.matmul(dev.transpose(0, 2, 1), dev)


class Accumulator:
    """Running sums over the trials of one `summarize_chunks` call.

    Args:
      plan: the checked settings.
      sub: the task's subspaces (they fix the number of fingers).
    """

    def __init__(self, plan: Plan, sub: Subspaces):
        self.plan, self.basis = plan, sub.basis
        nagent, nsteady = sub.nagent, len(plan.t[plan.steady_sl])
        self.n_in = 0
        self.ids: list[int] = []
        self.outlier_ids: list[int] = []
        self.outlier_reasons: list[str] = []
        self._rmse: list[np.ndarray] = []
        self._fits: list[StepFit] = []
        self._means: list[np.ndarray] = []
        self._within_steady = np.zeros((nagent, nagent))
        self._within_transient = np.zeros((nagent, nagent))
        self._across_mean = np.zeros((nsteady, nagent))  # Welford, per steady sample
        self._across_directions = np.zeros((nsteady, nagent))  # along `basis`
        self._across_scatter = np.zeros((nagent, nagent))  # summed over the samples

    def add(self, ids: list[int], force: np.ndarray) -> None:
        """Take in one chunk of trials.

        Args:
          ids: (k,) trial labels.
          force: (k, nstep, nagent) filtered forces, N.
        """
        plan = self.plan
        outliers = find_outliers(force, threshold_n=plan.outlier_threshold_n, trial_ids=ids,
                                 agent_names=plan.names(force.shape[2]))
        self.n_in += len(ids)
        self.outlier_ids += outliers.trial_ids
        self.outlier_reasons += outliers.reasons
        if plan.drop_outliers and len(outliers.rows):
            force = force[outliers.keep]
            ids = [i for i, keep in zip(ids, outliers.keep, strict=True) if keep]
        if not ids:
            return
        self.ids += ids
        steady = force[:, plan.steady_sl]
        means = trial_means(steady)
        self._means.append(means)
        self._rmse.append(rmse_per_trial(steady, plan.target_force_n,
                                         team_output=plan.team_output))
        self._fits.append(fit_step(plan.t[plan.step_sl], force[:, plan.step_sl].mean(axis=2),
                                   fit_rate_hz=plan.step_fit_rate_hz))
        _add_in_order(self._within_steady, _within_scatter(steady, means))
        transient = force[:, plan.transient_sl]
        _add_in_order(self._within_transient, _within_scatter(transient, trial_means(transient)))
        self._add_across(steady)

    def _add_across(self, steady: np.ndarray) -> None:
        """Welford's update of the across-trial scatter at each sample, one trial at a time."""
        count = len(self.ids) - len(steady)  # trials taken in before this chunk
        for x in steady:
            count += 1
            delta = x - self._across_mean
            self._across_mean += delta / count
            weight = (count - 1) / count  # delta (x - new mean) = weight delta delta
            self._across_directions += weight * (delta @ self.basis) ** 2
            self._across_scatter += weight * (delta.T @ delta)

    def totals(self, what: str) -> Totals:
        """The results so far.

        Args:
          what: the caller, for the message when no trial is left.

        Raises:
          AnalysisError: if no trial was read, or every one was dropped.
        """
        if self.plan.drop_outliers and self.outlier_ids:
            what += (f" after dropping {len(self.outlier_ids)} outlier trials of {self.n_in} "
                     f"(outlier_threshold_n = {self.plan.outlier_threshold_n} N)")
        ntrial = len(self.ids)
        check_min_trials(ntrial, 1, what)
        nsteady, nagent = self._across_mean.shape
        means = np.concatenate(self._means)
        dev = means - means.mean(axis=0)
        means_scatter = dev.T @ dev
        several = ntrial >= 2
        fit = StepFit(**{f.name: np.concatenate([getattr(p, f.name) for p in self._fits])
                         for f in dataclasses.fields(StepFit)})
        ntransient = len(self.plan.t[self.plan.transient_sl])
        return Totals(
            n_in=self.n_in, ids=self.ids, outlier_ids=self.outlier_ids,
            outlier_reasons=self.outlier_reasons, rmse=np.concatenate(self._rmse), fit=fit,
            means=means, c_m=self._within_steady / (ntrial * (nsteady - 1)),
            r_per_finger=np.diag(self._within_transient).copy() / (ntrial * (ntransient - 1)),
            pooled=(self._within_steady + nsteady * means_scatter) / (ntrial * nsteady - 1),
            trial_means=means_scatter / (ntrial - 1) if several else None,
            across=self._across_scatter / (nsteady * (ntrial - 1)) if several else None,
            across_directions=self._across_directions / (ntrial - 1) if several else None,
        )
