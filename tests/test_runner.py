"""Batches: determinism, per-trial streams, shares, noise statistics, divergence."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_config
from numpy.testing import assert_allclose

from controllers import shares
from ipms_mj import runner
from ipms_mj.config import process_cov
from ipms_mj.plants.streams import Noise, trial_generators
from ipms_mj.trials import AGENT_SIGNALS


def _assert_same(a, b, rows_a=slice(None), rows_b=slice(None)):
    for name in AGENT_SIGNALS:
        np.testing.assert_array_equal(getattr(a, name)[rows_a], getattr(b, name)[rows_b],
                                      err_msg=name)
    np.testing.assert_array_equal(a.shares[rows_a], b.shares[rows_b])


def test_rerun_is_bit_identical(short_config):
    _assert_same(runner.run(short_config, ntrial=3, seed=9),
                 runner.run(short_config, ntrial=3, seed=9))


def test_seed_changes_the_run(short_config):
    a = runner.run(short_config, ntrial=1, seed=1)
    b = runner.run(short_config, ntrial=1, seed=2)
    assert not np.array_equal(a.measured, b.measured)


@pytest.mark.parametrize("chunk", [1, 3, 7])
def test_trial_alone_equals_trial_in_batch(short_config, chunk):
    batch = runner.run(short_config, ntrial=7, seed=21, chunk_size=chunk)
    for k in (0, 4, 6):
        alone = runner.run(short_config, ntrial=1, seed=21, first_trial=k)
        _assert_same(batch, alone, rows_a=slice(k, k + 1))
        assert alone.trial_index[0] == k


def test_fixed_shares_do_not_change_the_noise(short_config):
    fixed = make_config("trial.duration_s=2", "trial.control_rate_hz=500",
                        "shares.fixed=[0.4, 0.2, 0.2, 0.2]")
    a = runner.run(short_config, ntrial=2, seed=3)
    b = runner.run(fixed, ntrial=2, seed=3)
    # measured - force recovers the sensor noise up to the rounding of
    # measured = force + v: eps |measured| each, so 2 eps max|measured| apart.
    tol = 2 * np.finfo(float).eps * max(np.abs(a.measured).max(), np.abs(b.measured).max())
    assert_allclose(a.measured - a.force, b.measured - b.force, rtol=0, atol=tol)
    assert not np.array_equal(a.force, b.force)  # the shares did change the run
    assert_allclose(b.shares, [[0.4, 0.2, 0.2, 0.2]] * 2)


def test_sampled_shares_follow_the_truncated_normalised_normal():
    cfg = make_config()
    cov = np.array(cfg.shares.covariance)
    s = np.stack([shares.sample(trial_generators(0, k)[0], cov, max_draws=1000)
                  for k in range(2000)])
    assert np.all((s >= 0) & (s <= 1))
    assert_allclose(s.sum(axis=1), 1.0, rtol=1e-12)
    # Oracle: an independent rejection sampler (numpy's multivariate_normal) of
    # the same law with 1e5 draws. Truncation and normalisation move the means
    # off 1/N (C_m is not exchangeable), so compare with it: a share's sd is
    # <= 0.15, and the two means differ by 4 sd of their difference at most.
    rng = np.random.default_rng(12345)
    draws = rng.multivariate_normal(np.full(4, 0.25), cov, size=200_000)
    inside = draws[np.all((draws >= 0) & (draws <= 1), axis=1)][:100_000]
    oracle = inside / inside.sum(axis=1, keepdims=True)
    sd = oracle.std(axis=0)
    assert np.all(sd < 0.15)
    assert_allclose(s.mean(axis=0), oracle.mean(axis=0),
                    atol=4 * np.max(sd) * np.sqrt(1 / 2000 + 1 / 100_000))
    assert_allclose(np.cov(s.T), np.cov(oracle.T), atol=4 * np.max(sd) ** 2 * np.sqrt(2 / 2000))


def test_rejection_sampling_gives_up_with_a_clear_message():
    with pytest.raises(shares.SharesError, match="max_draws"):
        shares.sample(np.random.default_rng(0), np.eye(4) * 100.0, max_draws=5)


@pytest.mark.parametrize("correlated", [False, True])
def test_noise_has_the_configured_covariances(correlated):
    cfg = make_config()
    # The paper's Q_d has a correlation of only 5e-4 between force and rate
    # noise, below what 4e5 samples resolve; a correlated Q_d (0.6) checks the
    # Cholesky mixing itself.
    q_d = np.array([[1.0, 0.6], [0.6, 1.0]]) * 1e-4 if correlated else process_cov(cfg)
    gens = [trial_generators(0, k)[1] for k in range(50)]
    noise = Noise(gens, 4, q_d, cfg.noise.measurement_var)
    drawn = noise.block(0, 2000)  # (ntrial, nstep, 3, N)
    w, v = drawn[:, :, :2], drawn[:, :, 2]
    n = v.size
    # A sample variance of n normals has relative sd sqrt(2/n) = 0.0022; 5 sd.
    tol = 5 * np.sqrt(2.0 / n)
    assert_allclose(v.var(), cfg.noise.measurement_var, rtol=tol)
    cov = np.cov(np.moveaxis(w, 2, 0).reshape(2, -1))
    assert_allclose(np.diag(cov), np.diag(q_d), rtol=tol)
    # A sample covariance has sd <= sqrt(q00 q11 (1 + rho^2) / n); 5 sd.
    assert abs(cov[0, 1] - q_d[0, 1]) < 5 * np.sqrt(2 * q_d[0, 0] * q_d[1, 1] / n)


def test_noise_blocks_must_be_consecutive():
    noise = Noise.zeros(2, 4)
    noise.block(0, 10)
    with pytest.raises(ValueError, match="consecutive"):
        noise.block(20, 30)


def test_diverging_trial_is_reported_with_index_and_step():
    # 10 Hz control with eta = 1000: the discretised consensus loop is unstable
    # (|1 - eta dt| >> 1), so the state overflows to inf and then NaN.
    cfg = make_config("trial.control_rate_hz=10", "consensus.eta=1000")
    trials = runner.run(cfg, ntrial=2, seed=0)
    assert trials.failed.all()
    message = trials.failures[1]
    assert "trial 1" in message and "step" in message
    step = int(message.split("step ")[1].split()[0])
    assert np.isfinite(trials.force[1, :step]).all()
    # The reported step is the first bad one: a run that ends just before it
    # does not fail.
    dt = cfg.trial.dt_s
    shorter = make_config("trial.control_rate_hz=10", "consensus.eta=1000",
                          f"trial.duration_s={(step - 1) * dt}")
    assert not runner.run(shorter, ntrial=2, seed=0, first_trial=1).failed[0]


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"ntrial": 0}, "ntrial: must be an integer >= 1, got 0"),
    ({"seed": -1}, "seed: must be an integer >= 0, got -1"),
    ({"chunk_size": 0}, "chunk_size: must be an integer >= 1, got 0")])
def test_bad_run_arguments(short_config, kwargs, match):
    with pytest.raises(ValueError, match=match):
        runner.run(short_config, **kwargs)
