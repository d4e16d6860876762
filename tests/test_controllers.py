"""controllers/ against oracles: filterpy per agent, closed forms, the node-level law."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from conftest import make_config
from filterpy.kalman import KalmanFilter
from numpy.testing import assert_allclose

from controllers import consensus, estimation, graphs
from controllers.law import StepLog, TeamController
from controllers.task_level import normal_form, riccati, riccati_residual
from ipms_mj import runner
from ipms_mj.laws import law_params, process_cov

EPS = np.finfo(float).eps


def test_batched_estimator_matches_per_agent_filterpy_loop():
    # Oracle: one filterpy KalmanFilter per agent fed the same measurements and
    # commands, long enough (20 s at 500 Hz) to pass the step where the gain
    # sequence stops and its last gain is held. Both compute the same recursion
    # in another order; the filter is contractive, so rounding stays at a few
    # eps |state| per step and does not build up: 64 eps max|state|.
    cfg = make_config("trial.duration_s=20", "trial.control_rate_hz=500")
    assert len(estimation.gain_sequence(cfg.trial.dt_s, process_cov(cfg),
                                        cfg.noise.measurement_var, np.eye(2),
                                        cfg.trial.nstep).gains) < cfg.trial.nstep
    trials = runner.run(cfg, ntrial=1, seed=11)
    dt = cfg.trial.dt_s
    f_mat, b_vec = estimation.discrete_plant(dt)
    for trial in range(trials.ntrial):
        for agent in range(trials.nagent):
            kf = KalmanFilter(dim_x=2, dim_z=1)
            kf.F, kf.B = f_mat, b_vec[:, None]
            kf.H, kf.Q = estimation.H.copy(), process_cov(cfg)
            kf.R = np.array([[cfg.noise.measurement_var]])
            kf.P = np.array(cfg.estimation.p0, dtype=float)
            est = np.empty((trials.nstep, 2))
            for k in range(trials.nstep):
                kf.update(trials.measured[trial, k, agent])
                est[k] = kf.x[:, 0]
                kf.predict(u=trials.u[trial, k, agent])
            eps = np.finfo(float).eps
            assert_allclose(trials.estimate[trial, :, agent], est[:, 0], rtol=0,
                            atol=64 * eps * np.abs(est[:, 0]).max())
            assert_allclose(trials.estimate_rate[trial, :, agent], est[:, 1], rtol=0,
                            atol=64 * eps * np.abs(est[:, 1]).max())


def test_gain_sequence_stops_at_an_exact_fixed_point_and_matches_the_dare():
    cfg = make_config()
    dt = cfg.trial.dt_s
    q_d = process_cov(cfg)
    seq = estimation.gain_sequence(dt, q_d, cfg.noise.measurement_var, np.eye(2), 10**6)
    assert len(seq.gains) < 10**6  # it did stop early
    f_mat, _ = estimation.discrete_plant(dt)
    # Steady-state prior covariance from the discrete algebraic Riccati equation (closed form).
    p_prior = scipy.linalg.solve_discrete_are(f_mat.T, estimation.H.T, q_d,
                                              np.array([[cfg.noise.measurement_var]]))
    gain = p_prior @ estimation.H.T / (p_prior[0, 0] + cfg.noise.measurement_var)
    assert_allclose(seq.gains[-1], gain[:, 0], rtol=1e-8)  # DARE solver accuracy


def test_van_loan_covariance_closed_form():
    dt, q = 1e-3, 0.095
    q_d = estimation.process_noise_cov(dt, q)
    expected = q * np.array([[dt + dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    assert_allclose(q_d, expected, rtol=1e-12)
    assert_allclose(estimation.process_noise_cov(dt, q, van_loan=False), q * dt * np.eye(2))


def test_riccati_solution_has_zero_residual_and_stabilises():
    cfg = make_config()
    a_d, b_d = cfg.task.desired_matrices()
    alpha, gamma = normal_form(a_d, b_d)
    assert_allclose(alpha, [-82.0, -13.04])
    assert gamma == pytest.approx(82.004)
    q_task = np.array(cfg.task.q_task)
    p_c = riccati(alpha, q_task)
    # The residual written out here, independently of the code's A = A_c + B_c alpha_d:
    a = np.array([[0.0, 1.0], [alpha[0], alpha[1]]])
    b = np.array([[0.0], [1.0]])
    residual = p_c @ a + a.T @ p_c - p_c @ b @ b.T @ p_c + q_task
    norm = np.linalg.norm
    rounding = 64 * np.finfo(float).eps * (2 * norm(p_c) * norm(a) + norm(p_c) ** 2 + norm(q_task))
    assert_allclose(residual, 0.0, atol=rounding)
    assert_allclose(riccati_residual(p_c, alpha, q_task), residual, atol=rounding)
    assert np.linalg.eigvalsh(p_c).min() > 0
    assert np.linalg.eigvals(law_params(cfg).task.error_dynamics()).real.max() < 0


def test_consensus_form_equals_node_level_law_on_the_complete_graph():
    rng = np.random.default_rng(0)
    cfg = make_config("trial.duration_s=0.01")
    params = law_params(cfg)
    n, ntrial, y_t, eta = cfg.nagent, 5, cfg.task.target_force_n, cfg.consensus.eta
    shares = rng.dirichlet(np.ones(n), ntrial)
    ctrl = TeamController(params, shares)
    ctrl.prior[...] = rng.normal(5.0, 1.0, (2, ntrial, n))
    meas = rng.normal(5.0, 1.0, (ntrial, n))
    rec = StepLog.empty(10, ntrial, n)
    ctrl.step(3, meas, rec)
    yh, ydh = rec.estimate[3]
    out = type("Step", (), {"a_task": rec.a_task[3], "u": rec.u[3], "u_perp": rec.u_perp[3]})
    zbar = np.stack([yh.mean(axis=1), ydh.mean(axis=1)], axis=1)
    zd = params.task.desired[3]
    p_c, alpha, gamma = params.task.p_c, params.task.alpha_d, params.task.gamma_d
    # a_task = alpha_d zbar + gamma_d y_t - (1/2) B^T P_c (zbar - zd)
    a_task = zbar @ alpha + gamma * y_t - 0.5 * (zbar - zd) @ p_c[1]
    # u_i = a_task + (ybar - yhat_i) + eta (ybardot - ydothat_i) - y_t (1/N - s_i)
    node = (a_task[:, None] + (zbar[:, :1] - yh) + eta * (zbar[:, 1:] - ydh)
            - y_t * (1.0 / n - shares))
    assert_allclose(out.a_task, a_task, rtol=1e-12)
    assert_allclose(out.u, node, rtol=1e-12, atol=1e-12 * np.abs(node).max())
    u_par, u_perp = consensus.project(out.u)
    assert_allclose(u_par[:, 0], out.a_task, rtol=1e-12)
    assert_allclose(u_perp, out.u_perp, atol=1e-12 * np.abs(node).max())


@pytest.mark.parametrize("name", ["complete", "ring", "path", "star"])
def test_graphs_are_connected_laplacians(name):
    adj = getattr(graphs, name)(5)
    lap = graphs.laplacian(adj)
    assert graphs.is_connected(adj)
    assert_allclose(lap.sum(axis=1), 0.0)
    assert_allclose(lap, lap.T)
    eig = np.sort(np.linalg.eigvalsh(lap))
    assert abs(eig[0]) < 1e-12 and eig[1] > 1e-9  # one zero eigenvalue: connected


def test_disconnected_graph_is_detected():
    adj = np.zeros((4, 4))
    adj[0, 1] = adj[1, 0] = adj[2, 3] = adj[3, 2] = 1.0
    assert not graphs.is_connected(adj)
