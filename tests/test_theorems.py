"""The source's two theorems and the steady state, on noise-free runs of the ideal plant."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_config
from numpy.testing import assert_allclose

from controllers import graphs
from ipms_mj import runner
from ipms_mj.config import law_params, presets


def _noise_free(duration_s: float, rate_hz: float, *extra: str, preset=None):
    return make_config("noise.enabled=false", f"trial.duration_s={duration_s}",
                       f"trial.control_rate_hz={rate_hz}", *extra, preset=preset)


def test_noise_free_estimates_equal_the_true_state():
    # zhat(0) = z(0) = 0 and no noise: every innovation is exactly zero.
    trials = runner.run(_noise_free(2, 500), ntrial=3, seed=1)
    np.testing.assert_array_equal(trials.estimate, trials.force)


@pytest.mark.parametrize("graph", ["complete", "ring"])
def test_theorem_1_average_follows_desired_response(graph):
    # The loop is the zero-order-hold discretisation of a continuous law whose
    # average error is identically zero, so the error is O(dt): halving dt must
    # halve it (first order), and it must decay with the poles of
    # A_d - (1/2) B_c B_c^T P_c once the step's transient is over.
    errors = []
    for rate in (250.0, 500.0, 1000.0):
        cfg = _noise_free(10, rate, f"consensus.graph={graph}")
        trials = runner.run(cfg, ntrial=2, seed=3)
        err = trials.estimate.mean(axis=2) - trials.desired
        errors.append(np.abs(err).max())
        slow = np.linalg.eigvals(law_params(cfg).task.error_dynamics()).real.max()
        assert slow < 0
        late = trials.t >= 5.0
        bound = errors[-1] * np.exp(slow * (trials.t[late] - 1.0)) + 1e-12
        assert np.all(np.abs(err[:, late]) <= bound)
    # First order: halving dt halves the error, up to the next term, O(dt^2),
    # which at these steps moves the ratio by well under 1 % (measured 2.0075
    # and 2.0037); 2 % leaves room for it and fails any other order.
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert_allclose(ratios, 2.0, rtol=0.02)


def _disagreement_poles(adjacency: np.ndarray, eta: float) -> tuple[float, float]:
    """(slowest, its fast partner) of x'' + eta lam x' + lam x = 0 over the nonzero
    eigenvalues lam of L/N (the slow root -2/(eta + sqrt(eta^2 - 4/lam)) gets
    slower as lam grows, so the largest eigenvalue can set it)."""
    lap = graphs.laplacian(adjacency)
    pairs = [np.sort(np.roots([1.0, eta * lam, lam]).real)
             for lam in np.sort(np.linalg.eigvalsh(lap / len(lap)))[1:]]
    fast, slow = max(pairs, key=lambda p: p[1])
    return slow, fast


@pytest.mark.parametrize("graph", ["complete", "ring"])
def test_theorem_2_disagreement_vanishes(graph):
    cfg = _noise_free(150, 100, f"consensus.graph={graph}")
    trials = runner.run(cfg, ntrial=3, seed=4)
    y_t = cfg.task.target_force_n
    dev = trials.estimate - y_t * trials.shares[:, None, :]
    disagreement = dev - dev.mean(axis=2, keepdims=True)
    slow, fast = _disagreement_poles(cfg.adjacency(), cfg.consensus.eta)
    if graph == "complete":
        assert -0.138 < slow < -0.136  # model.md: about -0.137 1/s, eta = 7.41
    # Each mode starts at rest with |x0| < y_t (yhat(0) = 0, shares in [0, 1])
    # and decays as x0 (fast e^{slow t} - slow e^{fast t}) / (fast - slow), the
    # slow part's constant fast / (fast - slow) ~ 1.02; the 100 Hz discretisation
    # moves the pole by O(dt slow^2) ~ 2e-4 1/s, e^{2e-4 x 150} ~ 1.03. Factor 2.
    constant = fast / (fast - slow)
    bound = 2 * constant * y_t * np.exp(slow * trials.t[-1])
    assert np.abs(disagreement[:, -1]).max() < bound
    assert bound < 1e-7


def test_steady_state_each_finger_at_its_share():
    # Noise-free steady state: y_i = y_d(inf) + y_t (s_i - 1/N); with (zeta, wn)
    # the desired response settles at exactly y_t.
    cfg = _noise_free(150, 100, preset=presets.preset("paper-zeta-wn"))
    trials = runner.run(cfg, ntrial=3, seed=5)
    y_t, n = cfg.task.target_force_n, cfg.nagent
    expected = y_t + y_t * (trials.shares - 1.0 / n)
    assert_allclose(trials.force[:, -1], expected, atol=1e-6)  # slow pole: ~2e-9 N left


def test_steady_state_of_printed_matrices_is_their_dc_gain():
    # The printed B_d = 82.004 over a0 = 82 puts the desired average at y_t * 82.004 / 82.
    cfg = _noise_free(150, 100)
    trials = runner.run(cfg, ntrial=1, seed=6)
    y_dc = cfg.task.target_force_n * 82.004 / 82.0
    assert_allclose(trials.desired[-1], y_dc, rtol=1e-12)
    assert_allclose(trials.force[0, -1], y_dc + 5.0 * (trials.shares[0] - 0.25), atol=1e-6)


def test_u_par_and_u_perp_decompose_u(short_config):
    trials = runner.run(short_config, ntrial=4, seed=7)
    u, n = trials.u, trials.nagent
    # u_par = (1/N) 1 1^T u = a_task 1 and 1^T u_perp = 0, to rounding: u_perp
    # is a sum of 2N + 1 terms each at most |u| in size (|L|/N (|yhat| + eta
    # |ydothat|) and the share bias), so (2N + 1) eps |u| per sum, a margin of 4.
    tol = 4 * (2 * n + 1) * n * np.finfo(float).eps * np.abs(u).max()
    projected = np.broadcast_to(u.mean(axis=2, keepdims=True), u.shape)
    assert_allclose(trials.u_par, projected, rtol=0, atol=tol)
    assert_allclose(trials.u_perp.sum(axis=2), 0.0, rtol=0, atol=tol)
    assert_allclose(trials.u_par + trials.u_perp, u, rtol=0, atol=tol)
    assert np.abs(trials.u_perp).max() > 1e3 * tol  # the test is not vacuous
