"""The model's configuration on a data set's time base, and the fitted parameters' keys.

The model runs at the data's sampling rate for the data's duration (the
control rate is a model parameter: R is a per-sample variance at it), so model
and data samples coincide; the target's step is at t = 0, the data's first sample.
"""

from __future__ import annotations

import math

import numpy as np

from ipms_mj import config as config_mod
from ipms_mj.analysis import AnalysisError

TIME_ZERO_TOLERANCE = 0.01
"""How far the data's first sample may be from t = 0 (the step), in sampling intervals."""


def data_config(base: config_mod.Config, t: np.ndarray, *,
                target_force_n: float | None) -> config_mod.Config:
    """`base` with the trial's duration and rate of the time base `t` (and its target).

    Args:
      base: the configuration (preset, --config, --set) to start from.
      t: (nstep,) uniform sample times of the data, s, starting at 0.
      target_force_n: the data's per-finger target, N, or None to keep base's.

    Returns:
      The config with trial.control_rate_hz = the data's rate and
      trial.duration_s = its last time.

    Raises:
      AnalysisError: if the data does not start at t = 0.
    """
    dt = (t[-1] - t[0]) / (len(t) - 1)
    if abs(t[0]) > TIME_ZERO_TOLERANCE * dt:
        raise AnalysisError(f"time: the data must start at t = 0 s (the target's step), got "
                            f"t[0] = {t[0]:.6g} s")
    rate = 1.0 / dt
    steps = len(t) - 1
    overrides: dict = {"trial": {"control_rate_hz": rate, "duration_s": steps / rate}}
    if target_force_n is not None:
        overrides["task"] = {"target_force_n": float(target_force_n)}
    cfg = config_mod.from_dict(overrides, base)
    if cfg.trial.nstep != len(t) or not math.isclose(cfg.trial.dt_s, dt, rel_tol=1e-9):
        raise AnalysisError(f"time: {len(t)} samples at {rate:.9g} Hz do not make a whole "
                            "number of control steps")
    return cfg
