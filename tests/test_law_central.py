"""The ``central`` law: its joint filter, its rule's poles, its mean response, both plants."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_config

from controllers import checks, estimation, law_central
from ipms_mj import runner
from ipms_mj.config import law_params, presets, process_cov
from ipms_mj.runner import Plant

SHORT = ("trial.duration_s=0.2", "trial.control_rate_hz=200")


def _params(*assignments, preset="paper"):
    return law_params(make_config(*assignments, preset=presets.preset(preset)))


def test_the_joint_filter_is_the_agents_gain_on_every_finger():
    """The 2N-state covariance recursion's gain equals I_N (x) k_k (the module's claim)."""
    cfg = make_config("trial.duration_s=0.05")
    p, n = law_params(cfg), cfg.nagent
    f1, _ = estimation.discrete_plant(p.dt_s)
    f = np.kron(f1, np.eye(n))  # state [y (N), ydot (N)]
    h = np.hstack([np.eye(n), np.zeros((n, n))])
    q = np.kron(process_cov(cfg), np.eye(n))
    prior = np.kron(np.asarray(cfg.estimation.p0, dtype=float), np.eye(n))
    for k in range(p.nstep):
        gain = prior @ h.T @ np.linalg.inv(h @ prior @ h.T + cfg.noise.measurement_var * np.eye(n))
        np.testing.assert_allclose(gain, np.kron(p.gains[k][:, None], np.eye(n)), rtol=1e-9,
                                   atol=1e-12)  # two orders of the same sums
        post = (np.eye(2 * n) - gain @ h) @ prior
        prior = f @ post @ f.T + q


@pytest.mark.parametrize("preset", ["paper", "moving-level"])
def test_the_rule_puts_each_coordinate_at_its_desired_poles(preset):
    """Closed-loop poles of x = T y, mapped to continuous time: wn of each row and of null(J).

    The continuous LQR of the rule gives |s| = wn_j exactly; the discrete one
    at dt differs by O(wn dt) relatively (1 % at 1 kHz for wn 9 rad/s).
    """
    p = _params(preset=preset)
    k = law_central.gain(p, law_central.Settings())
    n, dt = p.nagent, p.dt_s
    t = law_central.coordinates(p.jacobian)
    eye, zero = np.eye(n), np.zeros((n, n))
    closed = (np.block([[eye, dt * eye], [zero, eye]])
              - np.vstack([0.5 * dt * dt * eye, dt * eye]) @ k)
    blocks = np.kron(np.eye(2), t) @ closed @ np.kron(np.eye(2), np.linalg.inv(t))
    for j in range(n):  # coordinates decouple: each one's own 2x2 block
        sub = blocks[np.ix_([j, n + j], [j, n + j])]
        np.testing.assert_allclose(blocks[[j, n + j]][:, [i for i in range(2 * n)
                                                           if i not in (j, n + j)]], 0.0,
                                   atol=1e-9)
        wn = np.abs(np.log(np.linalg.eigvals(sub).astype(complex)) / dt)
        alpha = p.tasks[j].alpha_d if j < len(p.tasks) else None
        want = (np.sqrt(-alpha[0]) if alpha is not None else
                4.0 / (0.72 * law_central.Settings().null_settle_s))
        np.testing.assert_allclose(wn, want, rtol=2 * want * dt + 1e-3)


def _quiet_total(rate_hz):
    cfg = make_config("trial.duration_s=1.5", f"trial.control_rate_hz={rate_hz}",
                      "law.kind=central", "noise.enabled=false",
                      preset=presets.preset("paper-zeta-wn"))
    trials = runner.run(cfg, ntrial=2, seed=3)
    return cfg, trials


def test_the_noise_free_team_follows_its_linear_system_response_and_the_desired_one():
    """The simulated total equals the closed loop z <- (F - B K) z + B c iterated here.

    Noise-free, zhat = z at every step (zhat(0) = z(0) = 0, the filter predicts
    with the command it sent), so the run is that linear system: equal to
    rounding (1e-9 N on 20 N over 1500 steps). Its total follows the
    continuous desired response N y_d to second order in the step: halving dt
    quarters the worst error (ratio 4 +- 0.6; a first-order error would give
    2), and at 1 kHz it stays below N y_t (wn dt)^2 (0.0017 N). (The
    preset from (zeta, wn): the printed B_d = 82.004 is not wn^2 = 82, so that
    desired response settles 0.005 % above the target, which no regulator of
    r_t follows.)
    """
    errors = []
    for rate in (500, 1000):
        cfg, trials = _quiet_total(rate)
        p, n = law_params(cfg), cfg.nagent
        k = law_central.gain(p, law_central.Settings())
        offset = law_central.goal(p, trials.shares) @ k[:, :n].T
        z = np.zeros((2, n * 2))  # trials' [y, ydot]
        force = np.empty((2, p.nstep, n))
        for step in range(p.nstep):
            force[:, step] = z[:, :n]
            u = offset - z @ k.T
            z = np.hstack([z[:, :n] + p.dt_s * z[:, n:] + 0.5 * p.dt_s ** 2 * u,
                           z[:, n:] + p.dt_s * u])
        np.testing.assert_allclose(trials.signals["force"], force, rtol=0, atol=1e-9)
        total = trials.signals["force"].sum(axis=2)
        errors.append(np.abs(total - n * p.tasks[0].desired[:, 0]).max())
    wn = np.sqrt(-p.tasks[0].alpha_d[0])
    assert errors[1] < n * cfg.task.target_force_n * (wn * p.dt_s) ** 2, errors
    assert 3.4 < errors[0] / errors[1] < 4.6, errors


@pytest.mark.parametrize("preset", ["paper", "moving-level"])
@pytest.mark.parametrize("plant", [Plant.IDEAL, Plant.APPARATUS])
def test_central_runs_on_both_plants(plant, preset):
    cfg = make_config(*SHORT, "law.kind=central", preset=presets.preset(preset))
    trials = runner.run(cfg, ntrial=2, seed=1, plant=plant, threads=1)
    assert not trials.failed.any(), trials.failures
    assert np.isfinite(trials.signals["estimate"]).all()
    assert np.isnan(trials.signals["u_perp"]).all()  # no consensus command
    assert trials.signals["force"][:, -1].sum(axis=1).min() > 1.0  # pushed towards 20 N


def test_bad_central_settings_name_the_field():
    with pytest.raises(Exception, match="effort_weight"):
        law_central.Settings(effort_weight=0.0)


def test_a_desired_response_without_a_stabilising_lqr_is_one_config_error():
    # zeta 1e-9: the Riccati pencil's eigenvalues sit on the unit circle (was: a LinAlgError
    # traceback after --out was made).
    cfg = make_config("trial.duration_s=1", "trial.control_rate_hz=200", "law.kind=central",
                      "task.desired_form=zeta_wn", "task.zeta=1e-9")
    with pytest.raises(checks.ConfigError, match=r"^law.kind: 'central' has no stabilising"):
        runner.run(cfg, ntrial=1, seed=0)
