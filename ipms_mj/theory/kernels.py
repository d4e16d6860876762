"""Compiled recursions of one Laplacian mode of the ideal loop (numba).

A mode's state is X = [x (force N, rate N/s), p (prior estimate of both)];
with the step's Kalman gain K_k (2,), command row g (2,) and input c_k
(N/s^2), one control step of `controllers.ideal_loop.ideal_steps` is, exactly,

    e = p + K_k (x0 + v - p0)          (measurement update, v ~ N(0, R))
    u = g . e + c_k                    (the command held over the step)
    x <- F x + B u + w,  p <- F e + B u   (ZOH, w ~ N(0, Q_d))

so X(k+1) = A(k) X(k) + b(k) + n(k) (`step_matrices`). Sample k of a force
record is x0 before step k. Filters are state spaces (Af, bf, cf, d):
xi(k+1) = Af xi(k) + bf x(k), y(k) = cf xi(k) + d x(k).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def step_matrices(k0, k1, dt_s, g, q_d, r_var, a_out, q_out):  # noqa: PLR0917 (compiled)
    """A(k) (4, 4) and the covariance (4, 4) of n(k) for gain (k0, k1), into a_out, q_out."""
    half = 0.5 * dt_s * dt_s
    gk = g[0] * k0 + g[1] * k1  # g . K
    # e = (I - K H) p + K H x + K v;  u = g . e + c
    # x' = F x + B u + w,  p' = F e + B u
    # coefficients of u on (x0, p0, p1): gk, g0 - gk, g1 (u does not see x1)
    cu_x0, cu_p0, cu_p1 = gk, g[0] - gk, g[1]
    for i in range(4):
        for j in range(4):
            a_out[i, j] = 0.0
    # x rows: F x + B u
    a_out[0, 0], a_out[0, 1] = 1.0 + half * cu_x0, dt_s
    a_out[0, 2], a_out[0, 3] = half * cu_p0, half * cu_p1
    a_out[1, 0], a_out[1, 1] = dt_s * cu_x0, 1.0
    a_out[1, 2], a_out[1, 3] = dt_s * cu_p0, dt_s * cu_p1
    # p rows: F e + B u, e0 = p0 + k0 (x0 - p0), e1 = p1 + k1 (x0 - p0)
    a_out[2, 0] = k0 + dt_s * k1 + half * cu_x0
    a_out[2, 2] = 1.0 - k0 - dt_s * k1 + half * cu_p0
    a_out[2, 3] = dt_s + half * cu_p1
    a_out[3, 0] = k1 + dt_s * cu_x0
    a_out[3, 2] = -k1 + dt_s * cu_p0
    a_out[3, 3] = 1.0 + dt_s * cu_p1
    # noise: [w + B gk v, (F K + B gk) v]
    n0, n1 = half * gk, dt_s * gk
    n2, n3 = k0 + dt_s * k1 + half * gk, k1 + dt_s * gk
    noise = (n0, n1, n2, n3)
    for i in range(4):
        for j in range(4):
            q_out[i, j] = r_var * noise[i] * noise[j]
    q_out[0, 0] += q_d[0, 0]
    q_out[0, 1] += q_d[0, 1]
    q_out[1, 0] += q_d[1, 0]
    q_out[1, 1] += q_d[1, 1]


@numba.njit(cache=True, inline="always")
def _matmul(a, b, out, n, m, r):  # noqa: PLR0917 (compiled)
    """out[:n, :r] = a[:n, :m] b[:m, :r]."""
    for i in range(n):
        for j in range(r):
            acc = 0.0
            for k in range(m):
                acc += a[i, k] * b[k, j]
            out[i, j] = acc


@numba.njit(cache=True, inline="always")
def _sandwich(a, p, q, tmp, out, n):  # noqa: PLR0917 (compiled)
    """out[:n, :n] = a p a^T + q (leading n x n blocks; tmp is scratch; out may be p)."""
    _matmul(a, p, tmp, n, n, n)
    for i in range(n):
        for j in range(i + 1):
            acc = q[i, j]
            for m in range(n):
                acc += tmp[i, m] * a[j, m]
            out[i, j] = acc
            out[j, i] = acc


@numba.njit(cache=True)
def mean_response(gains, dt_s, g, c):
    """Force (nstep,) of the noise-free mode driven by c (nstep,) N/s^2 from rest, N."""
    nstep = len(c)
    out = np.empty(nstep)
    x0 = x1 = p0 = p1 = 0.0
    half = 0.5 * dt_s * dt_s
    for k in range(nstep):
        out[k] = x0
        innovation = x0 - p0
        e0 = p0 + gains[k, 0] * innovation
        e1 = p1 + gains[k, 1] * innovation
        u = g[0] * e0 + g[1] * e1 + c[k]
        p0, p1 = e0 + dt_s * e1 + half * u, e1 + dt_s * u
        x0, x1 = x0 + dt_s * x1 + half * u, x1 + dt_s * u
    return out


@numba.njit(cache=True)
def forward_covariance(gains, dt_s, g, q_d, r_var, af, bf, weights, first_aug, first_store,  # noqa: PLR0913, PLR0917 (compiled)
                       grid):
    """Covariance of Z = [X, xi, acc] step by step from Z(0) = 0.

    xi is the filter's state driven by the force; acc(k+1) = acc(k) + w_k x0(k)
    sums the weighted force. Both start at step `first_aug` (weights must be
    zero before; a filter state started there forgets it within its memory).

    Args:
      gains: (nstep, 2) Kalman gains.
      dt_s: control period, s.
      g: (2,) the mode's command row.
      q_d: (2, 2) process-noise covariance per step.
      r_var: measurement variance R, N^2.
      af: (nf, nf) filter state matrix.
      bf: (nf,) filter input vector.
      weights: (nstep,) weights w_k of the sum.
      first_aug: first step of xi and acc.
      first_store: first step whose Cov([X, xi]) is returned.
      grid: (ng,) increasing steps at which Cov(X) and the transitions between them are kept.

    Returns:
      stored (nstep - first_store, 4 + nf, 4 + nf) Cov([X, xi]) at each step;
      var_sum, Var(sum_k w_k x0(k)), N^2; grid_cov (ng, 4, 4) Cov(X) at the grid
      steps; grid_step (ng, 4, 4): the product of A(k) from grid[i] to grid[i+1]
      (the last is unused).
    """
    nstep = gains.shape[0]
    nf = af.shape[0]
    nz = 5 + nf
    p = np.zeros((nz, nz))
    tmp = np.empty((nz, nz))
    a4 = np.empty((4, 4))
    q4 = np.empty((4, 4))
    stored = np.empty((nstep - first_store, 4 + nf, 4 + nf))
    ng = len(grid)
    grid_cov = np.empty((ng, 4, 4))
    grid_step = np.zeros((ng, 4, 4))
    trans = np.eye(4)
    trans_new = np.empty((4, 4))
    gi = 0
    for k in range(nstep):
        if k >= first_store:
            stored[k - first_store] = p[:4 + nf, :4 + nf]
        if gi < ng and k == grid[gi]:
            grid_cov[gi] = p[:4, :4]
            if gi > 0:
                grid_step[gi - 1] = trans
            trans[:, :] = np.eye(4)
            gi += 1
        if k == 0 or gains[k, 0] != gains[k - 1, 0] or gains[k, 1] != gains[k - 1, 1]:
            step_matrices(gains[k, 0], gains[k, 1], dt_s, g, q_d, r_var, a4, q4)
        if 0 < gi < ng:
            _matmul(a4, trans, trans_new, 4, 4, 4)
            trans[:, :] = trans_new
        if k < first_aug:
            _sandwich(a4, p, q4, tmp, p, 4)
        else:
            _augmented_step(a4, q4, af, bf, weights[k], p, tmp)
    return stored, p[nz - 1, nz - 1], grid_cov, grid_step


@numba.njit(cache=True, inline="always")
def _augmented_step(a4, q4, af, bf, weight, p, tmp):  # noqa: PLR0917 (compiled)
    """P <- Abar P Abar^T + Qbar for Z = [X, xi, acc], using Abar's zeros.

    Abar = [[A, 0, 0], [bf e0^T, Af, 0], [w e0^T, 0, 1]], Qbar = blockdiag(Q, 0, 0).
    """
    nf = af.shape[0]
    nz = 5 + nf
    last = nz - 1
    for j in range(nz):  # tmp = Abar P
        for i in range(4):
            tmp[i, j] = a4[i, 0] * p[0, j] + a4[i, 1] * p[1, j] + a4[i, 2] * p[2, j] \
                + a4[i, 3] * p[3, j]
        for i in range(nf):
            acc = bf[i] * p[0, j]
            for m in range(nf):
                acc += af[i, m] * p[4 + m, j]
            tmp[4 + i, j] = acc
        tmp[last, j] = weight * p[0, j] + p[last, j]
    for i in range(nz):  # P = tmp Abar^T + Qbar (row i, columns j <= i)
        for j in range(min(i + 1, 4)):
            acc = tmp[i, 0] * a4[j, 0] + tmp[i, 1] * a4[j, 1] + tmp[i, 2] * a4[j, 2] \
                + tmp[i, 3] * a4[j, 3]
            if i < 4:
                acc += q4[i, j]
            p[i, j] = p[j, i] = acc
        for j in range(nf):
            if 4 + j > i:
                break
            acc = bf[j] * tmp[i, 0]
            for m in range(nf):
                acc += af[j, m] * tmp[i, 4 + m]
            p[i, 4 + j] = p[4 + j, i] = acc
        if i == last:
            p[last, last] = weight * tmp[last, 0] + tmp[last, last]


@numba.njit(cache=True)
def backward_filtered_variance(stored, gains, first_store, dt_s, g, af, bf, cf, d):  # noqa: PLR0913, PLR0917 (compiled)
    """Variance of the zero-phase filtered force at steps first_store .. nstep-1, N^2.

    The forward pass u = H x is part of the stored state ([X, xi]); the
    backward pass runs the same filter on u from the last sample down, its
    state zeta_k (before sample k) = Gamma_k Z(k) + (noise after k), so

        Var(y_f(k)) = d^2 Var(u_k) + cf S_k cf^T + 2 d cf Gamma_k P_k c_u^T
        S_{k-1} = Af S_k Af^T + sym(2 Af Gamma_k P_k c_u^T bf^T) + bf bf^T Var(u_k)
        Gamma_{k-1} = (Af Gamma_k + bf c_u) Abar(k-1)

    started, like sosfiltfilt's backward pass, at the filter's steady state
    for the last value, zeta = (I - Af)^-1 bf u(n-1) (scipy first runs the
    backward pass over a 3 (2 nsection + 1)-sample odd extension: the one
    approximation, confined to the record's last samples; docs/theory.md).
    """
    nstep = gains.shape[0]
    nf = af.shape[0]
    nz = 4 + nf
    cu = np.zeros(nz)
    cu[0] = d
    cu[4:] = cf
    zi = np.linalg.solve(np.eye(nf) - af, bf)
    last = stored[nstep - 1 - first_store]
    var_u = cu @ last @ cu
    gamma = np.outer(zi, cu)
    s = np.outer(zi, zi) * var_u
    out = np.empty(nstep - first_store)
    abar = np.zeros((nz, nz))
    a4 = np.empty((4, 4))
    q4 = np.empty((4, 4))
    qd0 = np.zeros((2, 2))
    pcu = np.empty(nz)
    cross = np.empty(nf)
    afc = np.empty(nf)
    stmp = np.empty((nf, nf))
    zero = np.zeros((nf, nf))
    mid = np.empty((nf, nz))
    for k in range(nstep - 1, first_store - 1, -1):
        pk = stored[k - first_store]
        _matmul(pk, cu.reshape(nz, 1), pcu.reshape(nz, 1), nz, nz, 1)
        var_u = 0.0
        for i in range(nz):
            var_u += cu[i] * pcu[i]
        _matmul(gamma, pcu.reshape(nz, 1), cross.reshape(nf, 1), nf, nz, 1)  # Cov(zeta_k, u_k)
        value = d * d * var_u
        for i in range(nf):
            value += 2.0 * d * cf[i] * cross[i]
            for j in range(nf):
                value += cf[i] * s[i, j] * cf[j]
        out[k - first_store] = value
        if k == first_store:
            break
        _matmul(af, cross.reshape(nf, 1), afc.reshape(nf, 1), nf, nf, 1)
        _sandwich(af, s, zero, stmp, s, nf)
        for i in range(nf):
            for j in range(nf):
                s[i, j] += afc[i] * bf[j] + bf[i] * afc[j] + bf[i] * bf[j] * var_u
        if k == nstep - 1 or gains[k - 1, 0] != gains[k, 0] or gains[k - 1, 1] != gains[k, 1]:
            step_matrices(gains[k - 1, 0], gains[k - 1, 1], dt_s, g, qd0, 0.0, a4, q4)
        abar[:4, :4] = a4
        abar[4:, 0] = bf
        abar[4:, 4:] = af
        _matmul(af, gamma, mid, nf, nf, nz)
        for i in range(nf):
            for j in range(nz):
                mid[i, j] += bf[i] * cu[j]
        _matmul(mid, abar, gamma, nf, nz, nz)
    return out


@numba.njit(cache=True)
def grid_covariance(grid_cov, grid_step):
    """(ng, ng) Cov(x0(grid i), x0(grid j)) of the unfiltered force from the grid states, N^2."""
    ng = grid_cov.shape[0]
    out = np.empty((ng, ng))
    col = np.empty((ng, 4))
    for i in range(ng):
        for m in range(4):
            col[i, m] = grid_cov[i, m, 0]  # Cov(X(t_i), x0(t_i))
        out[i, i] = col[i, 0]
    new = np.empty(4)
    for lag in range(1, ng):
        for i in range(ng - lag):
            step = grid_step[i + lag - 1]
            for m in range(4):
                new[m] = (step[m, 0] * col[i, 0] + step[m, 1] * col[i, 1]
                          + step[m, 2] * col[i, 2] + step[m, 3] * col[i, 3])
            col[i, :] = new  # Cov(X(t_{i+lag}), x0(t_i))
            out[i, i + lag] = out[i + lag, i] = new[0]
    return out
