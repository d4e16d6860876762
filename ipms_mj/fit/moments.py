"""The model side of a study fit: the statistic vector's expectation under a config.

The team average's mean step response is the noise-free run (the loop is
linear, the noises have zero mean and the shares do not move the average),
filtered like the data; the covariances are `ipms_mj.theory.predict`'s exact
expected covariances of the same estimators for K trials.
"""

from __future__ import annotations

import numpy as np

from ipms_mj import config as config_mod
from ipms_mj import runner
from ipms_mj.fit.statistics import BLOCKS, Layout


def model_config(cfg: config_mod.Config, layout: Layout) -> config_mod.Config:
    """`cfg` with the analysis windows and filter of `layout` (what predict reads)."""
    t = layout.t
    return config_mod.from_dict({"analysis": {
        "steady_s": [float(t[layout.steady.start]), float(t[layout.steady.stop - 1])],
        "filter_hz": float(layout.filter_hz)}}, cfg)


def step_mean(cfg: config_mod.Config, layout: Layout) -> np.ndarray:
    """(nstep,) the team average's expected force, N: the noise-free run, filtered."""
    n = cfg.nagent
    quiet = config_mod.from_dict({"noise": {"enabled": False},
                                  "shares": {"fixed": [1.0 / n] * n}}, cfg)
    return layout.prepare(runner.run(quiet).force)[0].mean(axis=1)


def model_vector(cfg: config_mod.Config, layout: Layout, ntrial: int) -> np.ndarray:
    """The expected statistic vector for `ntrial` trials of `cfg` (N, then N^2)."""
    from ipms_mj.theory import predict  # noqa: PLC0415 (the moments' modules load on use)

    cfg = model_config(cfg, layout)
    covs = predict(cfg, ntrial=ntrial)["covariances"]
    return layout.vector(step_mean(cfg, layout), {b: covs[b] for b in BLOCKS[1:]})
