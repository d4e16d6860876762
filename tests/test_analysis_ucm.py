"""UCM analysis: planted variances are recovered, and the properties hold."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from numpy.testing import assert_allclose

from ipms_mj.analysis import (
    AnalysisError,
    Deviations,
    covariance,
    subspaces,
    ucm_across_trials,
    ucm_pooled,
)

N = 4


def _planted(rng, ntrial, nstep, sd_ucm, sd_ort, *, trajectory):
    """Forces = trajectory + UCM part (N-1 iid coordinates, sd_ucm) + ORT part (sd_ort)."""
    sub = subspaces(N)
    ucm = rng.normal(0.0, sd_ucm, (ntrial, nstep, N - 1)) @ sub.ucm.T
    ort = rng.normal(0.0, sd_ort, (ntrial, nstep, 1)) @ sub.ort.T
    return trajectory + ucm + ort, sub


def _dv(v_ucm, v_ort, n_ucm=N - 1, n_ort=1):
    return (v_ucm / n_ucm - v_ort / n_ort) / ((v_ucm + v_ort) / N)


@pytest.mark.parametrize("mode", ["across_trials", "pooled"])
def test_planted_variances_are_recovered(mode):
    ntrial, nstep, sd_ucm, sd_ort = 50, 2000, 0.3, 0.1
    rng = np.random.default_rng(20240601)
    t = np.linspace(0.0, 1.0, nstep)[:, None]
    # Across trials, any trajectory shared by all trials is removed; pooled needs a
    # constant mean (a trajectory would add its own variance).
    trajectory = 5.0 + (np.sin(2 * np.pi * t) * [1.0, -0.5, 0.2, 0.7] if mode == "across_trials"
                        else 0.0)
    x, sub = _planted(rng, ntrial, nstep, sd_ucm, sd_ort, trajectory=trajectory)
    if mode == "across_trials":
        result, _ = ucm_across_trials(x, sub)
        dof = nstep * (ntrial - 1)  # T samples, each with ntrial - 1 dof
    else:
        result = ucm_pooled(x, sub)
        dof = ntrial * nstep - 1
    v_ucm, v_ort = (N - 1) * sd_ucm**2, sd_ort**2
    # Each estimate is sigma^2 chi^2_nu / nu per dimension; V_UCM pools N-1 independent
    # dimensions. Relative sd of a chi^2_nu / nu variance: sqrt(2 / nu). 5 sd (here
    # 0.6 % for V_UCM, 1.0 % for V_ORT): a seeded run cannot flake, and a wrong
    # normalisation (a factor (K-1)/K = 2 % for K = 50 trials, or a per-dimension
    # instead of a total V_UCM, a factor 3) is outside it.
    rel_ucm, rel_ort = np.sqrt(2 / ((N - 1) * dof)), np.sqrt(2 / dof)
    assert_allclose(result.v_ucm, v_ucm, rtol=5 * rel_ucm)
    assert_allclose(result.v_ort, v_ort, rtol=5 * rel_ort)
    assert_allclose(result.v_tot, result.v_ucm + result.v_ort, rtol=1e-12)
    # dV by the delta method: sd(dV)^2 = sum (d dV / d V)^2 sd(V)^2, V_UCM and V_ORT
    # independent (orthogonal Gaussian components).
    eps = 1e-6
    d_ucm = (_dv(v_ucm * (1 + eps), v_ort) - _dv(v_ucm, v_ort)) / (v_ucm * eps)
    d_ort = (_dv(v_ucm, v_ort * (1 + eps)) - _dv(v_ucm, v_ort)) / (v_ort * eps)
    sd_dv = np.hypot(d_ucm * rel_ucm * v_ucm, d_ort * rel_ort * v_ort)
    assert_allclose(result.dv, _dv(v_ucm, v_ort), atol=5 * sd_dv)
    assert result.n_ucm == N - 1 and result.n_ort == 1


def test_two_task_jacobian_uses_its_dimensions():
    """Total force and moment (lever arms -1, -1, 1, 1): ORT dim 2, UCM dim N - 2."""
    jac = np.array([[1.0, 1.0, 1.0, 1.0], [-1.0, -1.0, 1.0, 1.0]])
    sub = subspaces(N, jac)
    assert (sub.n_ort, sub.n_ucm) == (2, 2)
    assert sub.dv_bounds == (-2.0, 2.0)
    assert_allclose(jac @ sub.ucm, 0.0, atol=1e-12)  # UCM = null space of J
    assert_allclose(sub.ort.T @ sub.ort, np.eye(2), atol=1e-12)
    rng = np.random.default_rng(3)
    x = 5.0 + rng.normal(0.0, 0.2, (30, 400, 2)) @ sub.ucm.T  # variance only in the UCM
    result, _ = ucm_across_trials(x, sub)
    assert result.dv == pytest.approx(2.0)  # the upper bound N / n_ucm
    assert result.dvz == np.inf


def test_variance_only_in_ort_reaches_the_lower_bound():
    sub = subspaces(N)
    x = 5.0 + np.random.default_rng(4).normal(0.0, 0.2, (10, 50, 1)) @ sub.ort.T
    result = ucm_pooled(x, sub)
    assert result.dv == pytest.approx(-N)
    assert result.dvz == -np.inf


def test_series_averages_to_the_window_values():
    rng = np.random.default_rng(5)
    x, sub = _planted(rng, 8, 30, 0.3, 0.1, trajectory=5.0)
    result, series = ucm_across_trials(x, sub)
    assert series.v_ucm.shape == (30,)
    assert_allclose(series.v_ucm.mean(), result.v_ucm, rtol=1e-12)
    assert_allclose(series.v_ort.mean(), result.v_ort, rtol=1e-12)
    # Oracle, a plain loop: at each sample, the variance of the projections.
    for j in (0, 17, 29):
        dev = x[:, j] - x[:, j].mean(axis=0)
        assert_allclose(series.v_ort[j], np.sum((dev @ sub.ort) ** 2) / 7, rtol=1e-10)
        assert_allclose(series.dv[j], _dv(series.v_ucm[j], series.v_ort[j]), rtol=1e-10)


def test_bad_input_errors():
    x = np.ones((1, 10, N))
    with pytest.raises(AnalysisError, match=r"at least 2 trials .* got 1"):
        ucm_across_trials(x, subspaces(N))
    with pytest.raises(AnalysisError, match=r"jacobian .* nagent = 4 .* got shape \(1, 3\)"):
        subspaces(N, np.ones((1, 3)))
    with pytest.raises(AnalysisError, match=r"rank in \[1, 3\].* got rank 0"):
        subspaces(N, np.zeros((1, N)))
    with pytest.raises(AnalysisError, match=r"rank in \[1, 3\].* got rank 4"):
        subspaces(N, np.eye(N))
    with pytest.raises(AnalysisError, match=r"nagent = 4 .* got shape \(2, 10, 3\)"):
        ucm_across_trials(np.ones((2, 10, 3)), subspaces(N))
    with pytest.raises(AnalysisError, match="V_TOT = 0"):
        ucm_pooled(np.ones((3, 10, N)), subspaces(N))


# --- properties ----------------------------------------------------------------------

# Multiples of 1/8 in [-50, 50]: varied, and no variance that underflows to zero.
_VALUE = st.integers(-400, 400).map(lambda i: i / 8)


@st.composite
def _batches(draw, min_trials=2):
    ntrial = draw(st.integers(min_trials, 6))
    nstep = draw(st.integers(2, 8))
    nagent = draw(st.integers(2, 5))
    x = draw(arrays(np.float64, (ntrial, nstep, nagent), elements=_VALUE))
    return x


@st.composite
def _jacobians(draw, nagent):
    m = draw(st.integers(1, nagent - 1))
    return draw(arrays(np.float64, (m, nagent), elements=st.floats(-3.0, 3.0)))


def _scale2(x):
    """Square of the data's magnitude: the size of rounding errors in variances / eps."""
    return (1.0 + np.abs(x).max()) ** 2


def _results(x, sub):
    return ucm_across_trials(x, sub)[0], ucm_pooled(x, sub)


@settings(max_examples=100, deadline=None)
@given(data=st.data())
def test_properties_any_jacobian(data):
    """dV within [-N/n_ort, N/n_ucm]; V_UCM + V_ORT = V_TOT = trace of the covariance."""
    x = data.draw(_batches())
    nagent = x.shape[2]
    jac = data.draw(st.one_of(st.none(), _jacobians(nagent)))
    try:
        sub = subspaces(nagent, jac)
    except AnalysisError:
        assume(False)  # rank 0 or N: no UCM analysis exists (tested above)
    assume(np.ptp(x, axis=0).max() > 0)  # no variance at all is an error (tested above)
    lower, upper = sub.dv_bounds
    # The ORT projector from the Jacobian alone (not from the code's bases).
    jac_full = np.ones((1, nagent)) if jac is None else np.asarray(jac, dtype=float)
    ort = np.linalg.pinv(jac_full) @ jac_full
    rounding = 1e-9 * _scale2(x)  # eps-level sums over up to 1e4 samples, with margin
    for mode, result in zip(("across_trials", "pooled"), _results(x, sub), strict=True):
        cov = covariance(x, Deviations(mode))
        # V_ORT = tr(P C), V_UCM = tr((I - P) C): independent of the code's SVD bases.
        assert_allclose(result.v_ort, np.trace(ort @ cov), rtol=1e-9, atol=rounding)
        assert_allclose(result.v_ucm, np.trace((np.eye(nagent) - ort) @ cov), rtol=1e-9,
                        atol=rounding)
        assert_allclose(result.v_tot, np.trace(cov), rtol=1e-9, atol=rounding)
        # dV from the definition, unclipped: the code's clip to the bounds may only
        # remove rounding, so the definition itself must lie within them.
        if result.v_tot > 1e-6 * _scale2(x):
            raw = ((result.v_ucm / sub.n_ucm - result.v_ort / sub.n_ort)
                   / (result.v_tot / nagent))
            assert lower - 1e-9 <= raw <= upper + 1e-9
            assert_allclose(result.dv, raw, rtol=1e-9, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(x=_batches(), data=st.data())
def test_invariant_to_finger_permutation(x, data):
    nagent = x.shape[2]
    perm = data.draw(st.permutations(range(nagent)))
    assume(np.ptp(x, axis=0).max() > 0)
    sub = subspaces(nagent)  # total force: 1_N is unchanged by the permutation
    tol = 1e-9 * _scale2(x)
    for a, b in zip(_results(x, sub), _results(x[:, :, perm], sub), strict=True):
        assert_allclose([a.v_ucm, a.v_ort, a.v_tot], [b.v_ucm, b.v_ort, b.v_tot],
                        rtol=1e-9, atol=tol)
        if a.v_tot > 1e-6 * _scale2(x):  # dV is a ratio: only meaningful with variance
            assert_allclose(a.dv, b.dv, rtol=1e-6, atol=1e-6)


@settings(max_examples=100, deadline=None)
@given(x=_batches(), data=st.data())
def test_across_trials_invariant_to_a_common_offset(x, data):
    """Adding the same (nstep, nagent) offset to every trial changes nothing."""
    offset = data.draw(arrays(np.float64, x.shape[1:], elements=_VALUE))
    assume(np.ptp(x, axis=0).max() > 0)
    sub = subspaces(x.shape[2])
    a, series_a = ucm_across_trials(x, sub)
    b, series_b = ucm_across_trials(x + offset, sub)
    tol = 1e-9 * _scale2(np.abs(x) + np.abs(offset))
    assert_allclose([a.v_ucm, a.v_ort], [b.v_ucm, b.v_ort], rtol=1e-9, atol=tol)
    assert_allclose(series_a.v_tot, series_b.v_tot, rtol=1e-9, atol=tol)
    if a.v_tot > 1e-6 * _scale2(np.abs(x) + np.abs(offset)):
        assert_allclose(a.dv, b.dv, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("jacobian", [None, [[1, 1, 1, 1], [-1, -1, 1, 1]]])
def test_conversions_to_other_normalisations_stated_in_the_docs(jacobian):
    """docs/statistics.md section 8: dV gives rho = V_UCM / V_TOT and r = v_UCM / v_ORT."""
    sub = subspaces(N, jacobian)
    rng = np.random.default_rng(6)
    x = rng.normal(size=(10, 40, N)) * [1.0, 0.5, 2.0, 0.8]
    result = ucm_pooled(x, sub)
    n_u, n_o = sub.n_ucm, sub.n_ort
    rho = (result.dv / N + 1 / n_o) / (1 / n_u + 1 / n_o)
    assert_allclose(rho, result.v_ucm / result.v_tot, rtol=1e-12)
    r = (N + n_o * result.dv) / (N - n_u * result.dv)
    assert_allclose(r, (result.v_ucm / n_u) / (result.v_ort / n_o), rtol=1e-12)
    # The Latash-lab index from per-dimension variances is dV itself.
    per_dim = (result.v_ucm / n_u - result.v_ort / n_o) / (result.v_tot / N)
    assert_allclose(per_dim, result.dv, rtol=1e-12)
