"""Named parameter sets (overrides on the defaults, which are the paper's)."""

from __future__ import annotations

from typing import Any

from ipms_mj.config import Config, ConfigError, from_dict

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
