"""Model lint and physics checks of the seesaw apparatus (models/ and ipms_mj.plants.mjcf).

Menagerie-style lint (compiles, every element named, 1 s of random control
without warnings, same seed same trajectory) plus the statics, tilt and lock
behaviour that the apparatus plant relies on, each tolerance argued next to it.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from ipms_mj.plants import mjcf
from ipms_mj.plants import params as apparatus_params
from ipms_mj.plants.mjcf import ApparatusIds, ApparatusParams, Condition

VARIANTS = {
    "fixed": ApparatusParams(),
    "moving": ApparatusParams(condition=Condition.MOVING),
    "moving_spring": ApparatusParams(
        condition="moving", pivot_stiffness_n_m_per_rad=2.0, pivot_damping_n_m_s_per_rad=0.1
    ),
    "no_gravity": ApparatusParams(gravity=False),
    "finger_weight": ApparatusParams(finger_gravcomp=False),
    "soft": ApparatusParams(contact_stiffness_n_per_m=500.0, contact_damping_n_s_per_m=2.0),
    "stiff_light": ApparatusParams(
        contact_stiffness_n_per_m=1e5, finger_mass_kg=0.005, timestep_s=1e-4
    ),
    "pads_staggered": ApparatusParams(
        condition="moving", pad_positions_m=(-0.27, -0.23, 0.2, 0.28), pivot_range_rad=(-0.05, 0.15)
    ),
}

OBJECTS = (
    mujoco.mjtObj.mjOBJ_BODY,
    mujoco.mjtObj.mjOBJ_JOINT,
    mujoco.mjtObj.mjOBJ_GEOM,
    mujoco.mjtObj.mjOBJ_SITE,
    mujoco.mjtObj.mjOBJ_SENSOR,
    mujoco.mjtObj.mjOBJ_ACTUATOR,
    mujoco.mjtObj.mjOBJ_PAIR,
    mujoco.mjtObj.mjOBJ_EQUALITY,
    mujoco.mjtObj.mjOBJ_KEY,
    mujoco.mjtObj.mjOBJ_LIGHT,
    mujoco.mjtObj.mjOBJ_MATERIAL,
    mujoco.mjtObj.mjOBJ_TEXTURE,
)


def _count(model: mujoco.MjModel, obj: mujoco.mjtObj) -> int:
    return {
        mujoco.mjtObj.mjOBJ_BODY: model.nbody,
        mujoco.mjtObj.mjOBJ_JOINT: model.njnt,
        mujoco.mjtObj.mjOBJ_GEOM: model.ngeom,
        mujoco.mjtObj.mjOBJ_SITE: model.nsite,
        mujoco.mjtObj.mjOBJ_SENSOR: model.nsensor,
        mujoco.mjtObj.mjOBJ_ACTUATOR: model.nu,
        mujoco.mjtObj.mjOBJ_PAIR: model.npair,
        mujoco.mjtObj.mjOBJ_EQUALITY: model.neq,
        mujoco.mjtObj.mjOBJ_KEY: model.nkey,
        mujoco.mjtObj.mjOBJ_LIGHT: model.nlight,
        mujoco.mjtObj.mjOBJ_MATERIAL: model.nmat,
        mujoco.mjtObj.mjOBJ_TEXTURE: model.ntex,
    }[obj]


def _home(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.keyframe("home").id)
    mujoco.mj_forward(model, data)
    return data


def _hold(model: mujoco.MjModel, force_n, duration_s: float) -> mujoco.MjData:
    """Press the four fingers with constant forces (N) from home; sensors current at the end."""
    ids = ApparatusIds.from_model(model)
    data = _home(model)
    data.ctrl[ids.actuator_id] = force_n
    for _ in range(round(duration_s / model.opt.timestep)):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    return data


def _lock_stiffness_n_m_per_rad(model: mujoco.MjModel) -> float:
    """Static stiffness of the beam's hard constraints (lock and range stops), N m/rad.

    With solref (tc, 1) and constant impedance d, the static force is
    r / (tc^2 (1 - d) w), w the hinge's dof_invweight0 (MuJoCo's diagonal
    approximation): soft-constraint equilibrium R f = a_ref, R = (1 - d) / d w,
    a_ref = d r / (d^2 tc^2).
    """
    tc = model.eq_solref[model.equality("beam_lock").id, 0]
    d = model.eq_solimp[model.equality("beam_lock").id, 0]
    w = model.dof_invweight0[model.joint("beam_hinge").dofadr[0]]
    return 1.0 / (tc**2 * (1.0 - d) * w)


# --- compiles, layout, defaults -------------------------------------------------------------


def test_base_compiles():
    model = mjcf.load_spec().compile()
    assert model.nu == 4 and model.npair == 4 and model.neq == 1


@pytest.mark.parametrize("name", VARIANTS)
def test_variant_compiles_with_the_base_layout(name):
    """Every variant gives MjData the same layout, so one Batch can hold any mix of them."""
    base = mjcf.build_model(ApparatusParams())
    model = mjcf.build_model(VARIANTS[name])
    assert model.nuserdata == mjcf.USERDATA_SLOTS
    for size in ("nq", "nv", "nu", "na", "nsensordata", "neq", "npair", "nbody", "ngeom",
                 "nuserdata"):
        assert getattr(model, size) == getattr(base, size), size
    full = mujoco.mjtState.mjSTATE_INTEGRATION
    assert mujoco.mj_stateSize(model, full) == mujoco.mj_stateSize(base, full)


@pytest.mark.parametrize("name", VARIANTS)
def test_build_model_is_its_spec_compiled(name):
    """build_model compiles once and patches the contacts: the same model as compiling after."""
    patched = mjcf.build_model(VARIANTS[name])
    compiled = mjcf.build_spec(VARIANTS[name]).compile()
    fields = [f for f in dir(compiled) if isinstance(getattr(compiled, f), np.ndarray)]
    assert "pair_solref" in fields and len(fields) > 100
    for field in fields:
        np.testing.assert_array_equal(getattr(patched, field), getattr(compiled, field),
                                      err_msg=field)


def test_build_spec_leaves_the_base_unchanged():
    base = mjcf.load_spec()
    before = base.to_xml()
    mjcf.build_spec(VARIANTS["pads_staggered"], base=base)
    assert base.to_xml() == before


def test_defaults_are_the_xml_values():
    """ApparatusParams() is the model as written in models/seesaw.xml."""
    xml = mjcf.load_spec().compile()
    built = mjcf.build_model(ApparatusParams())
    # the XML solref is the mjcf conversion rounded to 8 significant digits
    assert_allclose(built.pair_solref, xml.pair_solref, rtol=1e-7)
    for field in (
        "pair_solimp",
        "eq_solref",
        "eq_solimp",
        "eq_active0",
        "jnt_range",
        "jnt_solref",
        "jnt_stiffness",
        "dof_damping",
        "body_mass",
        "body_inertia",
        "body_gravcomp",
        "body_pos",
    ):
        assert_array_equal(getattr(built, field), getattr(xml, field), err_msg=field)
    assert built.opt.timestep == xml.opt.timestep
    assert_array_equal(built.opt.gravity, xml.opt.gravity)


def test_geometry_constants_match_the_model():
    model = mjcf.load_spec().compile()
    assert model.geom("beam_visual").size[0] == apparatus_params.BEAM_HALF_LENGTH_M
    for name in mjcf.FINGER_NAMES:
        assert model.geom(f"{name}_pad_visual").size[0] == apparatus_params.PAD_HALF_LENGTH_M


def test_every_element_is_named():
    model = mjcf.load_spec().compile()
    for obj in OBJECTS:
        first = 1 if obj == mujoco.mjtObj.mjOBJ_BODY else 0  # the world body is unnamed
        names = [mujoco.mj_id2name(model, obj, i) for i in range(first, _count(model, obj))]
        assert all(names), f"unnamed {obj.name}: {names}"
        assert len(set(names)) == len(names)


def test_geom_groups_separate_visual_and_collision():
    model = mjcf.load_spec().compile()
    for i in range(model.ngeom):
        name = model.geom(i).name
        collides = name.endswith(("_tip", "_pad_collision"))
        assert model.geom_group[i] == (3 if collides else 2), name
        assert model.geom_contype[i] == 0 and model.geom_conaffinity[i] == 0, name


# --- menagerie lint: random control --------------------------------------------------------


def _random_rollout(model: mujoco.MjModel, seed: int, duration_s: float = 1.0):
    """Step under uniform random control in ctrlrange; (qpos trajectory, data)."""
    rng = np.random.default_rng(seed)
    data = _home(model)
    lo, hi = model.actuator_ctrlrange.T
    nstep = round(duration_s / model.opt.timestep)
    qpos = np.empty((nstep, model.nq))
    for k in range(nstep):
        data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
        qpos[k] = data.qpos
    return qpos, data


@pytest.mark.parametrize("name", ["fixed", "moving"])
def test_random_control_raises_no_warning(name):
    qpos, data = _random_rollout(mjcf.build_model(VARIANTS[name]), seed=0)
    assert all(w.number == 0 for w in data.warning)
    assert np.isfinite(qpos).all()


def test_same_seed_same_trajectory():
    model = mjcf.build_model(VARIANTS["moving"])
    first, _ = _random_rollout(model, seed=3, duration_s=0.2)
    again, _ = _random_rollout(model, seed=3, duration_s=0.2)
    other, _ = _random_rollout(model, seed=4, duration_s=0.2)
    assert_array_equal(first, again)
    assert not np.array_equal(first, other)


# --- statics ------------------------------------------------------------------------------

FORCES_N = np.array([1.0, 5.0, 8.0, 20.0])

SETTLE_S = 0.3


def _static_atol_n(params: ApparatusParams, load_n: float) -> float:
    """Tolerance of a static reading after SETTLE_S (N).

    At rest the finger's equation of motion is 0 = ctrl + m g (if not
    compensated) - f, so the contact force equals the load exactly, and the
    massless pad passes it to its sensor unchanged. What remains after SETTLE_S
    is the contact transient, whose envelope from a step of the load decays as
    load / sqrt(1 - zeta^2) exp(-B t / 2m) (at most twice the load times the
    exponential for zeta <= 0.86): exp(-75) for the defaults, exp(-15) for
    the soft variant. Plus 1e-9 N of round-off (one quadratic constraint per
    finger: Newton is exact in one iteration).
    """
    rate = params.contact_damping_n_s_per_m / (2 * params.finger_mass_kg)
    return 2 * load_n * np.exp(-rate * SETTLE_S) + 1e-9


@pytest.mark.parametrize("name", ["fixed", "no_gravity", "soft", "stiff_light"])
def test_pad_reads_the_actuator_force(name):
    """With gravity compensated, a finger held at F reads F on its pad (no pad or finger weight)."""
    model = mjcf.build_model(VARIANTS[name])
    ids = ApparatusIds.from_model(model)
    data = _hold(model, FORCES_N, SETTLE_S)
    atol = _static_atol_n(VARIANTS[name], FORCES_N.max())
    assert_allclose(data.sensordata[ids.pad_force_adr], FORCES_N, rtol=0, atol=atol)
    assert_allclose(data.sensordata[ids.touch_adr], FORCES_N, rtol=0, atol=atol)


def test_pad_reads_the_finger_weight_when_not_compensated():
    params = VARIANTS["finger_weight"]
    model = mjcf.build_model(params)
    ids = ApparatusIds.from_model(model)
    data = _hold(model, FORCES_N, SETTLE_S)
    load_n = FORCES_N + params.finger_mass_kg * mjcf.GRAVITY_M_PER_S2
    atol = _static_atol_n(params, load_n.max())
    assert_allclose(data.sensordata[ids.pad_force_adr], load_n, rtol=0, atol=atol)


def test_penetration_is_force_over_stiffness():
    """The contact stiffness is in N/m: at rest each fingertip sinks F / K into its pad.

    The fingertip also follows the locked beam's deflection, at most
    |M| / k_lock * |lever arm| (about a micrometre here), hence the tolerance.
    """
    params = ApparatusParams()
    model = mjcf.build_model(params)
    ids = ApparatusIds.from_model(model)
    data = _hold(model, FORCES_N, SETTLE_S)
    arms = mjcf.lever_arms_m(model)
    sag_m = abs(arms @ FORCES_N) / _lock_stiffness_n_m_per_rad(model) * np.abs(arms).max()
    depth_m = data.qpos[ids.finger_qpos_adr]
    assert_allclose(depth_m, FORCES_N / params.contact_stiffness_n_per_m, rtol=0, atol=2 * sag_m)


def test_contact_step_response_is_kelvin_voigt():
    """A force step on a finger against its locked pad: m x'' = F - f, f = K x + B x'.

    The reading matches the analytic response within the error of a
    first-order integrator, of the order of one step of the fastest force
    change, max|df/dt| dt = (B F / m) dt; the residual inertance (0.1 %) is
    far below it. Fine timestep to keep that error small.
    """
    params = ApparatusParams(timestep_s=2.5e-5)
    model = mjcf.build_model(params)
    ids = ApparatusIds.from_model(model)
    force_n, dt = 5.0, params.timestep_s
    k, b, m = (
        params.contact_stiffness_n_per_m,
        params.contact_damping_n_s_per_m,
        params.finger_mass_kg,
    )
    data = _home(model)
    data.ctrl[ids.actuator_id] = force_n
    t = np.arange(1, round(0.03 / dt) + 1) * dt
    reading = np.empty_like(t)
    for i in range(t.size):
        mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)
        reading[i] = data.sensordata[ids.pad_force_adr[0]]
    wn, zeta = np.sqrt(k / m), b / (2 * np.sqrt(k * m))
    wd, decay = wn * np.sqrt(1 - zeta**2), np.exp(-zeta * wn * t)
    x = force_n / k * (1 - decay * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t)))
    v = force_n / k * decay * wn**2 / wd * np.sin(wd * t)
    assert_allclose(reading, k * x + b * v, rtol=0, atol=2 * b * force_n / m * dt)


# --- MOVING tilts, FIXED holds ------------------------------------------------------------

A_HEAVY_N = np.array([6.0, 6.0, 4.0, 4.0])
TILT_S = 0.5  # the 1 N m imbalance reaches a 0.1 rad stop in about 0.1 s


@pytest.mark.parametrize("forces_n, side", [(A_HEAVY_N, -1), (A_HEAVY_N[::-1], 1)])
def test_moving_tilts_to_the_heavier_side_and_stops_at_the_range(forces_n, side):
    """The stop is a hard constraint: past it the beam yields |M| / k_stop (same as the lock)."""
    params = VARIANTS["moving"]
    model = mjcf.build_model(params)
    ids = ApparatusIds.from_model(model)
    data = _hold(model, forces_n, TILT_S)
    stop = params.pivot_range_rad[0 if side < 0 else 1]
    moment = abs(mjcf.lever_arms_m(model) @ forces_n)
    overshoot = moment / _lock_stiffness_n_m_per_rad(model)
    angle = data.sensordata[ids.beam_angle_adr]
    assert angle == data.qpos[ids.beam_qpos_adr]
    assert_allclose(angle, stop, rtol=0, atol=2 * overshoot)
    assert abs(data.qvel[model.joint("beam_hinge").dofadr[0]]) < 1e-6
    assert (data.sensordata[ids.touch_adr] > 0).all()  # the fingers follow the pads


def test_fixed_does_not_move():
    """The lock yields |M| / k_lock, about 1e-6 rad for this 1 N m imbalance."""
    model = mjcf.build_model(VARIANTS["fixed"])
    ids = ApparatusIds.from_model(model)
    data = _hold(model, A_HEAVY_N, TILT_S)
    moment = abs(mjcf.lever_arms_m(model) @ A_HEAVY_N)
    assert abs(data.qpos[ids.beam_qpos_adr]) <= 2 * moment / _lock_stiffness_n_m_per_rad(model)
    atol = _static_atol_n(VARIANTS["fixed"], A_HEAVY_N.max())
    assert_allclose(data.sensordata[ids.pad_force_adr], A_HEAVY_N, rtol=0, atol=atol)


def test_fixed_and_moving_differ_only_in_the_lock():
    fixed, moving = (mjcf.build_model(VARIANTS[n]) for n in ("fixed", "moving"))
    lock = fixed.equality("beam_lock").id
    assert fixed.eq_active0[lock] == 1 and moving.eq_active0[lock] == 0
    moving.eq_active0[lock] = 1
    for field in ("pair_solref", "jnt_range", "dof_damping", "body_mass", "body_pos"):
        assert_array_equal(getattr(fixed, field), getattr(moving, field), err_msg=field)


# --- accessors ----------------------------------------------------------------------------


def test_ids_address_the_named_elements():
    model = mjcf.build_model(VARIANTS["pads_staggered"])
    ids = ApparatusIds.from_model(model)
    sensor = mujoco.mjtObj.mjOBJ_SENSOR
    for i, name in enumerate(mjcf.FINGER_NAMES):
        force = model.sensor(f"{name}_force")
        assert ids.pad_force_adr[i] == force.adr[0] + 2
        assert mujoco.mj_id2name(model, sensor, force.id) == f"{name}_force"
        assert ids.touch_adr[i] == model.sensor(f"{name}_touch").adr[0]
        assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, ids.actuator_id[i]) == name
        assert model.actuator_trnid[ids.actuator_id[i], 0] == model.joint(f"{name}_slide").id
    assert model.jnt_qposadr[model.joint("beam_hinge").id] == ids.beam_qpos_adr
    with pytest.raises(ValueError):
        ids.pad_force_adr[0] = 0  # read-only


@pytest.mark.parametrize("name", ["fixed", "pads_staggered"])
def test_lever_arms_are_the_pad_positions(name):
    model = mjcf.build_model(VARIANTS[name])
    assert_allclose(mjcf.lever_arms_m(model), VARIANTS[name].pad_positions_m, atol=1e-12)


# --- bad parameters -----------------------------------------------------------------------

BAD = [
    ("condition", "tilted"),
    ("contact_stiffness_n_per_m", 0.0),
    ("contact_stiffness_n_per_m", float("nan")),
    ("contact_damping_n_s_per_m", -1.0),
    ("finger_mass_kg", -0.01),
    ("finger_mass_kg", 0),
    ("pivot_stiffness_n_m_per_rad", -1.0),
    ("pivot_damping_n_m_s_per_rad", float("inf")),
    ("pivot_range_rad", (0.01, 0.1)),
    ("pivot_range_rad", (-0.1, -0.01)),
    ("pivot_range_rad", (0.0, 0.0)),
    ("pivot_range_rad", (-0.2, 0.1)),
    ("pivot_range_rad", (-0.1,)),
    ("pad_positions_m", (0.25, -0.25, 0.25, 0.25)),
    ("pad_positions_m", (-0.25, -0.25, 0.25, 0.4)),
    ("pad_positions_m", (-0.25, -0.25, 0.25, 0.0)),
    ("pad_positions_m", (-0.25, 0.25)),
    ("gravity", "yes"),
    ("finger_gravcomp", 1),
    ("timestep_s", 0.0),
    ("timestep_s", -1e-3),
    ("timestep_s", 0.01),  # beyond the contact's stability limit
]


@pytest.mark.parametrize("field, value", BAD)
def test_bad_params_raise_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ApparatusParams(**{field: value})


def test_stiff_contact_needs_a_short_timestep():
    with pytest.raises(ValueError, match="timestep_s .*contact_stiffness_n_per_m"):
        ApparatusParams(contact_stiffness_n_per_m=1e5)
    dt = apparatus_params.max_stable_timestep_s(1e5, 10.0, 0.02)
    ApparatusParams(contact_stiffness_n_per_m=1e5, timestep_s=dt)


def test_params_accept_strings_and_lists():
    params = ApparatusParams(condition="moving", pivot_range_rad=[-0.1, 0.1])
    assert params.condition is Condition.MOVING
    assert params.pivot_range_rad == (-0.1, 0.1)
    assert dataclasses.replace(params, condition=Condition.FIXED).condition is Condition.FIXED


def test_the_stability_limit_is_real():
    """Past the Euler limit (no margin) the contact keeps oscillating; below it, it settles."""
    params = ApparatusParams()
    limit_s = (
        apparatus_params.max_stable_timestep_s(
            params.contact_stiffness_n_per_m,
            params.contact_damping_n_s_per_m,
            params.finger_mass_kg,
        )
        / apparatus_params.STABILITY_MARGIN
    )
    for fraction, settles in ((0.9, True), (1.1, False)):
        model = mjcf.build_model(params)
        model.opt.timestep = fraction * limit_s  # bypasses the validation on purpose
        ids = ApparatusIds.from_model(model)
        data = _hold(model, FORCES_N, 1.0)
        error = np.abs(data.sensordata[ids.pad_force_adr] - FORCES_N).max()
        assert (error < 1e-6) == settles, (fraction, error)
