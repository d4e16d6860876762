"""Sampling covariance of the covariance estimators, and the delta method.

Every estimator is, to leading order in 1/K, a mean over the K independent
trials of one trial's quadratic form Q = Y^T Pi Y, Y (ng, N) the trial's
window on a grid of `ipms_mj.theory.mode_moments.GRID_POINTS` samples, in
mode coordinates. Given the shares, Y = A(s) + E with E Gaussian
(independent modes, covariance D_m between grid samples) and A_m(s) =
g_m + h_m u_m (u = V^T (s - E s)); so, with M_b = Pi D_b Pi,

    Cov(Q_ab, Q_cd) = E_s[Cov(Q | s)] + Cov_s(E[Q | s])
    E_s[Cov(Q_ab, Q_cd | s)] = d_bd G_b[a,c] + d_bc G_b[a,d] + d_ad G_a[b,c] + d_ac G_a[b,d]
                               + (d_ac d_bd + d_ad d_bc) tr(M_a D_b)
    G_b[a,c] = g_a^T M_b g_c + Cov(u)_ac h_a^T M_b h_c
    E[Q_ab | s] = const + g_a^T Pi h_b u_b + u_a h_a^T Pi g_b + u_a u_b h_a^T Pi h_b

(the last term's covariance from the shares' feature covariance). Approximations, all
for the SDs only: the grid (a Riemann sum of the window), the unfiltered
covariance between distinct grid samples, leading order in 1/K.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np


@dataclasses.dataclass(frozen=True)
class GridTrial:
    """One trial's window on the grid, as the estimator sees it.

    Attributes:
      scale: Pi = scale I, or scale (I - 1 1^T / ng) when `centred`.
      centred: whether Pi removes the grid mean.
      offset: (ng, N) g, the mean minus the estimator's reference, N.
      response: (ng, N) h, share response per unit share coordinate, N.
      noise_cov: (nclass, ng, ng) D of each class, N^2.
      mode_class: (N,) class of each mode.
    """

    scale: float
    centred: bool
    offset: np.ndarray
    response: np.ndarray
    noise_cov: np.ndarray
    mode_class: np.ndarray

    def apply(self, x: np.ndarray) -> np.ndarray:
        """Pi x along the second-last axis of x (..., ng, m)."""
        if self.centred:
            x = x - x.mean(axis=-2, keepdims=True)
        return self.scale * x


def trial_covariance(trial: GridTrial, share_cov: np.ndarray,
                     feature_cov: np.ndarray | None) -> np.ndarray:
    """Cov(vec Q) (N^2, N^2) of one trial's Q, mode coordinates, N^4.

    Args:
      trial: the trial's grid data.
      share_cov: (N, N) Cov(u).
      feature_cov: (N + N^2, N + N^2) Cov([u, vec(u u^T)]), or None for fixed shares.
    """
    n, cls = trial.offset.shape[1], trial.mode_class
    g, h = trial.offset, trial.response
    m_cls = trial.apply(trial.apply(trial.noise_cov).transpose(0, 2, 1))
    nclass = len(m_cls)
    tr_cls = m_cls.reshape(nclass, -1) @ trial.noise_cov.reshape(nclass, -1).T  # D symmetric
    t = tr_cls[np.ix_(cls, cls)]
    g_cls = g.T @ m_cls @ g + share_cov * (h.T @ m_cls @ h)
    gm = g_cls[cls]  # gm[b] = G_{class(b)}
    eye = np.eye(n)
    omega = (np.einsum("bac,bd->abcd", gm, eye) + np.einsum("bad,bc->abcd", gm, eye)
             + np.einsum("abc,ad->abcd", gm, eye) + np.einsum("abd,ac->abcd", gm, eye)
             + np.einsum("ab,ac,bd->abcd", t, eye, eye)
             + np.einsum("ab,ad,bc->abcd", t, eye, eye)).reshape(n * n, n * n)
    if feature_cov is not None:
        pih = trial.apply(h)
        lin = g.T @ pih  # lin[a, b] = g_a^T Pi h_b
        coef = np.zeros((n + n * n, n * n))  # E[Q | s] = const + [u, vec(u u^T)] coef
        for a in range(n):
            for b in range(n):
                coef[b, a * n + b] += lin[a, b]
                coef[a, a * n + b] += lin[b, a]
        coef[n:] = np.diag((h.T @ pih).ravel())
        omega += coef.T @ feature_cov @ coef
    return omega


def mode_features(feature_cov: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """The shares' feature covariance in mode coordinates (u~ = V^T u), from agent coordinates."""
    n = len(basis)
    trans = np.zeros((n + n * n, n + n * n))
    trans[:n, :n] = basis.T
    trans[n:, n:] = np.kron(basis.T, basis.T)
    return trans @ feature_cov @ trans.T


def to_agents(omega: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """Cov(vec C) in agent coordinates from mode coordinates (C = V C~ V^T)."""
    kron = np.kron(basis, basis)
    return kron @ omega @ kron.T


def delta_sd(fn: Callable[[np.ndarray], np.ndarray], cov: np.ndarray,
             omega: np.ndarray) -> np.ndarray:
    """SD of fn(C_hat) by the delta method: sqrt(J Cov(vec C_hat) J^T) on the diagonal.

    Args:
      fn: (N, N) covariance -> (m,) statistics (evaluated on symmetrised input).
      cov: (N, N) the expected covariance, N^2.
      omega: (N^2, N^2) Cov(vec C_hat), N^4.

    Returns:
      (m,) the SDs (central differences, step 1e-6 of the mean variance).
    """
    n = len(cov)
    step = 1e-6 * np.trace(cov) / n
    cols = []
    for idx in range(n * n):
        bump = np.zeros(n * n)
        bump[idx] = step
        bump = bump.reshape(n, n)
        cols.append((fn(_sym(cov + bump)) - fn(_sym(cov - bump))) / (2 * step))
    jac = np.array(cols).T
    return np.sqrt(np.maximum(np.einsum("mi,ij,mj->m", jac, omega, jac), 0.0))


def _sym(c: np.ndarray) -> np.ndarray:
    return 0.5 * (c + c.T)


def root_mean_square_moments(error_mean: np.ndarray, noise_cov: np.ndarray) -> tuple[float, float]:
    """E and SD of one trial's RMSE sqrt(Q), Q = (1/ng) sum_i z_i^2, z ~ N(error_mean, noise_cov).

    Q is a Gaussian quadratic form: in the eigenbasis of noise_cov,
    Q = sum_i lambda_i (w_i + b_i)^2 with w standard normal, whose Laplace
    transform is closed-form, so E[sqrt(Q)] = (1 / (2 sqrt(pi))) int_0^inf
    (1 - E[exp(-t Q)]) t^-3/2 dt is one integral (trapezoid in log t, 4000 nodes).

    Args:
      error_mean: (ng,) E[z], N.
      noise_cov: (ng, ng) Cov(z), N^2.

    Returns:
      (E[sqrt(Q)], SD(sqrt(Q))), N.
    """
    ng = len(error_mean)
    eigval, eigvec = np.linalg.eigh(noise_cov)
    lam = np.maximum(eigval, 0.0) / ng
    shift = (eigvec.T @ error_mean) ** 2 / ng  # lambda_i b_i^2
    mean_q = float(lam.sum() + shift.sum())
    if not mean_q > 0:
        return 0.0, 0.0
    x = np.linspace(-40.0, 40.0, 4000) - np.log(mean_q)  # t = e^x around 1 / E[Q]
    t = np.exp(x)[:, None]
    log_mgf = np.sum(-0.5 * np.log1p(2.0 * t * lam) - t * shift / (1.0 + 2.0 * t * lam), axis=1)
    integrand = -np.expm1(log_mgf) * np.exp(-0.5 * x)
    root = float(np.trapezoid(integrand, x) / (2.0 * np.sqrt(np.pi)))
    return root, float(np.sqrt(max(mean_q - root * root, 0.0)))
