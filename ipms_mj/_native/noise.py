"""The compiled noise step: each trial's unit normals from its own generator, scaled.

Both plants draw their noise with `step_noise` (the ideal plant block by
block through `draw_block`, the apparatus inside its control callback), so
trial k's noise is the same numbers in both. The draws are numpy's own
(`ziggurat`), from the generators' state in place.
"""

from __future__ import annotations

import functools

import numba
import numpy as np

from ipms_mj._native import jitcache, ziggurat


@numba.njit(cache=True, inline="always")
def step_noise(generator, scale, out):
    """One step's noise of one trial, from its generator: out (3, N) = [w_force, w_rate, v].

    Draws the step's 3N unit normals n (rows n0, n1, n2, in this order) and
    scales them: w_force = c00 n0 (N), w_rate = c11 n1 + c10 n0 (N/s),
    v = sd n2 (N), with scale = (c00, c10, c11, sd) (`streams.Noise.scale`).

    Args:
      generator: (ziggurat.NADDRESSES,) int64 `ziggurat.addresses` of the generator.
      scale: (4,) float64.
      out: (3, N) float64, written.
    """
    n = out.shape[1]
    for j in range(3):
        for i in range(n):
            out[j, i] = ziggurat.standard_normal(generator)
    for i in range(n):
        out[1, i] = out[1, i] * scale[2] + scale[1] * out[0, i]
        out[0, i] = out[0, i] * scale[0]
        out[2, i] = out[2, i] * scale[3]


@numba.njit(cache=True)
def _draw_block(generators, scale, out):
    """Fill out (ntrial, m, 3, N) with m steps' noise of every trial, each trial's in step order."""
    for t in range(out.shape[0]):
        for j in range(out.shape[1]):
            step_noise(generators[t], scale, out[t, j])


_BUILD = (jitcache.fingerprint(ziggurat),)
"""The source of the compiled code `_draw_block` inlines from another module."""


@numba.njit(cache=True)
def _built_with():
    """`_BUILD` as it was when the cached `_draw_block` was compiled."""
    return _BUILD


@functools.cache
def _fresh_draw_block():
    """`_draw_block`, recompiled if its cache holds code of another `ziggurat` (`jitcache`)."""
    jitcache.refresh(_built_with, _BUILD, _draw_block)
    return _draw_block


def draw_block(generators: np.ndarray, scale: np.ndarray, out: np.ndarray) -> None:
    """Fill `out` with the next steps' noise of every trial (`step_noise`, step after step).

    Args:
      generators: (ntrial, ziggurat.NADDRESSES) int64 `ziggurat.addresses`;
        the caller holds their locks.
      scale: (4,) (c00, c10, c11, sd).
      out: (ntrial, m, 3, N) float64, written: m steps of [w_force, w_rate, v].
    """
    _fresh_draw_block()(generators, scale, out)
