"""The two-task law on the apparatus: lever arms, the beam-feedback gains, the measured beam."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_config
from numpy.testing import assert_allclose

from controllers import beam
from ipms_mj import config as config_mod
from ipms_mj import runner
from ipms_mj.config import law_params, presets
from ipms_mj.plants import mjcf
from ipms_mj.plants.params import ApparatusParams
from ipms_mj.runner import Plant

MOMENT = ("task.jacobian=force_moment", "apparatus.condition=moving")


@pytest.mark.parametrize("pads", [(-0.25, -0.25, 0.25, 0.25), (-0.2, -0.28, 0.1, 0.25)])
def test_model_lever_arms_agree_with_the_pad_positions_on_a_level_beam(pads):
    model = mjcf.build_model(ApparatusParams(pad_positions_m=pads))
    # the hinge is at x = 0 and the sensor sites at the pad centres: exact geometry
    assert_allclose(mjcf.lever_arms_m(model), pads, rtol=0, atol=1e-12)
    cfg = config_mod.from_dict({"task": {"jacobian": "force_moment"},
                                "apparatus": {"pad_positions_m": list(pads)}})
    assert_allclose(cfg.task_jacobian()[1], mjcf.lever_arms_m(model), atol=1e-12)


def test_default_beam_gains_follow_their_argument():
    params, task = ApparatusParams(), config_mod.TaskConfig()
    model = mjcf.build_model(params)
    beam_body = model.body("beam")
    assert_allclose(beam_body.ipos, 0.0, atol=1e-12)  # centre of mass on the hinge
    inertia = beam.moving_inertia(beam_body.inertia[1], params.finger_mass_kg,
                                  mjcf.lever_arms_m(model))
    omega_n = np.sqrt(-task.a_d[1][0])  # the printed A_d's natural frequency, ratio 1
    kp, kd = beam.pd_gains(inertia, omega_n)
    # the config holds them to 3 significant digits: within 0.1 %
    assert_allclose(task.beam_kp_n_m_per_rad, kp, rtol=1e-3)
    assert_allclose(task.beam_kd_n_m_s_per_rad, kd, rtol=1e-3)
    level = presets.preset("moving-level").task  # the same argument at its own ratio
    kp, kd = beam.pd_gains(inertia, level.moment_bandwidth_ratio * omega_n)
    assert_allclose(level.beam_kp_n_m_per_rad, kp, rtol=1e-3)
    assert_allclose(level.beam_kd_n_m_s_per_rad, kd, rtol=1e-3)


def test_beam_feedback_sets_the_moment_target_from_the_measured_beam():
    # Noise-free, a moment target r = 0.25 N m tilts the beam; with feedback
    # the moment's target is r - kp theta - kd thetadot at every sample. The
    # rate is MuJoCo's hinge velocity, which its semi-implicit Euler step makes
    # the last substep's (theta_k - theta(t_k - h)) / h: against the central
    # difference of the recorded angle it is off by h/2 |d2 theta/dt2| (plus
    # a dt^2 term, far smaller); a margin of 2 on that, times kd.
    r, kp, kd = 0.25, 0.5, 0.02
    cfg = make_config(*MOMENT, "noise.enabled=false", "trial.duration_s=3",
                      f"task.targets=[20.0, {r}]", "shares.fixed=[0.2, 0.2, 0.3, 0.3]",
                      "apparatus.pivot_stiffness_n_m_per_rad=5",
                      f"task.beam_kp_n_m_per_rad={kp}", f"task.beam_kd_n_m_s_per_rad={kd}",
                      "task.beam_observer=false")  # the PD on the measurements themselves
    held = runner.run(cfg, ntrial=1, seed=0, plant=Plant.APPARATUS)
    angle, target = held.extra["beam_angle"][0], held.extra["moment_target"][0]
    rate = np.gradient(angle, held.t)
    inner = slice(2, -2)
    lag = 2 * 0.5 * cfg.apparatus.timestep_s * np.abs(np.gradient(rate, held.t))[inner].max()
    assert np.abs(angle).max() > 0.02  # the beam tilted
    assert_allclose(target[inner], (r - kp * angle - kd * rate)[inner], rtol=0, atol=kd * lag)
    assert kd * lag < 1e-2 * np.abs(kp * angle).max()  # tight enough to see kp theta
    free = runner.run(make_config(*MOMENT, "noise.enabled=false", "trial.duration_s=0.1",
                                  "task.beam_feedback=false"), ntrial=1, plant=Plant.APPARATUS)
    assert "moment_target" not in free.extra


def test_beam_noise_is_its_own_stream_and_deterministic():
    on = make_config(*MOMENT, "trial.duration_s=0.5")
    off = make_config(*MOMENT, "trial.duration_s=0.5", "task.beam_feedback=false")
    assert law_params(on).beam is not None and law_params(off).beam is None
    a = runner.run(on, ntrial=3, seed=2, plant=Plant.APPARATUS, chunk_size=3)
    b = runner.run(on, ntrial=3, seed=2, plant=Plant.APPARATUS, chunk_size=1)
    c = runner.run(off, ntrial=3, seed=2, plant=Plant.APPARATUS)
    assert np.array_equal(a.extra["moment_target"], b.extra["moment_target"])
    assert np.array_equal(a.force, b.force)
    # the fingers' sensor noise is the same numbers with and without the beam's
    # (measured = force + v, recovered to the rounding of that sum: 2 ulps)
    ulps = 2 * np.finfo(float).eps * np.abs(a.measured).max()
    assert_allclose(a.measured - a.force, c.measured - c.force, rtol=0, atol=ulps)
    assert not np.array_equal(a.force, c.force)  # the beam feedback changed the loop
    assert np.abs(a.extra["moment_target"]).max() > 0
