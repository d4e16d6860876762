"""The beam observer (controllers.beam_observer): its gain, its error, its kernels, its config."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_config
from numpy.testing import assert_allclose

from controllers import beam_observer, kernels
from controllers.beam_observer import NSTATE, H, Observer, discretise
from ipms_mj import config as config_mod
from ipms_mj import runner
from ipms_mj.config import process_cov
from ipms_mj.runner import Plant

ARMS = np.array([-0.25, -0.25, 0.25, 0.25])
INERTIA = 0.015017  # the model's beam about its hinge, kg m^2
DT = 1e-3


def _observer(**changes: float) -> Observer:
    kwargs = dict(inertia_kg_m2=INERTIA, damping_n_m_s_per_rad=0.01, stiffness_n_m_per_rad=0.0,
                  dt_s=DT, angle_sd_rad=0.005, rate_sd_rad_s=0.05, intensity=0.0619,
                  feedback_gain=-82.0, arms_m=ARMS)
    kwargs.update(changes)
    return Observer.build(**kwargs)


@pytest.mark.parametrize("stiffness", [0.0, 5.0])
def test_gain_is_the_steady_riccati_solution_and_the_error_decays(stiffness):
    obs = _observer(stiffness_n_m_per_rad=stiffness)
    p, phi = obs.prior, obs.phi
    innovation = H @ p @ H.T + obs.r
    riccati = phi @ p @ phi.T - phi @ p @ H.T @ np.linalg.solve(innovation, H @ p @ phi.T) + obs.q_d
    # P's entries span ~10 decades (rad^2 .. (N m/s)^2): residual relative to each entry's
    # scale sqrt(P_ii P_jj), to a few hundred ulps of solve_discrete_are's arithmetic
    scale = np.sqrt(np.outer(np.diag(p), np.diag(p)))
    assert np.abs((riccati - p) / scale).max() < 1e-10
    assert_allclose(obs.gain, p @ H.T @ np.linalg.inv(innovation), rtol=1e-12)
    assert np.abs(np.linalg.eigvals(obs.error_step())).max() < 1.0


def test_default_intensity_follows_its_argument():
    cfg = config_mod.Config()
    q = beam_observer.moment_error_intensity(cfg.trial.dt_s, process_cov(cfg),
                                             cfg.noise.measurement_var,
                                             np.array(cfg.apparatus.pad_positions_m))
    # the config holds it to 3 significant digits: within 0.1 %
    assert_allclose(cfg.task.beam_observer_intensity_n2_m2_per_s, q, rtol=1e-3)


def _run_kernels(obs: Observer, moment_hat: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """Noise-free: the beam driven by M_hat + bias, observed by the compiled kernels.

    The beam steps exactly (ZOH of the held moment: `discretise` of the beam
    alone), the same model the observer assumes. Returns the posteriors (nstep, 4).
    """
    beam_phi, beam_gamma, _ = discretise(np.array([[0.0, 1.0], [0.0, -0.01 / INERTIA]]),
                                         np.array([0.0, 1.0 / INERTIA]), np.zeros(2), DT)
    beam, state = np.zeros(2), np.zeros(NSTATE)
    post = np.zeros((2, 1, 4))
    out = np.empty((len(moment_hat), NSTATE))
    for k, (m_hat, d) in enumerate(zip(moment_hat, bias, strict=True)):
        kernels.beam_observe_trial(obs.packed, beam[0], beam[1], state)
        out[k] = state
        post[0, 0] = m_hat * ARMS / ARMS.dot(ARMS)  # forces whose moment l . y is M_hat
        kernels.beam_predict_trial(obs.packed, post, state)
        beam = beam_phi @ beam + beam_gamma * (m_hat + d)
    return out


def test_noise_free_observer_recovers_a_constant_moment_bias():
    # For a constant bias the observer's model is exact (zero-order hold of a
    # held moment is exact; a constant is a random walk without noise), so
    # its error is its initial error times Phi(I - L H)^k: radius
    # exp(-10 rad/s dt) per step, after 4 s below e^-40, far under the float
    # rounding of the states (~1e-16 x their size). Tolerance 1e-9 of the
    # bias: rounding, amplified by the ~1e4 spread of the state scales.
    obs = _observer()
    t = np.arange(4000) * DT
    moment_hat = 0.05 * np.sin(7.0 * t)  # the team's own moment moves the beam too
    for d0 in (0.03, -0.02):
        out = _run_kernels(obs, moment_hat, np.full_like(t, d0))
        assert_allclose(out[-1, 2], d0, rtol=0, atol=1e-9 * abs(d0))


def test_kernels_are_the_observers_update_and_prediction():
    obs = _observer()
    rng = np.random.default_rng(3)
    state, post = rng.normal(size=NSTATE), rng.normal(size=(2, 1, 4))
    angle, rate = 0.01, -0.2
    # the same products summed in another order: a few ulps of O(1) states,
    # within rtol 1e-14 (about 45 ulps) plus 1e-16 for entries near zero
    expected = state + obs.gain @ (np.array([angle, rate]) - H @ state)
    kernels.beam_observe_trial(obs.packed, angle, rate, state)
    assert_allclose(state, expected, rtol=1e-14, atol=1e-16)
    expected = obs.phi @ state + obs.gamma * ARMS.dot(post[0, 0])
    kernels.beam_predict_trial(obs.packed, post, state)
    assert_allclose(state, expected, rtol=1e-14, atol=1e-16)


@pytest.mark.parametrize(("assignment", "field"), [
    ("task.beam_observer_intensity_n2_m2_per_s=0", "task.beam_observer_intensity_n2_m2_per_s"),
    ("task.beam_observer_intensity_n2_m2_per_s=-1", "task.beam_observer_intensity_n2_m2_per_s"),
    ("task.beam_angle_noise_rad=0", "task.beam_angle_noise_rad"),
    ("task.beam_rate_noise_rad_s=0", "task.beam_rate_noise_rad_s"),
])
def test_bad_observer_settings_name_their_field(assignment, field):
    with pytest.raises(config_mod.ConfigError) as err:
        make_config(assignment)
    message = str(err.value)
    assert message.startswith(field) and "\n" not in message


def test_zero_beam_noise_is_fine_without_the_observer():
    cfg = make_config("task.beam_observer=false", "task.beam_angle_noise_rad=0")
    assert cfg.task.beam_angle_noise_rad == 0


MOVING_FM = ("task.jacobian=force_moment", "apparatus.condition=moving")


def test_observer_is_deterministic_and_off_means_the_pd_on_the_measurements():
    on = make_config(*MOVING_FM, "trial.duration_s=0.5")
    off = make_config(*MOVING_FM, "trial.duration_s=0.5", "task.beam_observer=false")
    a = runner.run(on, ntrial=2, seed=5, plant=Plant.APPARATUS, chunk_size=2)
    b = runner.run(on, ntrial=2, seed=5, plant=Plant.APPARATUS, chunk_size=1)
    c = runner.run(off, ntrial=2, seed=5, plant=Plant.APPARATUS)
    assert np.array_equal(a.force, b.force)
    assert np.array_equal(a.extra["moment_target"], b.extra["moment_target"])
    assert not np.array_equal(a.extra["moment_target"], c.extra["moment_target"])


def test_at_a_stop_the_observer_holds_d():
    # the beam's stop reaction is no moment of the model: d must not take it up (wind-up)
    obs = _observer(stops_rad=(-0.1, 0.1))
    lo, hi = obs.packed[19], obs.packed[20]
    assert_allclose([lo, hi], [-0.1 + 3 * 0.005, 0.1 - 3 * 0.005])  # 3 angle-noise SDs inside
    state = np.array([0.1, 0.0, 0.02])
    kernels.beam_observe_trial(obs.packed, 0.1, 0.0, state)  # at the stop, not moving
    assert state[0] > hi and state[2] == 0.02
    free = np.array([0.0, 0.0, 0.02])
    kernels.beam_observe_trial(obs.packed, 0.001, 0.0, free)  # inside the band: d updates
    assert free[2] != 0.02


def test_observer_cuts_the_tilt_at_ratio_4_as_the_linear_model_predicts():
    # scripts/beam_linear.py predicts the tilt's RMS at ratio 4 (gains by the
    # argument) 0.014 rad with the observer against 0.050 without: a factor
    # 0.29. 6 trials x 4 s (2-6 s) hold ~50 tilt correlation times (~0.5 s),
    # so each RMS is good to ~10 % and their ratio to ~15 %: 0.5 is > 3 SDs
    # above the prediction (and a ratio >= 0.5 would mean no better than half).
    ratio4 = (*MOVING_FM, "trial.duration_s=6", "task.moment_bandwidth_ratio=4",
              "task.beam_kp_n_m_per_rad=1.05", "task.beam_kd_n_m_s_per_rad=0.203")
    rms = {}
    for observer in (True, False):
        cfg = make_config(*ratio4, f"task.beam_observer={str(observer).lower()}")
        run = runner.run(cfg, ntrial=6, seed=11, plant=Plant.APPARATUS)
        assert not run.failed.any()
        rms[observer] = np.sqrt(np.mean(run.extra["beam_angle"][:, run.t >= 2.0] ** 2))
    assert rms[True] < 0.5 * rms[False]
