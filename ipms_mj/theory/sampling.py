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
from scipy import special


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


def pca_sd(variances: np.ndarray, components: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Delta-method SDs of [explained %, angle to span{1} (deg), eigenvalues] of C_hat.

    First-order perturbation of a symmetric C: d lambda_i = v_i^T dC v_i and
    dv_i = sum_{j != i} v_j (v_j^T dC v_i) / (lambda_i - lambda_j); so the SDs
    are undefined (inf) for repeated eigenvalues, and for angles of 0 or 90 deg
    (where the angle folds).

    Args:
      variances: (N,) eigenvalues, descending, N^2.
      components: (N, N) unit eigenvectors (columns).
      omega: (N^2, N^2) Cov(vec C_hat), N^4.

    Returns:
      (3N,) SDs (inf where undefined).
    """
    n = len(variances)
    v = components
    # dC = E_ab: v_j^T E_ab v_i = v_j[a] v_i[b]  (omega carries the symmetry)
    outer = np.einsum("aj,bi->jiab", v, v).reshape(n, n, n * n)  # [j, i, ab]
    dlam = np.einsum("iiz->iz", outer)  # (N, N^2)
    with np.errstate(divide="ignore", invalid="ignore"):
        gap = variances[:, None] - variances[None, :]  # [i, j]
        inv = np.where(np.eye(n, dtype=bool), 0.0, 1.0 / gap)
    total = variances.sum()
    with np.errstate(over="ignore", invalid="ignore"):  # overflow: an inf SD, undefined
        dpct = 100.0 * (dlam / total - variances[:, None] * dlam.sum(axis=0) / total**2)
    sums = v.sum(axis=0)  # 1 . v_i
    cos = np.abs(sums) / np.sqrt(n)
    with np.errstate(invalid="ignore", divide="ignore"):
        dsum = np.einsum("ij,j,jiz->iz", inv, sums, outer)  # 1 . dv_i
        dcos = np.sign(sums)[:, None] * dsum / np.sqrt(n)
        dangle = -np.degrees(dcos / np.sqrt(1.0 - cos**2)[:, None])
    # at 0 or 90 deg the angle is not differentiable (|cos| folds): no delta-method SD
    dangle[(cos < 1e-9) | (cos > 1.0 - 1e-12)] = np.inf
    jac = np.vstack([dpct, dangle, dlam])
    with np.errstate(invalid="ignore"):
        var = np.einsum("mi,ij,mj->m", jac, omega, jac)
    return np.where(np.isfinite(var), np.sqrt(np.maximum(var, 0.0)), np.inf)


def delta_sd_vector(fn: Callable[[np.ndarray], np.ndarray], x: np.ndarray,
                    cov: np.ndarray) -> np.ndarray:
    """SD of fn(x_hat) by the delta method, x (p,) with covariance cov (p, p)."""
    cols = []
    for idx in range(len(x)):
        step = 1e-6 * max(abs(x[idx]), 1e-300)
        bump = np.zeros(len(x))
        bump[idx] = step
        cols.append((fn(x + bump) - fn(x - bump)) / (2 * step))
    jac = np.array(cols).T
    with np.errstate(over="ignore", invalid="ignore"):  # overflow: an inf (or NaN) SD
        return np.sqrt(np.maximum(np.einsum("mi,ij,mj->m", jac, cov, jac), 0.0))


def _sym(c: np.ndarray) -> np.ndarray:
    return 0.5 * (c + c.T)


def root_mean_square_moments(mean_square: float, error_mean: np.ndarray,
                             noise_cov: np.ndarray) -> tuple[float, float]:
    """E and SD of one trial's RMSE sqrt(Q), Q its mean square of z ~ N(error_mean, noise_cov).

    Q is a Gaussian quadratic form with cumulants k1 = E[Q] (given exactly) and,
    on the grid, k2 = 2 tr(M M) + 4 a^T M a / ng (M = noise_cov / ng); it is taken as the
    gamma variable of the same two cumulants (Satterthwaite), for which
    E[sqrt(Q)] = sqrt(theta) Gamma(k + 1/2) / Gamma(k), theta = k2 / k1,
    k = k1^2 / k2. (The delta method, sqrt(E Q) and SD sqrt(Var Q / 4 E Q),
    ignores the skew of Q: 13 % too large an SD at N = 3, 1 s windows.)

    Args:
      mean_square: E[Q], N^2.
      error_mean: (ng,) E[z], N.
      noise_cov: (ng, ng) Cov(z), N^2.

    Returns:
      (E[sqrt(Q)], SD(sqrt(Q))), N.
    """
    ng = len(error_mean)
    m = noise_cov / ng
    k1 = mean_square
    k2 = float(2.0 * np.sum(m * m.T) + 4.0 * error_mean @ m @ error_mean / ng)
    if not k1 > 0:
        return 0.0, 0.0
    if not k2 > 0:  # deterministic
        return float(np.sqrt(k1)), 0.0
    shape, scale = k1 * k1 / k2, k2 / k1
    root = float(np.sqrt(scale) * np.exp(special.gammaln(shape + 0.5) - special.gammaln(shape)))
    return root, float(np.sqrt(max(k1 - root * root, 0.0)))
