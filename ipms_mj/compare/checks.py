"""Fail fast: whether both plants can run a config and its batch be analysed."""

from __future__ import annotations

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
    config.check_analysis()
