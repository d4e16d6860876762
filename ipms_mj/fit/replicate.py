"""One trial replicated: the fit, its standard errors, and the paper's Table I metric.

Standard errors. The residuals r = mean(p) - trial are the noise's response,
correlated over seconds, so the white-noise Gauss-Newton covariance
s^2 (J^T J)^-1 is far too small. The fit instead uses the sandwich

    Cov(p) = (J^T J)^-1 Cov(J^T e) (J^T J)^-1,

with Cov(J^T e) from M simulated noise realisations e_m (noisy trials at the
fit minus the noise-free mean: the model's own time correlation), scaled by
the trial's residual mean square over the simulations' (the noise level taken
from the data). The same M = repeats x per_repeat trials give Table I: RMSE
between the trial and the mean of `per_repeat` simulations, team average and
each finger, mean +- SE over the repeats. docs/fit.md.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from ipms_mj import analysis
from ipms_mj import config as config_mod
from ipms_mj.fit import trial as trial_mod
from ipms_mj.fit.setup import data_config

RELATIVE_SE = 1.0
"""SE / |value| below which a fitted trial's parameter is identified (the data tell
the value from zero)."""
SHARE_BOUND = 1e-6
"""A fitted share this close to 0 or 1 is set to that bound of the simplex. The
softmax reaches 0 only as a logit goes to -inf, so a share the data push to 0
ends at 1e-10 .. 1e-19 with a meaningless delta-method SE; 1e-6 moves the
finger's steady force by y_t 1e-6 (5 uN at 5 N), below any force sensor's
resolution."""


@dataclasses.dataclass(frozen=True)
class TrialFit:
    """A fitted trial.

    Attributes:
      names: the 3 + N parameter names: PARAM_NAMES, then "shares.fixed[i]".
      values: (3 + N,) fitted zeta, omega_n (rad/s), eta (1/s), shares.
      se: (3 + N,) their standard errors (sandwich, correlated residuals); NaN
        for a share at a bound (`at_bound`): no Gaussian SE there.
      se_white: (3 + N,) the white-noise Gauss-Newton SEs, for comparison (NaN
        likewise).
      cov: (3 + N, 3 + N) covariance of the values (the shares' block has rank N - 1).
      noise_ratio: the trial's residual mean square over the simulations'.
      residual_rms_n: RMS of trial - fit over the window and fingers, N.
      t: (nwindow,) times of the window, s.
      data: (nwindow, N) the trial as fitted (filtered), N.
      mean: (nwindow, N) the fitted conditional mean, N.
      sims: (M, nwindow, N) noisy simulations at the fit, N.
      table1: {"team": {"mean", "se"}, "fingers": [{"mean", "se"}] * N,
        "repeats", "per_repeat"}: RMSE (N) between the trial and the mean of
        per_repeat simulations.
      config: the fitted model's config (noise on, shares fixed).
      nfev: predictor evaluations of the least-squares fit.
    """

    names: tuple[str, ...]
    values: np.ndarray
    se: np.ndarray
    se_white: np.ndarray
    cov: np.ndarray
    noise_ratio: float
    residual_rms_n: float
    t: np.ndarray
    data: np.ndarray
    mean: np.ndarray
    sims: np.ndarray
    table1: dict
    config: config_mod.Config
    nfev: int

    @property
    def at_bound(self) -> np.ndarray:
        """(3 + N,) bool: a share at a bound of the simplex, exactly 0 or 1 (`SHARE_BOUND`)."""
        return np.array([name.startswith("shares.") and value in (0.0, 1.0)
                         for name, value in zip(self.names, self.values, strict=True)])

    def to_dict(self) -> dict:
        """JSON-ready: params {name: {value, se, se_white, identified, at_bound}}, table1, ...

        identified: the SE is below `RELATIVE_SE` times the value, never at a
        bound; at_bound: a share at 0 or 1, whose se and se_white are None.
        """
        return {
            "params": {name: {"value": float(v), "se": None if bound else float(s),
                              "se_white": None if bound else float(w),
                              "identified": bool(not bound and s < RELATIVE_SE * abs(v)),
                              "at_bound": bool(bound)}
                       for name, v, s, w, bound in zip(self.names, self.values, self.se,
                                                       self.se_white, self.at_bound,
                                                       strict=True)},
            "table1": self.table1,
            "noise_ratio": self.noise_ratio, "residual_rms_n": self.residual_rms_n,
            "window_s": [float(self.t[0]), float(self.t[-1])], "nfev": self.nfev,
            "n_simulations": len(self.sims),
        }


def fit_trial(t: np.ndarray, force: np.ndarray, base: config_mod.Config, *,
              target_force_n: float | None = None, window_s: tuple[float, float] | None = None,
              filter_hz: float = 0.0, repeats: int = 20, per_repeat: int = 5, seed: int = 0,
              progress: Callable[[str], None] | None = None) -> TrialFit:
    """Fit one trial, estimate the SEs and compute Table I.

    Args:
      t: (nstep,) uniform times from 0, s.
      force: (nstep, N) the trial's finger forces, N.
      base: the configuration of everything not fitted (noise q and R, P0, graph).
      target_force_n: the data's per-finger target, N (None: base's).
      window_s: (start, end) of the fit and the RMSE, s (None: the whole trial).
      filter_hz: zero-phase low-pass of data and model alike, Hz (0: none).
      repeats: Table I repeats (>= 2).
      per_repeat: simulations averaged per repeat (the paper: 5).
      seed: seed of the simulations (trial streams 0 .. repeats x per_repeat - 1).
      progress: called with a line of text at each stage.

    Returns:
      The fit.

    Raises:
      AnalysisError: for a window outside the data, a constant trial, or a bad filter.
    """
    say = progress or (lambda _line: None)
    if repeats < 2 or per_repeat < 1:
        raise analysis.AnalysisError(f"repeats >= 2 and per_repeat >= 1 needed, got "
                                     f"{repeats} and {per_repeat}")
    cfg = data_config(base, t, target_force_n=target_force_n)
    window = (slice(None) if window_s is None
              else analysis.window_slice(t, window_s, name="--window"))
    if filter_hz:
        analysis.butterworth_sos(cfg.trial.control_rate_hz, cutoff_hz=filter_hz)
    model = trial_mod.TrialModel(cfg, window, filter_hz)
    data = model.prepare(np.asarray(force, dtype=np.float64)[None])[0]
    if np.ptp(data, axis=0).max() <= 0:
        raise analysis.AnalysisError("force: the trial is constant in the window, nothing to fit")
    tw = t[window]
    p0 = trial_mod.start_point(model, data, tw)
    say(f"fitting {len(p0)} parameters to {data.size} samples ...")
    res = trial_mod.least_squares_fit(model, data, p0)
    dyn, shares = trial_mod.to_natural(res.x)
    shares = to_bounds(shares)
    fitted = model.with_params(*dyn, shares)
    mean = data + res.fun.reshape(data.shape)
    say(f"simulating {repeats * per_repeat} noisy trials at the fit ...")
    sims = model.simulate(fitted, repeats * per_repeat, seed)
    cov_p, cov_white, ratio = _sandwich(res.jac, res.fun, sims - mean)
    nat = trial_mod.natural_jacobian(res.x)
    cov = nat @ cov_p @ nat.T
    n = cfg.nagent
    bound = np.concatenate([np.zeros(3, dtype=bool), (shares == 0) | (shares == 1)])
    return TrialFit(
        names=(*trial_mod.PARAM_NAMES, *(f"shares.fixed[{i}]" for i in range(n))),
        values=np.concatenate([dyn, shares]), se=np.where(bound, np.nan, np.sqrt(np.diag(cov))),
        se_white=np.where(bound, np.nan, np.sqrt(np.diag(nat @ cov_white @ nat.T))),
        cov=cov, noise_ratio=ratio,
        residual_rms_n=float(np.sqrt(np.mean(res.fun**2))), t=tw, data=data, mean=mean,
        sims=sims, table1=table1(data, sims, repeats, per_repeat),
        config=config_mod.from_dict({"noise": {"enabled": True}}, fitted), nfev=res.nfev)


def to_bounds(shares: np.ndarray) -> np.ndarray:
    """`shares` with those within `SHARE_BOUND` of 0 or 1 set to it, summing to 1 again."""
    out = np.where(shares < SHARE_BOUND, 0.0, np.where(shares > 1 - SHARE_BOUND, 1.0, shares))
    return out / out.sum()


def _sandwich(jac: np.ndarray, resid: np.ndarray,
              noise: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Sandwich and white-noise covariances of p, and the noise-level ratio.

    Args:
      jac: (m, P) Jacobian of the residuals.
      resid: (m,) residuals at the fit, N.
      noise: (M, nwindow, N) simulated noise realisations, N (m = nwindow N).
    """
    bread = np.linalg.pinv(jac.T @ jac)
    e = noise.reshape(len(noise), -1)
    scores = e @ jac  # (M, P): J^T e_m, mean 0
    after_fit = e - scores @ bread @ jac.T  # what a fit would leave of e_m (linearised)
    ratio = float(np.mean(resid**2) / np.mean(after_fit**2))
    meat = scores.T @ scores / len(scores) * ratio
    white = bread * float(resid @ resid) / (len(resid) - jac.shape[1])
    return bread @ meat @ bread, white, ratio


def table1(data: np.ndarray, sims: np.ndarray, repeats: int, per_repeat: int) -> dict:
    """RMSE between a trial and the mean of `per_repeat` simulations, over `repeats` repeats.

    Args:
      data: (nwindow, N) the trial, N.
      sims: (repeats x per_repeat, nwindow, N) simulations, N.
      repeats: number of repeats.
      per_repeat: simulations averaged per repeat.

    Returns:
      {"team": {"mean", "se"}, "fingers": [{"mean", "se"}] * N, "repeats",
      "per_repeat"}, N; team = the fingers' average; SE = SD / sqrt(repeats).
    """
    means = sims[: repeats * per_repeat].reshape(repeats, per_repeat, *data.shape).mean(axis=1)
    diff = data[None] - means  # (repeats, nwindow, N)
    team = np.sqrt(np.mean(diff.mean(axis=2) ** 2, axis=1))
    fingers = np.sqrt(np.mean(diff**2, axis=1))  # (repeats, N)

    def stat(values: np.ndarray) -> dict:
        mean, se = analysis.mean_and_se(values, what="the Table I RMSE")
        return {"mean": mean, "se": se}

    return {"team": stat(team), "fingers": [stat(f) for f in fingers.T],
            "repeats": repeats, "per_repeat": per_repeat}
