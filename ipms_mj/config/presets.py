"""Named parameter sets (overrides on the defaults, which are the paper's)."""

from __future__ import annotations

from typing import Any

from ipms_mj.config import Config, ConfigError, from_dict

LEVEL_RATIO = 8.0
"""task.moment_bandwidth_ratio of the preset "moving-level" (its comment says why)."""

PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    # The printed matrices A_d = [[0, 1], [-82, -13.04]], B_d = [0, 82.004]
    # (wn = 9.055 rad/s, zeta = 0.720), eta = 7.41, shares sampled per trial.
    "paper": {},
    # The fitted mean response zeta = 0.72, wn = 9.32 rad/s instead of the
    # printed matrices (model.md section 4).
    "paper-zeta-wn": {"task": {"desired_form": "zeta_wn", "zeta": 0.72, "omega_n_rad_s": 9.32}},
    # The source's representative single trial (model.md section 6).
    "representative-trial": {
        "task": {"desired_form": "zeta_wn", "zeta": 0.80, "omega_n_rad_s": 7.86},
        "consensus": {"eta": 6.0},
        "shares": {"fixed": [0.2562, 0.2458, 0.2118, 0.2861]},
    },
    # The free seesaw held level (docs/moving.md section 1.4): the beam free,
    # the force + moment law with beam feedback and its observer, the moment
    # held LEVEL_RATIO times faster than the total, the PD's gains by their
    # bandwidth argument at that ratio (`controllers.beam.pd_gains` with the
    # model's moving inertia 0.0200 kg m^2; 3 significant digits, like the
    # defaults). At the paper's ratio 1 no estimate of the moment keeps the
    # beam level: the moment loop leaves the fingers' own force noise, and
    # the tilt's SD falls as ratio^-5/2; 8 is the ratio that scaling gives for
    # the issue's |tilt| < 0.02 rad in 95 % of trials, predicted before it was
    # measured (99.5 % of 182 trials).
    "moving-level": {
        "apparatus": {"condition": "moving"},
        "task": {"jacobian": "force_moment", "moment_bandwidth_ratio": LEVEL_RATIO,
                 "beam_kp_n_m_per_rad": 4.20, "beam_kd_n_m_s_per_rad": 0.406},
    },
}

DEFAULT_PRESET = "paper"


def preset(name: str) -> Config:
    """The Config of a named preset.

    Raises:
      ConfigError: for an unknown name (lists the known ones).
    """
    if name not in PRESETS:
        raise ConfigError(f"--preset: must be one of {', '.join(PRESETS)}, got {name!r}")
    return from_dict(PRESETS[name])
