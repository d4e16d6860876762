"""Variants of the seesaw apparatus model (models/), built with MjSpec.

The base model is `models/scene.xml` (which includes `models/seesaw.xml`); see
`models/README.md` for every dimension and where it comes from. A variant is a
copy of the base spec edited through `mujoco.MjSpec`, never string templating:

    params = ApparatusParams(condition=Condition.MOVING)
    model = build_model(params)
    ids = ApparatusIds.from_model(model)
    data = mujoco.MjData(model)
    data.ctrl[ids.actuator_id] = [5.0, 5.0, 5.0, 5.0]        # finger forces, N
    mujoco.mj_step(model, data)
    force_n = data.sensordata[ids.pad_force_adr]             # (4,) pad normal forces, N

Every variant gives MjData the same layout (FIXED and MOVING differ only in the
equality `beam_lock` being active), so models of any parameters can share one
`mujoco.batch.Batch` through `Batch.set_models`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

from ipms_mj._native import callback
from ipms_mj.plants.params import (
    FINGER_NAMES,
    ApparatusParams,
    Condition,
)


def _models_dir() -> Path:
    """The directory of the apparatus MJCF files: the package's own in a wheel, else models/.

    A wheel carries the repository's top-level models/ as package data,
    ipms_mj/models (setup.py maps it); a checkout, an editable install
    included, has no such directory and reads models/ beside the package.
    """
    packaged = resources.files("ipms_mj") / "models"
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(__file__).resolve().parents[2] / "models"


MODELS_DIR = _models_dir()
"""Directory of the apparatus MJCF files (`_models_dir`)."""

GRAVITY_M_PER_S2 = 9.81
"""Magnitude of gravity when it is on (m/s^2)."""

CONTACT_IMPEDANCE = 0.001
"""Constant MuJoCo impedance d of the finger-pad contacts (solimp[0] = solimp[1]).

Small d turns MuJoCo's soft contact into a Kelvin-Voigt spring-damper on the
finger's own mass; the residual "inertance" is d / (1 - d) of the contact-space
inertia, 0.1 % here (derivation in models/README.md, "Contact model").
"""

USERDATA_SLOTS = callback.USERDATA_SLOTS
"""mjData.userdata entries of every variant, for the closed loop's bookkeeping
(`ipms_mj._native.callback`)."""


def load_spec() -> mujoco.MjSpec:
    """Load the base apparatus (models/scene.xml: the seesaw, a floor and a light).

    Returns:
        A fresh spec, which the caller owns.
    """
    return mujoco.MjSpec.from_file(str(MODELS_DIR / "scene.xml"))


def build_spec(params: ApparatusParams, *, base: mujoco.MjSpec | None = None) -> mujoco.MjSpec:
    """Build the spec of one apparatus variant.

    Args:
        params: the variant's physical parameters.
        base: the spec to start from, which is copied and left unchanged;
            None loads `load_spec()`.

    Returns:
        The variant's spec.
    """
    spec = _variant(params, base)
    _set_contacts(spec, spec.compile(), params)
    return spec


def build_model(params: ApparatusParams, *, base: mujoco.MjSpec | None = None) -> mujoco.MjModel:
    """Compile one apparatus variant (`build_spec(...).compile()`, compiled once).

    Args:
        params: the variant's physical parameters.
        base: as in `build_spec`.

    Returns:
        The compiled model.
    """
    spec = _variant(params, base)
    model = spec.compile()
    _set_contacts(spec, model, params)
    return model


def _variant(params: ApparatusParams, base: mujoco.MjSpec | None) -> mujoco.MjSpec:
    """The variant's spec but its contact parameters (`_set_contacts`)."""
    spec = load_spec() if base is None else base.copy()
    dt = params.timestep_s
    spec.option.timestep = dt
    spec.nuserdata = USERDATA_SLOTS
    spec.option.gravity = [0.0, 0.0, -GRAVITY_M_PER_S2 if params.gravity else 0.0]
    # The lock and the range stops are hard constraints (impedance 0.99) with the
    # shortest time constant MuJoCo allows, 2 dt: the stiffest stable choice.
    lock = spec.equality("beam_lock")
    lock.active = params.condition is Condition.FIXED
    lock.solref = [2.0 * dt, 1.0]
    hinge = spec.joint("beam_hinge")
    hinge.range = list(params.pivot_range_rad)
    hinge.solref_limit = [2.0 * dt, 1.0]
    hinge.stiffness = [params.pivot_stiffness_n_m_per_rad, 0.0, 0.0]
    hinge.damping = [params.pivot_damping_n_m_s_per_rad, 0.0, 0.0]
    for name, x in zip(FINGER_NAMES, params.pad_positions_m, strict=True):
        pad = spec.body(f"{name}_pad")
        pad.pos = [x, pad.pos[1], pad.pos[2]]
        finger = spec.body(f"{name}_finger")
        finger.pos = [x, finger.pos[1], finger.pos[2]]
        finger.mass = params.finger_mass_kg
        radius = spec.geom(f"{name}_tip").size[0]
        finger.inertia = [0.4 * params.finger_mass_kg * radius**2] * 3  # solid sphere
        finger.gravcomp = 1.0 if params.finger_gravcomp else 0.0
    return spec


def _set_contacts(spec: mujoco.MjSpec, model: mujoco.MjModel, params: ApparatusParams) -> None:
    """Write each finger-pad pair's solref from the stiffness and damping in SI units.

    Written in `spec` and in `model`, compiled from it (for `body_invweight0`
    at this variant's geometry and masses; the pairs' solref and solimp are
    copied verbatim by the compiler, so the model is as if compiled after).

    With constant impedance d and direct solref (-s, -b), MuJoCo's contact force
    in contact space is f = (s |r| - b r') / ((1 - d) w) - d / (1 - d) a / w,
    where w is the diagonal approximation of the inverse inertia it uses, the
    sum of the two bodies' translational `body_invweight0`. Hence
    s = K (1 - d) w and b = B (1 - d) w make f = K |r| - B r' up to the 0.1 %
    inertance term (models/README.md, "Contact model").
    """
    d = CONTACT_IMPEDANCE
    for name in FINGER_NAMES:
        w = model.body(f"{name}_finger").invweight0[0] + model.body(f"{name}_pad").invweight0[0]
        pair = spec.pair(f"{name}_contact")
        pair.solimp = [d, d, 0.001, 0.5, 2.0]
        pair.solref = [
            -params.contact_stiffness_n_per_m * (1.0 - d) * w,
            -params.contact_damping_n_s_per_m * (1.0 - d) * w,
        ]
        compiled = model.pair(pair.name)
        compiled.solimp[:], compiled.solref[:] = pair.solimp, pair.solref


@dataclasses.dataclass(frozen=True)
class ApparatusIds:
    """Addresses, read by name from one model, of everything a plant reads or drives.

    Per-finger arrays are (4,) int, in FINGER_NAMES order, read-only, and index
    the last axis of MjData fields or of `mujoco.batch.Batch.bind` arrays,
    e.g. `batch.bind("sensordata")[:, ids.pad_force_adr]` is (nsim, 4) in N.

    Attributes:
        pad_force_adr: sensordata index of each pad's normal force (N), the z
            component of its `force` sensor, in the pad frame; positive when the
            finger presses; the massless pad adds no weight.
        touch_adr: sensordata index of each pad's `touch` sensor (N, >= 0).
        actuator_id: each finger's actuator, the index into ctrl (N, pressing
            force) and actuator_force.
        finger_qpos_adr: qpos index of each finger's slide joint (m, downward).
        beam_qpos_adr: qpos index of the beam hinge (rad, positive tilts B's end
            down).
        beam_dof_adr: qvel index of the beam hinge (rad/s).
        beam_angle_adr: sensordata index of the `beam_angle` sensor (rad).
    """

    pad_force_adr: np.ndarray
    touch_adr: np.ndarray
    actuator_id: np.ndarray
    finger_qpos_adr: np.ndarray
    beam_qpos_adr: int
    beam_dof_adr: int
    beam_angle_adr: int

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> ApparatusIds:
        """Read the addresses from a model of the apparatus.

        Args:
            model: a model built by this module (or compiled from models/).

        Returns:
            The addresses.

        Raises:
            KeyError: if the model lacks a named element.
        """
        normal_axis = 2  # z of the pad frame

        def per_finger(address: Callable[[str], int]) -> np.ndarray:
            out = np.array([address(name) for name in FINGER_NAMES], dtype=np.intp)
            out.setflags(write=False)
            return out

        return cls(
            pad_force_adr=per_finger(lambda n: model.sensor(f"{n}_force").adr[0] + normal_axis),
            touch_adr=per_finger(lambda n: model.sensor(f"{n}_touch").adr[0]),
            actuator_id=per_finger(lambda n: model.actuator(n).id),
            finger_qpos_adr=per_finger(lambda n: model.joint(f"{n}_slide").qposadr[0]),
            beam_qpos_adr=int(model.joint("beam_hinge").qposadr[0]),
            beam_dof_adr=int(model.joint("beam_hinge").dofadr[0]),
            beam_angle_adr=int(model.sensor("beam_angle").adr[0]),
        )


def lever_arms_m(model: mujoco.MjModel) -> np.ndarray:
    """Moment arm of each pad about the fulcrum, for the moment Jacobian (m).

    The moment about the hinge axis a of a downward force F at pad point p is
    M = ((p - c) x (-z)) . a F, c the hinge anchor: for the level beam this is
    the signed distance along the beam, positive for B. Evaluated at qpos0
    (beam level), so it is the linearisation of the MOVING analysis.

    Args:
        model: a model of the apparatus.

    Returns:
        (4,) moment arms (m) in FINGER_NAMES order: M = lever_arms_m @ F, with
        M in N m (positive tilts B's end down) and F the (4,) pad forces in N.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    hinge = model.joint("beam_hinge").id
    anchor, axis = data.xanchor[hinge], data.xaxis[hinge]
    pads = np.array([data.site(f"{name}_sensor").xpos for name in FINGER_NAMES])
    return np.cross(pads - anchor, [0.0, 0.0, -1.0]) @ axis
