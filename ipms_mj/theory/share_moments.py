"""Moments of the share sampler (`ipms_mj.shares`) from a large fixed-seed sample.

The sampler draws N(1/N, C_m), keeps draws inside [0, 1]^N and normalises
them to sum 1 (then, with a task Jacobian beyond the total, projects them onto
the feasible shares and keeps those still inside [0, 1]^N: `ipms_mj.shares`);
the normalised truncated normal has no closed-form moments.
`SAMPLE_SIZE` accepted draws of the same distribution (vectorised rejection,
seed `SAMPLE_SEED`) give its mean and covariance to a relative standard error
of about sqrt(2 / SAMPLE_SIZE) = 0.3 %, and the sample itself is kept for the
fourth moments the sampling SDs need: the covariance of the features
[u, vec(u u^T)], u = s - E s.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from controllers.feasible import ShareConstraints
from ipms_mj import shares as shares_mod
from ipms_mj.config import Config

SAMPLE_SIZE = 1 << 18
"""Accepted draws behind the sampled shares' moments."""
SAMPLE_SEED = 20211101
"""Seed of that sample (fixed: predict is deterministic)."""


@dataclasses.dataclass(frozen=True)
class ShareMoments:
    """Mean, covariance and a sample of the trials' shares.

    Attributes:
      mean: (N,) E[s].
      cov: (N, N) Cov(s) (zero for fixed shares).
      feature_cov: (N + N^2, N + N^2) Cov([u, vec(u u^T)]), u = s - E s
        (None for fixed shares).
    """

    mean: np.ndarray
    cov: np.ndarray
    feature_cov: np.ndarray | None


def share_moments(config: Config) -> ShareMoments:
    """The shares' moments under `config` (exact for fixed shares)."""
    feasible = config.share_constraints()
    if config.shares.fixed:
        mean = shares_mod.fixed(config.shares.fixed, 1, feasible)[0]
        return ShareMoments(mean, np.zeros((len(mean), len(mean))), None)
    return _sampled(config.shares.covariance, feasible)


@functools.lru_cache(maxsize=4)
def _sampled(covariance: tuple[tuple[float, ...], ...],
             feasible: ShareConstraints | None) -> ShareMoments:
    """The moments of the sampler with this C_m (cached: the sample takes ~0.1 s)."""
    sample = _sample(covariance, feasible)
    mean = sample.mean(axis=0)
    dev = sample - mean
    features = np.hstack([dev, (dev[:, :, None] * dev[:, None, :]).reshape(len(dev), -1)])
    features -= features.mean(axis=0)
    feature_cov = features.T @ features / (len(dev) - 1)
    n = len(mean)
    return ShareMoments(mean, feature_cov[:n, :n].copy(), feature_cov)


def _sample(covariance: tuple[tuple[float, ...], ...],
            feasible: ShareConstraints | None) -> np.ndarray:
    """SAMPLE_SIZE accepted draws of the sampler (`ipms_mj.shares.sample`), vectorised."""
    cov = np.array(covariance, dtype=float)
    n = len(cov)
    chol = np.linalg.cholesky(cov)
    rng = np.random.default_rng(SAMPLE_SEED)
    kept, count = [], 0
    while count < SAMPLE_SIZE:
        draws = 1.0 / n + rng.standard_normal((SAMPLE_SIZE, n)) @ chol.T
        inside = draws[np.all((draws >= 0.0) & (draws <= 1.0), axis=1)]
        inside = inside / inside.sum(axis=1, keepdims=True)
        if feasible is not None:
            inside = feasible.project(inside, cov)
            inside = inside[np.all((inside >= 0.0) & (inside <= 1.0), axis=1)]
        if not len(inside) and not count:
            raise shares_mod.SharesError(
                f"{SAMPLE_SIZE} draws of N(1/N, shares.covariance) all fell outside "
                "[0, 1]^N; shrink the covariance")
        kept.append(inside)
        count += len(inside)
    return np.concatenate(kept)[:SAMPLE_SIZE]
