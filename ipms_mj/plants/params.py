"""Physical parameters of the seesaw apparatus: a frozen, self-validating dataclass.

Owned beside the apparatus plant, but without MuJoCo, so that the
configuration can hold and check these values (its ``[apparatus]`` section)
before any model is built; `ipms_mj.plants.mjcf` turns them into a model. The
checks are `controllers.checks`'s: used alone, an error names the bare field
(``timestep_s must be ...``); in a config, ``apparatus.timestep_s: must be ...``.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
from typing import ClassVar

from controllers import checks

FINGER_NAMES = ("a_index", "a_middle", "b_index", "b_middle")
"""The four agents, in the order of every per-finger array: person A at -x, B at +x."""

STABILITY_MARGIN = 0.5
"""Fraction of the Euler stability limit of the contact oscillator that a timestep may use."""

# Geometry of models/seesaw.xml that the validation needs (tests/test_models.py checks them).
BEAM_HALF_LENGTH_M = 0.3
PAD_HALF_LENGTH_M = 0.009
MIN_LEVER_ARM_M = 0.03  # pad clear of the fulcrum stand (half-width 0.02 m), moment arm nonzero
MAX_TILT_RAD = 0.15  # the fingertip stays over its pad: it shifts at most 6.3 mm of 9


class Condition(enum.Enum):
    """Experimental condition: the lever held in place, or free on its fulcrum."""

    FIXED = "fixed"
    MOVING = "moving"


@dataclasses.dataclass(frozen=True)
class ApparatusParams:
    """Physical parameters of one apparatus variant (config section ``[apparatus]``).

    Defaults are untuned guesses unless models/README.md says otherwise; they
    equal the values written in models/seesaw.xml.

    Attributes:
        condition: FIXED locks the beam (equality `beam_lock` active), MOVING
            frees it within `pivot_range_rad`. A string "fixed"/"moving" is
            accepted and converted.
        contact_stiffness_n_per_m: finger-pad contact stiffness K (N/m): the
            normal force is K times the penetration at rest. Default 5000 N/m,
            of the order of a fingertip pulp's stiffness at a few newtons.
        contact_damping_n_s_per_m: finger-pad contact damping B (N s/m).
            Default 10 N s/m: damping ratio B / (2 sqrt(K m)) = 0.5 with the
            default finger mass.
        finger_mass_kg: mass of each finger body (kg), default 0.02 kg.
        finger_gravcomp: whether each finger's weight is compensated (body
            gravcomp 1), so that ctrl alone presses on the pad. If False, the
            pad also carries the finger's weight m g (N) when gravity is on.
        pivot_stiffness_n_m_per_rad: torsional spring of the fulcrum about the
            level beam (N m/rad), default 0 (a free seesaw).
        pivot_damping_n_m_s_per_rad: torsional damping of the fulcrum
            (N m s/rad), default 0.01.
        pivot_range_rad: (lo, hi) tilt limits of the beam (rad), lo <= 0 <= hi;
            positive tilts B's end down. Default (-0.1, 0.1).
        pad_positions_m: pad centres along the beam, signed distance from the
            fulcrum (m), in FINGER_NAMES order: A's two negative, B's two
            positive. Default (-0.25, -0.25, 0.25, 0.25): each person's index
            and middle pads side by side across the beam at one lever arm.
        gravity: gravity on (-9.81 m/s^2 along z) or off.
        timestep_s: physics timestep (s), default 0.0005 (2 substeps per 1 kHz
            control period). It must divide the control period into a whole
            number of physics steps (at most 10,000) and keep the contact oscillator within
            STABILITY_MARGIN of its Euler stability limit
            (see `max_stable_timestep_s`).

        max_contact_loss_s: a closed-loop trial fails when a finger's pad
            reads no contact force for longer than this (s), default 0.5 s
            (the fingers start resting on their pads with preload_n); longer
            than the trial: never.

        preload_n: force with which each finger rests on its pad before the
            trial (N), default 0.5 N (10 % of the per-finger target; a resting
            fingertip). The actuator adds it to the agent's command and the
            sensor is zeroed at rest (tared), as in a lab, so the measured force
            starts at 0; a finger lifts off only when its command falls below
            -preload_n. 0 gives a finger that just touches its pad.

        current_sensors: False (default): a sample's pad forces are those
            MuJoCo computed in the last physics substep, one timestep_s
            (0.5 ms) before the control instant, as a sampled sensor's
            latency. True: the acceleration stage is computed again at the
            control instant to make them current (a batch ~6 % slower).

    Raises:
        controllers.checks.ConfigError: naming the field, the allowed range and
            the value got.
    """

    SECTION: ClassVar[str] = "apparatus"
    condition: Condition = Condition.FIXED
    contact_stiffness_n_per_m: float = 5000.0
    contact_damping_n_s_per_m: float = 10.0
    finger_mass_kg: float = 0.02
    finger_gravcomp: bool = True
    pivot_stiffness_n_m_per_rad: float = 0.0
    pivot_damping_n_m_s_per_rad: float = 0.01
    pivot_range_rad: tuple[float, float] = (-0.1, 0.1)
    pad_positions_m: tuple[float, float, float, float] = (-0.25, -0.25, 0.25, 0.25)
    gravity: bool = True
    timestep_s: float = 0.0005
    max_contact_loss_s: float = 0.5
    preload_n: float = 0.5
    current_sensors: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "condition", checks.choice(Condition, "condition",
                                                            self.condition))
        for name, n in (("pivot_range_rad", 2), ("pad_positions_m", 4)):
            object.__setattr__(self, name, checks.floats(name, getattr(self, name), n))
        for name in ("finger_gravcomp", "gravity", "current_sensors"):
            checks.flag(name, getattr(self, name))
        for name in ("contact_stiffness_n_per_m", "finger_mass_kg", "timestep_s",
                     "max_contact_loss_s"):
            _check_range(name, getattr(self, name), lo_open=True)
        for name in (
            "preload_n",
            "contact_damping_n_s_per_m",
            "pivot_stiffness_n_m_per_rad",
            "pivot_damping_n_m_s_per_rad",
        ):
            _check_range(name, getattr(self, name), lo_open=False)
        self._check_pivot_range()
        self._check_pad_positions()
        self._check_stability()

    def _check_pivot_range(self) -> None:
        lo, hi = self.pivot_range_rad
        if not -MAX_TILT_RAD <= lo <= 0.0 <= hi <= MAX_TILT_RAD or lo == hi:
            checks.fail("pivot_range_rad", f"(lo, hi) with {-MAX_TILT_RAD} <= lo <= 0 <= hi <= "
                        f"{MAX_TILT_RAD} and lo < hi", self.pivot_range_rad)

    def _check_pad_positions(self) -> None:
        outer = BEAM_HALF_LENGTH_M - PAD_HALF_LENGTH_M
        for index, (name, x) in enumerate(zip(FINGER_NAMES, self.pad_positions_m, strict=True)):
            side = -1.0 if name.startswith("a_") else 1.0
            if not MIN_LEVER_ARM_M <= side * x <= outer:
                lo, hi = sorted((side * MIN_LEVER_ARM_M, side * outer))
                checks.fail(f"pad_positions_m[{index}] ({name})", f"in [{lo}, {hi}] m", x)

    def _check_stability(self) -> None:
        dt_max = max_stable_timestep_s(
            self.contact_stiffness_n_per_m, self.contact_damping_n_s_per_m, self.finger_mass_kg
        )
        if self.timestep_s > dt_max:
            checks.fail("timestep_s", f"in (0, {dt_max:.3g}] s for contact_stiffness_n_per_m="
                        f"{self.contact_stiffness_n_per_m}, contact_damping_n_s_per_m="
                        f"{self.contact_damping_n_s_per_m} and finger_mass_kg="
                        f"{self.finger_mass_kg}", self.timestep_s)


def max_stable_timestep_s(
    stiffness_n_per_m: float, damping_n_s_per_m: float, mass_kg: float
) -> float:
    """Largest timestep allowed for a finger of this mass on a contact of this stiffness.

    MuJoCo's Euler integrator is semi-implicit (velocity first) and applies the
    contact force explicitly. For m x'' = -K x - B x' with w = sqrt(K/m),
    zeta = B / (2 sqrt(K m)) and h = w dt the update has the characteristic
    polynomial l^2 - (2 - 2 zeta h - h^2) l + (1 - 2 zeta h), whose roots lie in
    the unit circle (Jury) iff h < 2 (sqrt(zeta^2 + 1) - zeta). The allowed step
    is STABILITY_MARGIN of that limit: the margin also covers the pad side's
    inertia (the beam adds about 8 % to the inverse mass in MOVING).

    Args:
        stiffness_n_per_m: contact stiffness K (N/m), > 0.
        damping_n_s_per_m: contact damping B (N s/m), >= 0.
        mass_kg: finger mass m (kg), > 0.

    Returns:
        The largest allowed timestep (s).
    """
    root_k, root_m = math.sqrt(stiffness_n_per_m), math.sqrt(mass_kg)  # no K m overflow
    omega, zeta = root_k / root_m, damping_n_s_per_m / (2.0 * root_k * root_m)
    # sqrt(zeta^2 + 1) - zeta written so that a huge zeta neither overflows nor cancels
    return STABILITY_MARGIN * 2.0 / (math.hypot(zeta, 1.0) + zeta) / omega


def _check_range(name: str, value: float, *, lo_open: bool) -> None:
    """Fail naming the field unless value is in (0, inf) ([0, inf) if closed)."""
    real = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if not (real and (value > 0.0 if lo_open else value >= 0.0) and value < math.inf):
        checks.fail(name, f"in {'(' if lo_open else '['}0, inf)", value)
