"""Trial-mean UCM and PCA (one point per trial, its mean over the steady window): known answers."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ipms_mj.analysis import format_report, step_response, subspaces, summarize

FS_HZ = 100.0
N = 4
WINDOWS = {"steady": (1.0, 2.99), "transient": (0.0, 1.0), "step_window": (0.0, 1.0)}
NSTEP = 300  # 0-2.99 s at 100 Hz; the steady window holds samples 100..299, T = 200
T_STEADY = 200


def _ucm_basis_cov(variances_ucm, variance_ort):
    """Covariance with the given variances along an orthonormal UCM basis and along 1/2."""
    sub = subspaces(N)
    return (sub.ucm * variances_ucm) @ sub.ucm.T + variance_ort * sub.ort @ sub.ort.T


SIGMA = _ucm_basis_cov([1.0, 0.6, 0.3], 0.002)
"""Planted trial-mean covariance, N^2: V_UCM = 1.9, V_ORT = 0.002 (like the paper's ratio)."""


def _forces(offsets, noise):
    """(K, NSTEP, N) forces: a common rise to 5 N, each trial's offset, within-trial noise.

    The rise is the same in every trial, so it leaves every trial-mean deviation unchanged.
    """
    rise = 5.0 * step_response(np.arange(NSTEP) / FS_HZ, 0.7, 9.0)
    return rise[None, :, None] + offsets[:, None, :] + noise


def _exact_offsets(rng, k, cov):
    """(k, N) offsets whose sample covariance (ddof 1) is exactly `cov` (to rounding)."""
    z = rng.normal(size=(k, N))
    z -= z.mean(axis=0)
    white = z @ np.linalg.inv(np.linalg.cholesky(np.cov(z, rowvar=False)).T)
    return white @ np.linalg.cholesky(cov).T


def _steady_noise(rng, k, sd):
    """Noise whose mean over the steady window is exactly zero in every trial and finger."""
    noise = rng.normal(0.0, sd, (k, NSTEP, N))
    noise[:, 100:] -= noise[:, 100:].mean(axis=1, keepdims=True)
    return noise


def _run(force, **kwargs):
    t = np.arange(NSTEP) / FS_HZ
    return summarize(t, force, target_force_n=5.0, filter_hz=None, **WINDOWS, **kwargs)


@pytest.mark.parametrize("jacobian", [None, [[1, 1, 1, 1], [-1, -1, 1, 1]]])
def test_trial_means_recover_an_exactly_planted_covariance(jacobian):
    # Offsets with sample covariance exactly SIGMA and noise that averages to exactly zero
    # over the window: the trial means' covariance is SIGMA up to rounding. Every number is
    # O(1) and comes from sums of ~1e4 terms, so rounding stays near 1e-13 relative:
    # rtol 1e-9 (atol 1e-12 N^2 for V_ORT-sized entries) leaves a wide margin.
    rng = np.random.default_rng(11)
    k = 60
    s = _run(_forces(_exact_offsets(rng, k, SIGMA), _steady_noise(rng, k, 0.5)),
             jacobian=jacobian)
    sub = subspaces(N, jacobian)
    v_ucm = np.trace(sub.ucm.T @ SIGMA @ sub.ucm)
    v_ort = np.trace(sub.ort.T @ SIGMA @ sub.ort)
    dv = (v_ucm / sub.n_ucm - v_ort / sub.n_ort) / ((v_ucm + v_ort) / N)
    got = s["ucm"]["trial_means"]
    assert_allclose([got["v_ucm"], got["v_ort"], got["v_tot"], got["dv"]],
                    [v_ucm, v_ort, v_ucm + v_ort, dv], rtol=1e-9, atol=1e-12)
    lower, upper = sub.dv_bounds
    assert got["dvz"] == pytest.approx(0.5 * np.log((dv - lower) / (upper - dv)), rel=1e-9)
    eig = np.sort(np.linalg.eigvalsh(SIGMA))[::-1]
    pca = s["pca"]["trial_means"]
    assert_allclose(pca["explained_variance_pct"], 100 * eig / eig.sum(), rtol=1e-9)
    # The planted PCs: three in the UCM (90 deg from span{1}), the last along 1 (0 deg).
    assert_allclose(pca["angle_deg"], [90, 90, 90, 0], atol=1e-5)
    # The pooled (per-sample) statistic adds the within-trial noise, 0.25 N^2 per direction
    # (times (T - 1)/T, its window mean removed): V_ORT + 0.25 n_ort, within 4 SD of a
    # variance from K T = 12000 samples (4 sqrt(2 / 12000) = 5 %).
    assert s["ucm"]["pooled"]["v_ort"] == pytest.approx(v_ort + 0.25 * sub.n_ort, rel=0.05)


def test_trial_means_estimate_the_covariance_of_sampled_offsets():
    # Offsets drawn from N(0, SIGMA), white noise of sd 0.3 N: the trial means have
    # covariance SIGMA + (0.3^2 / T) I exactly. A sample covariance with K - 1 dof has
    # SD(b'Sb) = b'Cb sqrt(2 / (K - 1)) for unit b (Wishart), 5.0 % for K = 800; the totals
    # V_UCM (3 directions) are tighter. Bound: 4 SD = 20 % (seeded, so never flaky; a
    # per-sample estimator is off by far more: here its V_ORT is ~40x; seed 5 lands 1.2 SD low).
    rng = np.random.default_rng(5)
    k, noise_sd = 800, 0.3
    offsets = rng.multivariate_normal(np.zeros(N), SIGMA, size=k)
    s = _run(_forces(offsets, rng.normal(0.0, noise_sd, (k, NSTEP, N))))
    expected = SIGMA + noise_sd**2 / T_STEADY * np.eye(N)
    sub = subspaces(N)
    got = s["ucm"]["trial_means"]
    rel = 4 * np.sqrt(2 / (k - 1))
    assert got["v_ort"] == pytest.approx(np.trace(sub.ort.T @ expected @ sub.ort), rel=rel)
    assert got["v_ucm"] == pytest.approx(np.trace(sub.ucm.T @ expected @ sub.ucm), rel=rel)
    eig = np.sort(np.linalg.eigvalsh(expected))[::-1]
    # Explained % of the three large PCs: each eigenvalue within 4 SD (20 %) moves its share
    # by at most ~7 percentage points of 53/32/16 %; the smallest, 0.11 %, within 20 %.
    pct = np.array(s["pca"]["trial_means"]["explained_variance_pct"])
    assert_allclose(pct[:3], 100 * eig[:3] / eig.sum(), atol=7.0)
    assert pct[3] == pytest.approx(100 * eig[3] / eig.sum(), rel=0.3)
    # Angles: the ORT eigenvector tilts by ~sqrt(l_ort l_ucm / K) / (l_ucm - l_ort) ~ 0.2 deg.
    angle = s["pca"]["trial_means"]["angle_deg"]
    assert min(angle[:3]) > 88.0 and angle[3] < 2.0


def test_one_trial_gives_null_trial_means_and_the_report_says_so():
    rng = np.random.default_rng(1)
    one = _run(_forces(_exact_offsets(rng, 5, SIGMA)[:1], rng.normal(0, 0.1, (1, NSTEP, N))))
    assert set(one["ucm"]["trial_means"].values()) == {None}
    assert set(one["pca"]["trial_means"].values()) == {None}
    assert one["details"]["pca"]["trial_means"] is None
    report = format_report(one)
    assert "trial_means    (needs 2 or more trials)" in report
    assert "PCA of the trial means" in report


def test_report_shows_the_trial_mean_numbers():
    rng = np.random.default_rng(2)
    s = _run(_forces(_exact_offsets(rng, 20, SIGMA), rng.normal(0, 0.1, (20, NSTEP, N))))
    report = format_report(s)
    tm = s["ucm"]["trial_means"]
    assert f"trial_means    {tm['v_ucm']:11.4g}  {tm['v_ort']:11.4g}" in report
    pct = s["pca"]["trial_means"]["explained_variance_pct"]
    after = report.split("PCA of the trial means")[1]
    assert f"{pct[0]:11.2f}" in after and f"{pct[3]:11.2f}" in after
