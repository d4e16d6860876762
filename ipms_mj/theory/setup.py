"""What `predict` derives from a config alone, cached per config (like `config.law_params`)."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from controllers.law import LawParams
from ipms_mj.analysis.errors import AnalysisError, check_time
from ipms_mj.analysis.signals import window_slice
from ipms_mj.config import Config, ConfigError, law_params, process_cov
from ipms_mj.theory.filtering import FilterModel, filter_model, window_weights
from ipms_mj.theory.modes import Modes, decompose


@dataclasses.dataclass(frozen=True)
class LoopSetup:
    """The loop and the analysis's choices, as arrays.

    Attributes:
      law: the law (gains, offsets).
      modes: its Laplacian modes.
      q_d: (2, 2) per-step process-noise covariance.
      fs_hz: sampling rate, Hz, as the analysis computes it from t.
      window: the steady window's samples.
      flt: the analysis filter (None: off).
      weights: (nstep,) w with sum_{k in window} y_f(k) = w . y (`window_weights`).
    """

    law: LawParams
    modes: Modes
    q_d: np.ndarray
    fs_hz: float
    window: slice
    flt: FilterModel | None
    weights: np.ndarray


@functools.lru_cache(maxsize=16)
def loop_setup(config: Config) -> LoopSetup:
    """The setup of `config` (cached; arrays shared: do not modify them).

    Raises:
      ConfigError: if the steady window lies outside the record.
    """
    law = law_params(config)
    t = np.arange(law.nstep) * law.dt_s
    fs_hz = check_time(t, law.nstep)
    try:
        window = window_slice(t, config.analysis.steady_s, name="analysis.steady_s")
    except AnalysisError as err:
        raise ConfigError(str(err)) from None
    flt = filter_model(fs_hz, config.analysis.filter_hz) if config.analysis.filter_hz else None
    weights = window_weights(law.nstep, window, None if flt is None else flt.sos)
    weights.flags.writeable = False
    return LoopSetup(law, decompose(law), np.ascontiguousarray(process_cov(config)), fs_hz,
                     window, flt, weights)
