"""ipms_mj.theory against exact references: Lyapunov, the noise-free loop, the filter's matrix."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy import signal

from ipms_mj import config as config_mod
from ipms_mj import runner
from ipms_mj.analysis import Deviations, covariance, lowpass, rmse_per_trial, window_slice
from ipms_mj.analysis.ucm import subspaces, ucm_from_covariance
from ipms_mj.cli import main
from ipms_mj.theory import kernels, predict
from ipms_mj.theory.filtering import filter_model, filtfilt_adjoint
from ipms_mj.theory.mode_moments import mean_force
from ipms_mj.theory.modes import decompose


def _config(*assignments: str) -> config_mod.Config:
    return config_mod.from_dict(config_mod.parse_set(list(assignments)))


SHORT = ("trial.duration_s=2.0", "analysis.steady_s=[1.0,2.0]", "analysis.transient_s=[0.5,1.0]")


def test_stationary_covariance_equals_discrete_lyapunov():
    """With the final gain held, the recursions converge to the Lyapunov solutions.

    100 s at 1 kHz: the slowest mode (pole -0.137/s, variance -0.27/s) has
    converged to e^-24 ~ 4e-11 of its value, so rtol 1e-8. The filtered force
    deep inside the record (5 s from its end, 300 filter time constants) has
    the zero-phase filter's spectrum |H|^4 S, the stationary variance of the
    force passed twice, causally, through H (the Lyapunov solution of that
    cascade).
    """
    cfg = _config()
    law = config_mod.law_params(cfg)
    modes = decompose(law)
    nstep = 100_000
    gains = np.tile(law.gains[-1], (nstep, 1))
    q_d, r_var = config_mod.process_cov(cfg), cfg.noise.measurement_var
    flt = filter_model(cfg.trial.control_rate_hz, 15.0)
    a4, q4 = np.empty((4, 4)), np.empty((4, 4))
    first = nstep - 10_000
    for c in range(modes.nclass):
        g = modes.rows[c]
        kernels.step_matrices(gains[0, 0], gains[0, 1], law.dt_s, g, q_d, r_var, a4, q4)
        lyap = scipy.linalg.solve_discrete_lyapunov(a4, q4)
        stored, _, _, _ = kernels.forward_covariance(
            gains, law.dt_s, g, q_d, r_var, flt.af, flt.bf, np.zeros(nstep), first - 2000,
            first, np.array([first]))
        np.testing.assert_allclose(stored[-1, :4, :4], lyap, rtol=1e-8, atol=0)
        # X, first pass xi1 (input x0), second pass xi2 (input u = cf xi1 + d x0)
        nf = len(flt.af)
        big = np.zeros((4 + 2 * nf, 4 + 2 * nf))
        big[:4, :4] = a4
        big[4:4 + nf, 0] = flt.bf
        big[4:4 + nf, 4:4 + nf] = flt.af
        big[4 + nf:, 0] = flt.bf * flt.d
        big[4 + nf:, 4:4 + nf] = np.outer(flt.bf, flt.cf)
        big[4 + nf:, 4 + nf:] = flt.af
        qbig = np.zeros_like(big)
        qbig[:4, :4] = q4
        cascade = scipy.linalg.solve_discrete_lyapunov(big, qbig)
        out = np.zeros(4 + 2 * nf)
        out[0] = flt.d * flt.d
        out[4:4 + nf] = flt.d * flt.cf
        out[4 + nf:] = flt.cf
        filtered = kernels.backward_filtered_variance(stored, gains, first, law.dt_s, g, flt.af,
                                                      flt.bf, flt.cf, flt.d)
        np.testing.assert_allclose(filtered[5000], out @ cascade @ out, rtol=1e-8, atol=0)


def test_noise_free_mean_equals_a_deterministic_run():
    """The modes' mean recursion reproduces the simulated noise-free loop.

    Same arithmetic in another order (mode coordinates vs agents): rounding of
    1e-16 relative per operation over 2001 stable steps stays far below 1e-10 N.
    """
    cfg = _config(*SHORT, "noise.enabled=false", "consensus.graph=ring",
                  "shares.fixed=[0.4,0.3,0.2,0.1]")
    trials = runner.run(cfg, ntrial=1)
    law = config_mod.law_params(cfg)
    mean = mean_force(law, decompose(law), trials.shares[0])
    np.testing.assert_allclose(mean, trials.force[0], rtol=0, atol=1e-10)
    assert np.abs(trials.force[0]).max() > 1.0  # the comparison is not of zeros


def test_noise_free_prediction_equals_the_analysis_of_a_deterministic_run():
    """With no noise and fixed shares the filtered forces are deterministic: pooled
    covariance, C_m and RMSE of any K equal the analysis of the run (rounding: 1e-9)."""
    cfg = _config(*SHORT, "noise.enabled=false", "shares.fixed=[0.4,0.3,0.2,0.1]")
    ntrial = 3
    trials = runner.run(cfg, ntrial=ntrial)
    fs = cfg.trial.control_rate_hz
    force = lowpass(np.ascontiguousarray(trials.force), fs, cutoff_hz=cfg.analysis.filter_hz)
    steady = force[:, window_slice(trials.t, cfg.analysis.steady_s, name="steady")]
    pred = predict(cfg, ntrial=ntrial)
    pooled = covariance(steady, Deviations.POOLED)
    np.testing.assert_allclose(pred["covariances"]["pooled"], pooled, rtol=1e-9, atol=1e-12)
    within = covariance(steady, Deviations.WITHIN_TRIAL)
    np.testing.assert_allclose(pred["estimates"]["c_m"], within, rtol=1e-9, atol=1e-12)
    res = ucm_from_covariance(pooled, subspaces(cfg.nagent))
    assert pred["ucm"]["pooled"]["v_ucm"] == pytest.approx(res.v_ucm, rel=1e-9)
    assert pred["rmse"]["mean"] == pytest.approx(rmse_per_trial(steady, 5.0)[0], rel=1e-9)
    assert pred["ucm"]["trial_means"]["dv"] is None  # no variance across trials


def test_filtfilt_adjoint_is_the_transpose_of_sosfiltfilt():
    sos = signal.butter(2, 15.0, fs=1000.0, output="sos")
    n = 300
    phi = signal.sosfiltfilt(sos, np.eye(n), axis=0)  # column j = response to e_j
    v = np.random.default_rng(0).standard_normal(n)
    np.testing.assert_allclose(filtfilt_adjoint(sos, v), phi.T @ v, rtol=0, atol=1e-12)


def test_filtered_variance_near_the_record_end_is_close_to_the_exact_one():
    """The one approximation of the expectations: the backward pass starts at the last
    sample instead of after scipy's 9-sample odd extension. Against the exact
    Phi Cov Phi^T on a 0.6 s record, the means of the variance over the last 0.3 s
    agree to 1e-3 (measured -4.4e-4 and -5.9e-4), and to 1e-4 more than 150
    samples before the end (measured 4e-6; docs/theory.md)."""
    cfg = _config("trial.duration_s=0.6", "analysis.steady_s=[0.3,0.6]",
                  "analysis.transient_s=[0.1,0.3]", "shares.fixed=[0.25,0.25,0.25,0.25]")
    law = config_mod.law_params(cfg)
    modes = decompose(law)
    n = law.nstep
    q_d, r_var = config_mod.process_cov(cfg), cfg.noise.measurement_var
    flt = filter_model(1000.0, 15.0)
    win = slice(300, n)
    for c in range(modes.nclass):
        # dense covariance of the unfiltered force from the same step matrices
        steps, noises = np.empty((n, 4, 4)), np.empty((n, 4, 4))
        for k in range(n):
            kernels.step_matrices(law.gains[k, 0], law.gains[k, 1], law.dt_s, modes.rows[c],
                                  q_d, r_var, steps[k], noises[k])
        cov, p = np.zeros((n, n)), np.zeros((4, 4))
        cols = np.zeros((4, n))  # column j: Cov(X(k), x0(j)) for j <= k
        for k in range(n):
            cols[:, k] = p[:, 0]
            cov[k, :k + 1] = cov[:k + 1, k] = cols[0, :k + 1]
            cols[:, :k + 1] = steps[k] @ cols[:, :k + 1]
            p = steps[k] @ p @ steps[k].T + noises[k]
        phi = signal.sosfiltfilt(flt.sos, np.eye(n), axis=0)
        exact = np.einsum("ij,jk,ik->i", phi, cov, phi)[win]
        stored, _, _, _ = kernels.forward_covariance(
            law.gains, law.dt_s, modes.rows[c], q_d, r_var, flt.af, flt.bf, np.zeros(n), 0,
            win.start, np.array([win.start]))
        approx = kernels.backward_filtered_variance(stored, law.gains, win.start, law.dt_s,
                                                    modes.rows[c], flt.af, flt.bf, flt.cf, flt.d)
        assert approx.mean() == pytest.approx(exact.mean(), rel=1e-3)
        np.testing.assert_allclose(approx[:-150], exact[:-150], rtol=1e-4)


def test_cli_predict_writes_json(tmp_path, capsys):
    out = tmp_path / "pred.json"
    assert main(["predict", "--set", *SHORT, "--trials", "50", "--json", str(out)]) == 0
    assert "ucm.trial_means.dv" in capsys.readouterr().out
    assert out.exists()


@pytest.mark.parametrize("argv", [["--trials", "1"], ["--set", "analysis.steady_s=[1.0,30.0]"]])
def test_cli_predict_bad_input_exits_2(argv, capsys):
    assert main(["predict", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("ipms-mj predict: error:")
