"""The data side of a study fit: the statistic vector and its sampling covariance.

The vector (docs/fit.md) stacks, in this order, for K trials of N fingers:

1. ``mean_step[t]``: the team average's mean over trials, (1/K) sum_k ybar_k(t),
   at times t every `STEP_SPACING_S` in the step window (t = its start excluded);
2. ``across_trials[a,b]``: the across-trial covariance at each sample, averaged
   over the steady window (the UCM method's per-sample covariance), upper triangle;
3. ``trial_means[a,b]``: the covariance of the trials' steady-window means;
4. ``within_trial[a,b]``: each trial's own covariance over the steady window,
   averaged over trials (C_m), upper triangle.

All covariances with ddof = 1, as the analyses compute them. Each statistic is
the mean over trials of a per-trial term g_k (the ddof factors folded in), so
its sampling covariance is Cov_k(g_k) / K, to leading order in 1/K.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ipms_mj import analysis

STEP_SPACING_S = 0.05
"""Spacing of the mean step response's samples, s (fine against the ~0.7 s rise)."""
BLOCKS = ("mean_step", "across_trials", "trial_means", "within_trial")
"""The statistic vector's blocks, in order."""


@dataclasses.dataclass(frozen=True)
class Layout:
    """Where the statistics sit on the data's time base.

    Attributes:
      t: (nstep,) sample times, s.
      step_idx: (nstepstat,) samples of the mean step response.
      steady: the steady window's samples.
      agent_names: the N finger names.
      filter_hz: the zero-phase low-pass applied first, Hz (0: none).
    """

    t: np.ndarray
    step_idx: np.ndarray
    steady: slice
    agent_names: tuple[str, ...]
    filter_hz: float

    @classmethod
    def build(cls, t: np.ndarray, *, step_s: tuple[float, float],
              steady_s: tuple[float, float], agent_names: tuple[str, ...],
              filter_hz: float) -> Layout:
        """Check the windows on `t` (AnalysisError naming the flag) and place the samples."""
        step = analysis.window_slice(t, step_s, name="--window-step")
        steady = analysis.window_slice(t, steady_s, name="--window-steady")
        if steady.stop - steady.start < 2:
            raise analysis.AnalysisError(f"--window-steady: needs >= 2 samples, got "
                                         f"{steady.stop - steady.start}")
        if filter_hz:
            analysis.butterworth_sos((len(t) - 1) / (t[-1] - t[0]), cutoff_hz=filter_hz)
        dt = (t[-1] - t[0]) / (len(t) - 1)
        every = max(1, round(STEP_SPACING_S / dt))
        idx = np.arange(step.start, step.stop)[every::every]
        if len(idx) < 2:
            raise analysis.AnalysisError(f"--window-step: {step_s} holds fewer than 2 samples "
                                         f"{STEP_SPACING_S:g} s apart")
        return cls(t, idx, steady, tuple(agent_names), filter_hz)

    def names(self) -> list[str]:
        """The statistics' names, in vector order."""
        pairs = [(self.agent_names[a], self.agent_names[b]) for a, b in self.triu()]
        out = [f"mean_step[{self.t[j]:.3g} s]" for j in self.step_idx]
        for block in BLOCKS[1:]:
            out += [f"{block}[{a},{b}]" for a, b in pairs]
        return out

    def triu(self) -> list[tuple[int, int]]:
        """The (a, b), a <= b, index pairs of a covariance's upper triangle."""
        n = len(self.agent_names)
        return list(zip(*np.triu_indices(n), strict=True))

    def prepare(self, force: np.ndarray) -> np.ndarray:
        """(ntrial, nstep, N) forces filtered as the statistics see them, N."""
        if not self.filter_hz:
            return force
        fs = (len(self.t) - 1) / (self.t[-1] - self.t[0])
        return analysis.lowpass(force, fs, cutoff_hz=self.filter_hz)

    def vector(self, step_mean: np.ndarray, covariances: dict[str, np.ndarray]) -> np.ndarray:
        """The statistic vector from the team average's mean (nstep,) and the three covariances."""
        rows, cols = np.triu_indices(len(self.agent_names))
        return np.concatenate([step_mean[self.step_idx],
                               *(np.asarray(covariances[b])[rows, cols] for b in BLOCKS[1:])])


@dataclasses.dataclass(frozen=True)
class DataStatistics:
    """The data's statistic vector.

    Attributes:
      values: (nstat,) the statistics (N, then N^2).
      cov: (nstat, nstat) their sampling covariance, Cov_k(g_k) / K.
      n_trials: K.
    """

    values: np.ndarray
    cov: np.ndarray
    n_trials: int

    @property
    def sd(self) -> np.ndarray:
        """(nstat,) sampling SDs: the weights are 1 / sd^2."""
        return np.sqrt(np.diag(self.cov))

    @property
    def correlation(self) -> np.ndarray:
        """(nstat, nstat) the statistics' correlation matrix R = cov / (sd sd^T)."""
        return self.cov / np.outer(self.sd, self.sd)


def per_trial_terms(layout: Layout, force: np.ndarray) -> np.ndarray:
    """(K, nstat) terms g_k whose mean over trials is the statistic vector.

    Args:
      layout: where the statistics sit.
      force: (K, nstep, N) finger forces, N, K >= 2.
    """
    x = layout.prepare(force)
    k = x.shape[0]
    rows, cols = np.triu_indices(x.shape[2])
    w = x[:, layout.steady]
    nw = w.shape[1]
    dev = w - w.mean(axis=0)
    across = np.einsum("kja,kjb->kab", dev, dev) / nw * (k / (k - 1))
    means = analysis.trial_means(w)
    dm = means - means.mean(axis=0)
    between = np.einsum("ka,kb->kab", dm, dm) * (k / (k - 1))
    own = w - means[:, None]
    within = np.einsum("kja,kjb->kab", own, own) / (nw - 1)
    step = x.mean(axis=2)[:, layout.step_idx]
    return np.hstack([step, across[:, rows, cols], between[:, rows, cols],
                      within[:, rows, cols]])


def data_statistics(layout: Layout, force: np.ndarray) -> DataStatistics:
    """The statistic vector of `force` (K, nstep, N), N, and its sampling covariance.

    Raises:
      AnalysisError: for K < 2 or a statistic without sampling variance (a constant signal).
    """
    k = force.shape[0]
    if k < 2:
        raise analysis.AnalysisError(f"fit: needs at least 2 trials, got {k}")
    g = per_trial_terms(layout, force)
    stats = DataStatistics(values=g.mean(axis=0), cov=np.cov(g, rowvar=False) / k, n_trials=k)
    flat = np.flatnonzero(~(stats.sd > 0))
    if len(flat):
        raise analysis.AnalysisError(
            f"fit: the statistic {layout.names()[flat[0]]} does not vary across trials (a "
            "constant signal?): nothing to weight it by")
    return stats
