"""Fit zeta, omega_n, eta and the shares to one trial's four force traces.

For the linear-Gaussian closed loop the conditional mean of the forces given
the shares is the noise-free run (``noise.enabled = false``, ``shares.fixed``,
``task.desired_form = "zeta_wn"``): every noise enters linearly with zero
mean, and without noise each Kalman filter's estimate equals the state. That
run is the predictor; the residuals (trial - predictor) are the noise's
response, strongly correlated in time (the slow consensus mode has a time
constant of seconds), which the standard errors account for (`uncertainty`).
Definitions and checks: docs/fit.md.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import optimize

from ipms_mj import analysis, runner
from ipms_mj import config as config_mod

PARAM_NAMES = ("task.zeta", "task.omega_n_rad_s", "consensus.eta")
"""The dynamic parameters of a trial fit (config keys); the N shares come after them."""
SHARE_FLOOR = 1e-3
"""Smallest starting share (a start at 0 would be an infinite logit)."""


@dataclasses.dataclass(frozen=True)
class TrialModel:
    """The noise-free predictor of one trial on the data's samples.

    Attributes:
      config: the model on the data's time base (`setup.data_config`).
      window: samples of the fit (a slice of the time base).
      filter_hz: the zero-phase low-pass applied to data and model alike, Hz
        (0: none); the mean of a filtered signal is the filtered mean.
    """

    config: config_mod.Config
    window: slice
    filter_hz: float

    @property
    def nagent(self) -> int:
        """Number of fingers N."""
        return self.config.nagent

    def with_params(self, zeta: float, omega_n: float, eta: float,
                    shares: np.ndarray) -> config_mod.Config:
        """The config at these parameters (shares fixed, desired response from zeta, wn)."""
        return config_mod.from_dict({
            "task": {"desired_form": "zeta_wn", "zeta": float(zeta),
                     "omega_n_rad_s": float(omega_n)},
            "consensus": {"eta": float(eta)},
            "shares": {"fixed": [float(s) for s in shares]},
        }, self.config)

    def prepare(self, force: np.ndarray) -> np.ndarray:
        """Forces (ntrial, nstep, N) in N, filtered as the fit sees them, in its window."""
        if self.filter_hz:
            force = analysis.lowpass(force, self.config.trial.control_rate_hz,
                                     cutoff_hz=self.filter_hz)
        return force[:, self.window]

    def mean(self, cfg: config_mod.Config) -> np.ndarray:
        """(nwindow, N) conditional mean forces of `cfg`'s fixed shares, N."""
        quiet = config_mod.from_dict({"noise": {"enabled": False}}, cfg)
        return self.prepare(runner.run(quiet).force)[0]

    def simulate(self, cfg: config_mod.Config, ntrial: int, seed: int) -> np.ndarray:
        """(ntrial, nwindow, N) noisy trials of `cfg`, N."""
        noisy = config_mod.from_dict({"noise": {"enabled": True}}, cfg)
        return self.prepare(runner.run(noisy, ntrial=ntrial, seed=seed).force)


def to_natural(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(zeta, omega_n, eta) and the N shares of the free vector p.

    p = (ln zeta, ln omega_n, ln eta, z_1 .. z_{N-1}); shares = softmax(z_1 ..
    z_{N-1}, 0), so they stay on the simplex without constraints.
    """
    logits = np.append(p[3:], 0.0)
    e = np.exp(logits - logits.max())
    return np.exp(p[:3]), e / e.sum()


def natural_jacobian(p: np.ndarray) -> np.ndarray:
    """d(zeta, omega_n, eta, s_1 .. s_N)/dp, (3 + N, 2 + N)."""
    dyn, shares = to_natural(p)
    n = len(shares)
    jac = np.zeros((3 + n, len(p)))
    jac[:3, :3] = np.diag(dyn)
    jac[3:, 3:] = (np.diag(shares) - np.outer(shares, shares))[:, : n - 1]
    return jac


def start_point(model: TrialModel, data: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Starting p: the step fit of the trial's average, eta of the config, shares from levels.

    Steady state puts finger i at y_t (1 + s_i - 1/N) (model.md section 5), so
    s_i = 1/N + (mean force_i - y_t) / y_t over the last third of the window.

    Args:
      model: the predictor.
      data: (nwindow, N) the trial's prepared forces, N.
      t: (nwindow,) their times, s.
    """
    step = analysis.fit_step(t, data.mean(axis=1)[None])
    zeta, omega_n = float(step.zeta[0]), float(step.omega_n[0])
    target = model.config.task.target_force_n
    late = data[2 * len(data) // 3:].mean(axis=0)
    shares = np.clip(1.0 / model.nagent + (late - target) / target, SHARE_FLOOR, 1.0)
    shares /= shares.sum()
    logits = np.log(shares[:-1]) - np.log(shares[-1])
    return np.concatenate([np.log([zeta, omega_n, model.config.consensus.eta]), logits])


def least_squares_fit(model: TrialModel, data: np.ndarray, p0: np.ndarray
                      ) -> optimize.OptimizeResult:
    """Gauss-Newton (Levenberg-Marquardt) fit of p to the trial's prepared forces.

    Args:
      model: the predictor.
      data: (nwindow, N) the trial, N.
      p0: the starting free vector (`start_point`).

    Returns:
      scipy's result: x the fitted p, fun the residuals data - mean (nwindow N,),
      jac their Jacobian d(mean)/dp with the opposite sign.
    """
    def residuals(p: np.ndarray) -> np.ndarray:
        dyn, shares = to_natural(p)
        return (model.mean(model.with_params(*dyn, shares)) - data).ravel()

    if not np.isfinite(residuals(p0)).all():
        dyn, _ = to_natural(p0)
        raise analysis.AnalysisError(
            f"fit-trial: the model cannot be evaluated at the starting point (zeta {dyn[0]:.3g}, "
            f"omega_n {dyn[1]:.3g} rad/s from the trial's step fit): the trial does not look "
            "like the model's step response; check --step-time and the target")
    return optimize.least_squares(residuals, p0, method="lm", x_scale="jac")
