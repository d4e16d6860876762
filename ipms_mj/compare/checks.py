"""Fail fast: whether both plants can run a config and its batch be analysed."""

from __future__ import annotations

import numpy as np

from ipms_mj.analysis import AnalysisError, butterworth_sos, window_slice
from ipms_mj.config import Config, ConfigError
from ipms_mj.plants import apparatus as apparatus_plant


def check_config(config: Config, *, ntrial: int) -> None:
    """Fail before any work unless both plants can run `config` and its batch be analysed.

    Raises:
      ConfigError: naming the key (or ``ntrial``), the allowed range and the value.
    """
    if ntrial < 2:
        raise ConfigError(f"ntrial: must be an integer >= 2 (the analyses need two trials), "
                          f"got {ntrial}")
    apparatus_plant.check(config)
    check_analysis_settings(config)


def check_analysis_settings(config: Config) -> None:
    """Fail unless the config's analyses can run on its trials.

    The windows must lie within a trial and the filter's cut-off below the
    Nyquist rate.

    Raises:
      ConfigError: naming the key, the allowed range and the value.
    """
    t = np.arange(config.trial.nstep) * config.trial.dt_s
    for key in ("steady_s", "transient_s"):
        try:
            window_slice(t, getattr(config.analysis, key), name=f"analysis.{key}")
        except AnalysisError as err:
            raise ConfigError(
                f"{err} (trials of trial.duration_s = {config.trial.duration_s:g} s at "
                f"trial.control_rate_hz = {config.trial.control_rate_hz:g}; set it with --set "
                f"analysis.{key}=[START,END])") from None
    try:
        if config.analysis.filter_hz:
            butterworth_sos(config.trial.control_rate_hz, cutoff_hz=config.analysis.filter_hz)
    except AnalysisError as err:
        raise ConfigError(f"analysis.filter_hz: {err} (0 turns the filter off)") from None
