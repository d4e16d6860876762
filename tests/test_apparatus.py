"""The apparatus plant closed through the same law: agreement limit, conditions, failures."""

from __future__ import annotations

import mujoco
import mujoco.batch
import numpy as np
import pytest
from conftest import make_config

from ipms_mj import config as config_mod
from ipms_mj import runner
from ipms_mj.config import presets, process_cov
from ipms_mj.plants import apparatus
from ipms_mj.plants.base import BLOCK_STEPS
from ipms_mj.runner import Plant
from ipms_mj.trials import AGENT_SIGNALS

LIGHT_FINGER_KG = 0.002


def _limit(stiffness: float, *extra: str, duration_s: float = 5.0):
    """Light fingers, a fine physics step, contact damping ratio 0.5 at any stiffness."""
    damping = 2 * 0.5 * np.sqrt(stiffness * LIGHT_FINGER_KG)
    return make_config(f"trial.duration_s={duration_s}", "apparatus.timestep_s=0.0001",
                       f"apparatus.finger_mass_kg={LIGHT_FINGER_KG}",
                       f"apparatus.contact_stiffness_n_per_m={stiffness}",
                       f"apparatus.contact_damping_n_s_per_m={damping}", *extra)


def test_agreement_limit_reproduces_the_ideal_plant():
    # Stiff, light, locked: the tared contact force follows the command. What
    # is left (the contact's response to each step's noise jump of sd
    # sigma_w ~ 0.01 N, the lock's compliance times K) must be invisible to the
    # agents: below 1 % of the sensor noise sd sqrt(R) = 1.5 N, over the whole
    # trial. (Measured: 0.002 N; test_mismatch_grows... shows the trend.)
    cfg = _limit(5e4, duration_s=23.0)
    app = runner.run(cfg, ntrial=2, seed=1, plant=Plant.APPARATUS)
    ideal = runner.run(cfg, ntrial=2, seed=1)
    tol = 0.01 * np.sqrt(cfg.noise.measurement_var)
    assert np.sqrt(process_cov(cfg)[0, 0]) < tol  # finer than one step's noise jump
    np.testing.assert_allclose(app.force, ideal.force, rtol=0, atol=tol)
    np.testing.assert_allclose(app.estimate, ideal.estimate, rtol=0, atol=tol)
    np.testing.assert_array_equal(app.shares, ideal.shares)
    assert not app.failed.any()


def test_mismatch_grows_as_contact_softens():
    rms = []
    for stiffness in (5e4, 1e4, 2e3, 4e2):
        cfg = _limit(stiffness)
        app = runner.run(cfg, ntrial=2, seed=2, plant=Plant.APPARATUS)
        ideal = runner.run(cfg, ntrial=2, seed=2)
        rms.append(float(np.sqrt(np.mean((app.force - ideal.force) ** 2))))
    assert all(a < b for a, b in zip(rms, rms[1:], strict=False)), rms


def test_moving_beam_tilts_to_the_heavier_side_and_stops_at_the_range():
    # B's shares are larger: its total exceeds A's, so B's end goes down
    # (positive angle) and rests on the upper limit; FIXED stays level.
    heavy_b = ("trial.duration_s=3", "shares.fixed=[0.1, 0.1, 0.4, 0.4]", "noise.enabled=false")
    moving = runner.run(make_config(*heavy_b, "apparatus.condition=moving"), ntrial=1,
                        plant=Plant.APPARATUS)
    hi = moving_cfg_hi = make_config(*heavy_b).apparatus.pivot_range_rad[1]
    late = moving.t > 1.0
    assert moving.beam_angle[0, late].min() > 0.99 * hi
    # the range limit is a stiff constraint: it stops within 1 % of the range
    assert moving.beam_angle[0].max() < 1.01 * moving_cfg_hi
    fixed = runner.run(make_config(*heavy_b), ntrial=1, plant=Plant.APPARATUS)
    assert np.abs(fixed.beam_angle).max() < 1e-5  # the lock's compliance: ~1e-6 rad per N m


def test_paper_preset_reaches_the_target_on_the_apparatus():
    cfg = presets.preset("paper")
    trials = runner.run(cfg, ntrial=3, seed=4, plant=Plant.APPARATUS)
    steady = (trials.t >= 16.0) & (trials.t <= 23.0)
    team = trials.force[:, steady].mean(axis=2)
    # The team average wanders with the process noise; on the ideal plant its
    # 7 s mean has sd 0.021 N across trials (measured over 60 trials, seed 4),
    # and the default apparatus moves forces by ~0.009 N RMS: +-0.1 N is 5 sd.
    np.testing.assert_allclose(team.mean(axis=1), cfg.task.target_force_n, atol=0.1)
    assert not trials.failed.any()


@pytest.mark.parametrize("current", [False, True])
def test_apparatus_signals_and_schema(current):
    cfg = make_config("trial.duration_s=1", f"apparatus.current_sensors={str(current).lower()}")
    trials = runner.run(cfg, ntrial=2, seed=0, plant=Plant.APPARATUS)
    for name in AGENT_SIGNALS:
        assert getattr(trials, name).shape == (2, trials.nstep, 4)
    for name in ("beam_angle", "actuator_force", "contact_force", "qpos"):
        assert name in trials.extra
    assert trials.beam_angle.shape == (2, trials.nstep)
    # contact_force carries the preload; force is the tared reading
    # The fingers start at the static penetration preload / K: the spring-damper
    # contact then reads the preload up to its residual inertance d / (1 - d),
    # 0.1 % (mjcf.CONTACT_IMPEDANCE = 0.001).
    np.testing.assert_allclose(trials.contact_force[:, 0], cfg.apparatus.preload_n, rtol=1e-3)
    np.testing.assert_array_equal(trials.force, trials.contact_force - trials.contact_force[:, :1])


@pytest.mark.parametrize(("threads", "chunk"), [(1, 1), (2, 1), (1, 3), (0, 2)])
def test_apparatus_is_deterministic_across_threads_and_batch_sizes(threads, chunk):
    cfg = make_config("trial.duration_s=0.5", "apparatus.condition=moving")
    reference = runner.run(cfg, ntrial=3, seed=8, plant=Plant.APPARATUS, threads=2, chunk_size=3)
    other = runner.run(cfg, ntrial=3, seed=8, plant=Plant.APPARATUS, threads=threads,
                       chunk_size=chunk)
    for name in (*AGENT_SIGNALS, "beam_angle", "qpos"):
        np.testing.assert_array_equal(getattr(other, name), getattr(reference, name), name)
    alone = runner.run(cfg, ntrial=1, seed=8, first_trial=2, plant=Plant.APPARATUS)
    np.testing.assert_array_equal(alone.force[0], reference.force[2])


@pytest.mark.parametrize(("assignment", "message"), [
    ("apparatus.finger_mass_kg=0", "apparatus.finger_mass_kg: must be in (0, inf)"),
    ("apparatus.contact_stiffness_n_per_m=-5", "apparatus.contact_stiffness_n_per_m"),
    ("apparatus.pivot_range_rad=[0.02, 0.1]", "apparatus.pivot_range_rad: must be (lo, hi)"),
])
def test_bad_physical_parameters(assignment, message):
    with pytest.raises(config_mod.ConfigError) as err:
        make_config(assignment)
    assert message in str(err.value)


def test_control_period_must_be_whole_physics_steps():
    cfg = make_config("apparatus.timestep_s=0.0003")
    with pytest.raises(config_mod.ConfigError, match="apparatus.timestep_s: must divide"):
        runner.run(cfg, ntrial=1, plant=Plant.APPARATUS)
    assert apparatus.substeps(make_config().trial.dt_s, make_config().apparatus.timestep_s) == 2


def test_lost_contact_fails_that_trial_and_keeps_the_others():
    # A 1 N target over a 0.2 N preload: the fingers' noisy forces dip below
    # -preload in some trials (seeded, so always the same ones) and lift off.
    cfg = make_config("trial.duration_s=5", "task.target_force_n=1.0", "apparatus.preload_n=0.2",
                      "apparatus.max_contact_loss_s=0.02")
    trials = runner.run(cfg, ntrial=6, seed=0, plant=Plant.APPARATUS)
    assert 0 < trials.failed.sum() < trials.ntrial
    for row in np.flatnonzero(trials.failed):
        message = trials.failures[int(trials.trial_index[row])]
        assert "lost contact with its pad for more than 0.02 s at step" in message
        step = int(message.split("at step ")[1].split()[0])
        finger = trials.agent_names.index(message.split(": ")[1].split()[0])
        assert np.isfinite(trials.force[row, :step]).all()
        # The named finger's pad read no force for the 20 samples (0.02 s) up to
        # the reported step, and did just before them.
        lost = trials.contact_force[row, step - 20 : step, finger]
        assert np.all(lost <= apparatus.CONTACT_EPS_N)
        assert trials.contact_force[row, step - 21, finger] > apparatus.CONTACT_EPS_N
    for row in np.flatnonzero(~trials.failed):  # the others are exactly what they are alone
        alone = runner.run(cfg, ntrial=1, seed=0, first_trial=int(row), plant=Plant.APPARATUS)
        np.testing.assert_array_equal(alone.force[0], trials.force[row])


def _simulate(cfg, progress=None):
    """The apparatus plant's chunk of 3 trials as the runner simulates it: failures, messages."""
    shares, noise = runner.trial_inputs(cfg, 0, [0, 1, 2])
    chunk = apparatus.ApparatusPlant.from_config(cfg).simulate(shares, noise, progress=progress)
    return chunk.failed_at, chunk.messages


def test_unstable_physics_fails_its_trial_only(monkeypatch, tmp_path):
    # After the first block of samples, simulation 1's velocities are made huge:
    # MuJoCo warns (BADQVEL) and resets it at its next step, from sample
    # BLOCK_STEPS on; the callback leaves it alone and the other trials run on.
    batches, blocks = [], []

    class Spy(mujoco.batch.Batch):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            batches.append(self)

    def progress(_):
        blocks.append(1)
        if len(blocks) == 1:
            batches[0].bind("qvel")[1] = 1e12

    monkeypatch.setattr(mujoco.batch, "Batch", Spy)
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT here
    step, messages = _simulate(make_config("trial.duration_s=0.5"), progress=progress)
    assert step.tolist() == [-1, BLOCK_STEPS, -1]
    assert messages[0] == messages[2] == ""
    assert messages[1].startswith("MuJoCo warning mjWARN_BADQVEL (unstable physics) at step 128 ")


def test_nan_in_the_loop_fails_its_trial_at_that_sample(monkeypatch):
    # After the first block of samples, trial 2's force command (the state the
    # callback integrates) is set to NaN: its next sample, BLOCK_STEPS, fails.
    contexts, kicked = [], []

    def context(*args):
        contexts.append(apparatus_context(*args))
        return contexts[-1]

    def progress(_):
        if not kicked:
            contexts[0].array("command")[2, 0, 1] = np.nan  # finger 1's force command
            kicked.append(True)

    apparatus_context = apparatus.ApparatusPlant._context
    monkeypatch.setattr(apparatus.ApparatusPlant, "_context", context)
    step, messages = _simulate(make_config("trial.duration_s=0.5"), progress=progress)
    assert step.tolist() == [-1, -1, BLOCK_STEPS]
    assert messages[2].startswith(f"state became NaN or inf at step {BLOCK_STEPS} ")
