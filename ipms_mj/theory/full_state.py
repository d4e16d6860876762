"""`predict`'s full-state path: the ideal plant and a linear law as one linear system.

With the law's closed-loop matrices (`controllers.linear`), the plant
z = [y, ydot] (2N), the law's state x and the window's running sum a (N) of
the forces form X = [z, x, a], one step of the ideal loop
(`controllers.ideal_loop`) being exactly

    X_{k+1} = M(k) X_k + b_k(s) + n_k,   n_k = [w + B H v, E v, 0]
    M(k) = [[F + B H S_y, B G, 0], [E S_y, A, 0], [1_window(k) S_y, 0, I]]

(S_y picks y, w ~ N(0, Q_d) per finger, v ~ N(0, R I)). The mean follows
from the inputs (for the shares' mean and for each unit share, the response
being affine in s) and the covariance from P <- M P M^T + Cov(n), both
exactly; Cov(s) adds R_k Cov(s) R_k^T. No Laplacian modes, so every linear
law and every task Jacobian, but the forces unfiltered (analysis.filter_hz
= 0) and no sampling SDs (docs/theory.md).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.estimation import discrete_plant
from ipms_mj.analysis.errors import AnalysisError, check_time
from ipms_mj.analysis.signals import window_slice
from ipms_mj.config import Config, ConfigError, law_of, law_params, process_cov
from ipms_mj.theory.share_moments import share_moments


@dataclasses.dataclass(frozen=True)
class FullMoments:
    """The window's moments in agent coordinates (shares at their mean, plus their spread).

    Attributes:
      mean: (W, N) mean force at each window sample, N.
      response: (W, N, N) d mean / d s at each sample, N per unit share.
      noise_cov: (W, N, N) the noise's covariance at each sample, N^2.
      noise_cov_mean: (N, N) the noise's covariance of the window mean, N^2.
      share_cov: (N, N) Cov(s).
    """

    mean: np.ndarray
    response: np.ndarray
    noise_cov: np.ndarray
    noise_cov_mean: np.ndarray
    share_cov: np.ndarray

    def sample_cov(self) -> np.ndarray:
        """(W, N, N) the across-trial covariance at each sample, N^2."""
        r = self.response
        return self.noise_cov + r @ self.share_cov @ r.transpose(0, 2, 1)

    def expected(self, ntrial: int) -> dict[str, np.ndarray]:
        """E of each estimator (N, N) in agent coordinates (`moments.expected_covariances`)."""
        width = len(self.mean)
        total = self.sample_cov().sum(axis=0)
        dev = self.mean - self.mean.mean(axis=0)
        scatter = dev.T @ dev
        rbar = self.response.mean(axis=0)
        trial = self.noise_cov_mean + rbar @ self.share_cov @ rbar.T
        return {"across_trials": total / width,
                "pooled": (ntrial * scatter + ntrial * total - width * trial)
                / (ntrial * width - 1),
                "within_trial": (scatter + total - width * trial) / (width - 1),
                "trial_means": trial}


def window_of(config: Config) -> slice:
    """The steady window's samples of `config`'s record.

    Raises:
      ConfigError: if it lies outside the record.
    """
    trial = config.trial
    t = np.arange(trial.nstep) * trial.dt_s
    check_time(t, trial.nstep)
    try:
        return window_slice(t, config.analysis.steady_s, name="analysis.steady_s")
    except AnalysisError as err:
        raise ConfigError(str(err)) from None


def _step(lin, k: int, f1: np.ndarray, b1: np.ndarray,
          inside: bool) -> tuple[np.ndarray, np.ndarray]:
    """M(k) of X = [z, x, a] and the measurement noise's lift [B H; E; 0] (module docstring)."""
    g, h, a, e = lin.matrices(k)
    n, nx = h.shape[0], lin.nstate
    f, b = np.kron(f1, np.eye(n)), np.kron(b1[:, None], np.eye(n))
    dim = 3 * n + nx
    plant, law, acc = slice(0, 2 * n), slice(2 * n, 2 * n + nx), slice(2 * n + nx, dim)
    m = np.zeros((dim, dim))
    m[plant, plant] = f
    m[plant, :n] += b @ h
    m[plant, law] = b @ g
    m[law, :n] = e
    m[law, law] = a
    m[acc, acc] = np.eye(n)
    if inside:
        m[acc, :n] = np.eye(n)
    return m, np.vstack([b @ h, e, np.zeros((n, n))])


def full_moments(config: Config) -> FullMoments:
    """The closed loop's exact window moments under `config` (module docstring).

    Raises:
      ConfigError: for a law that declares no linear form, or a filter on.
    """
    kind, settings = law_of(config)
    if kind.linear is None:
        raise ConfigError(f"law.kind: predict covers linear laws only; {kind.name!r} declares "
                          "no closed-loop matrices (controllers.linear)")
    if config.analysis.filter_hz:
        raise ConfigError("analysis.filter_hz: predict's full-state path (this law or task) "
                          f"covers unfiltered forces: must be 0, got {config.analysis.filter_hz}")
    params = law_params(config)
    lin = kind.linear(params, settings)
    window = window_of(config)
    shares = share_moments(config)
    n, nx, nstep = params.nagent, lin.nstate, params.nstep
    f1, b1 = discrete_plant(params.dt_s)
    b = np.kron(b1[:, None], np.eye(n))
    dim = 2 * n + nx + n
    plant, law, acc = slice(0, 2 * n), slice(2 * n, 2 * n + nx), slice(2 * n + nx, dim)
    # input columns: the shares' mean, then the response to each unit share
    probes = [shares.mean, *(shares.mean + np.eye(n))]
    c_all, d_all = zip(*(lin.inputs(s) for s in probes), strict=True)
    c_all = np.stack(c_all, axis=-1)  # (nstep, N, N + 1)
    d_all = np.stack(d_all, axis=-1)
    c_all[..., 1:] -= c_all[..., :1]
    d_all[..., 1:] -= d_all[..., :1]
    noise_w = np.zeros((dim, dim))
    if config.noise.enabled:
        noise_w[plant, plant] = np.kron(process_cov(config), np.eye(n))
    r_var = config.noise.measurement_var if config.noise.enabled else 0.0
    width = window.stop - window.start
    out_mean = np.empty((width, n, n + 1))
    out_cov = np.empty((width, n, n))
    mean, cov = np.zeros((dim, n + 1)), np.zeros((dim, dim))
    changes = {*lin.changes.tolist(), window.start, window.stop}
    m = q = None
    for k in range(nstep):
        if k in changes:
            m, lift = _step(lin, k, f1, b1, window.start <= k < window.stop)
            q = noise_w + r_var * lift @ lift.T
        if window.start <= k < window.stop:
            out_mean[k - window.start] = mean[:n]
            out_cov[k - window.start] = cov[:n, :n]
        mean = m @ mean
        mean[plant] += b @ c_all[k]
        mean[law] += d_all[k]
        cov = m @ cov @ m.T + q
    return FullMoments(np.ascontiguousarray(out_mean[..., 0]), out_mean[..., 1:], out_cov,
                       cov[acc, acc] / width**2, shares.cov)
