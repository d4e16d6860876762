"""predict's full-state path: equal to the mode path for consensus, Monte Carlo for the others."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_config
from test_laws import TOY

from controllers import laws
from ipms_mj import cli, runner
from ipms_mj.config import ConfigError
from ipms_mj.theory.full_state import full_moments
from ipms_mj.theory.predict import predict, predict_full
from ipms_mj.theory.share_moments import share_moments

SHORT = ("trial.duration_s=3", "trial.control_rate_hz=500", "analysis.filter_hz=0",
         "analysis.steady_s=[2.0,3.0]", "analysis.transient_s=[1.0,2.0]")


@pytest.mark.parametrize("shares", [None, "shares.fixed=[0.2,0.3,0.25,0.25]"],
                         ids=["sampled", "fixed"])
def test_consensus_full_state_equals_the_mode_path(shares):
    """Both exact: the same moments by another order of the same sums.

    Rounding grows with the 1500 steps' products (about 1e-15 N^2 seen on
    0.2 N^2); 1e-11 relative leaves room and still fails on any term missing.
    """
    cfg = make_config(*SHORT, *([shares] if shares else []))
    modes, full = predict(cfg, ntrial=50), predict_full(cfg, ntrial=50)
    assert "path" not in modes["exactness"] and "path" in full["exactness"]
    for key, value in modes["covariances"].items():
        np.testing.assert_allclose(full["covariances"][key], value, rtol=0,
                                   atol=1e-11 * np.abs(value).max(), err_msg=key)
    assert full["rmse"]["mean_square"] == pytest.approx(modes["rmse"]["mean_square"], rel=1e-11)
    for key in ("across_trials", "pooled", "trial_means"):
        for name, value in modes["ucm"][key].items():
            assert full["ucm"][key][name] == pytest.approx(value, rel=1e-9), (key, name)


NTRIAL = 600


@pytest.mark.parametrize("kind", ["independent", "central"])
def test_full_state_moments_match_monte_carlo_within_4_sd(kind):
    """Mean and covariance of the forces at the window's last sample over NTRIAL trials.

    Fixed shares: the forces are Gaussian, so the sample mean has SD
    sqrt(C_ii / K) and the sample covariance's entry (i, j) has SD
    sqrt((C_ii C_jj + C_ij^2) / (K - 1)) (Wishart); each of the 14 numbers
    within 4 SD (a false alarm has odds below 1e-3 per run).
    """
    cfg = make_config(*SHORT, f"law.kind={kind}", "shares.fixed=[0.2,0.3,0.25,0.25]")
    fm = full_moments(cfg)
    mean, cov = fm.mean[-1], fm.sample_cov()[-1]
    force = runner.run(cfg, ntrial=NTRIAL, seed=8).signals["force"][:, -1]
    diag = np.diag(cov)
    assert np.all(np.abs(force.mean(axis=0) - mean) < 4 * np.sqrt(diag / NTRIAL))
    sd = np.sqrt((np.outer(diag, diag) + cov**2) / (NTRIAL - 1))
    assert np.all(np.abs(np.cov(force, rowvar=False) - cov) < 4 * sd), (
        np.cov(force, rowvar=False), cov)


def test_sampled_shares_enter_the_noise_free_mean_exactly():
    """Noise-free, each trial's force is the mean for its shares: mean + response (s - E s)."""
    cfg = make_config(*SHORT, "law.kind=central", "noise.enabled=false")
    fm = full_moments(cfg)
    trials = runner.run(cfg, ntrial=3, seed=2)
    dev = trials.shares - share_moments(cfg).mean
    want = fm.mean[-1] + dev @ fm.response[-1].T
    np.testing.assert_allclose(trials.signals["force"][:, -1], want, rtol=1e-9)


def test_predict_refuses_a_nonlinear_law_and_a_filter_in_one_line():
    laws.register(TOY)
    try:
        with pytest.raises(ConfigError, match=r"^law.kind: predict covers linear laws only"):
            predict(make_config(*SHORT, "law.kind=toy"), ntrial=10)
    finally:
        del laws.LAWS[TOY.name]
    with pytest.raises(ConfigError, match=r"^analysis.filter_hz: .* must be 0, got 15"):
        predict(make_config("law.kind=central"), ntrial=10)


def test_the_cli_prints_a_full_state_prediction(capsys):
    sets = [item for arg in (*SHORT, "law.kind=central") for item in ("--set", arg)]
    assert cli.main(["predict", *sets, "--trials", "50"]) == 0
    out = capsys.readouterr().out
    assert "ucm.trial_means.dv" in out and "n/a" in out
