"""Per class of modes: the filtered mean response and the noise's exact moments.

For each class (`ipms_mj.theory.modes`), on the analysed (filtered) force:
the mean response over the whole record (mode 0: to the task law's offset;
other classes: per unit share coordinate), the noise variance at every
sample of the steady window, the variance of the window's sum, and, for the
sampling SDs, the covariance between samples on a coarse grid of the window.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.law import LawParams
from ipms_mj.analysis.signals import lowpass
from ipms_mj.theory import kernels
from ipms_mj.theory.filtering import memory_steps
from ipms_mj.theory.modes import Modes, class_inputs
from ipms_mj.theory.setup import LoopSetup

GRID_POINTS = 400
"""At most this many grid samples of the window for the sampling SDs."""


@dataclasses.dataclass(frozen=True)
class ClassMoments:
    """Moments of every class, on the filtered force.

    Attributes:
      mean: (nclass, nstep) filtered mean response, N (classes >= 1 per unit share coordinate).
      var: (nclass, W) noise variance at each window sample, N^2.
      var_mean: (nclass,) noise variance of the window's mean, N^2.
      grid: (ng,) window-relative sample of each grid point.
      grid_cov: (nclass, ng, ng) noise covariance between grid samples, N^2
        (unfiltered off the diagonal, filtered on it; docs/theory.md).
    """

    mean: np.ndarray
    var: np.ndarray
    var_mean: float
    grid: np.ndarray
    grid_cov: np.ndarray


def class_responses(law: LawParams, modes: Modes) -> np.ndarray:
    """(nclass, nstep) unfiltered mean force of each class (see `ClassMoments.mean`), N."""
    inputs = class_inputs(modes, law)
    return np.stack([kernels.mean_response(law.gains, law.dt_s, modes.rows[c], inputs[c])
                     for c in range(modes.nclass)])


def mean_force(law: LawParams, modes: Modes, shares: np.ndarray) -> np.ndarray:
    """(nstep, N) each agent's noise-free force for the shares (N,), N (unfiltered)."""
    raw = class_responses(law, modes)
    coords = raw[modes.mode_class].T * (modes.basis.T @ shares)  # (nstep, N) mode coordinates
    coords[:, 0] = raw[0]
    return coords @ modes.basis.T


def class_moments(setup: LoopSetup, *, measurement_var: float, noise: bool) -> ClassMoments:
    """Compute every class's moments.

    Args:
      setup: the loop (law, modes, Q_d) and the analysis's window and filter.
      measurement_var: R, N^2.
      noise: whether the noise is drawn (else every variance is zero).

    Returns:
      The moments.
    """
    law, modes, window, flt = setup.law, setup.modes, setup.window, setup.flt
    width = window.stop - window.start
    raw = class_responses(law, modes)
    mean = raw if flt is None else lowpass(raw.T[None], setup.fs_hz, cutoff_hz=flt.cutoff_hz,
                                           order=flt.order)[0].T
    stride = max(1, -(-width // GRID_POINTS))
    grid = np.arange(0, width, stride)
    if not noise:
        zeros = np.zeros((modes.nclass, width))
        return ClassMoments(mean, zeros, np.zeros(modes.nclass),
                            grid, np.zeros((modes.nclass, len(grid), len(grid))))
    af, bf, cf, d = ((np.zeros((1, 1)), np.zeros(1), np.zeros(1), 1.0) if flt is None
                     else (flt.af, flt.bf, flt.cf, flt.d))
    margin = 0 if flt is None else 2 * memory_steps(flt)
    first_aug = max(0, window.start - margin)
    weights = setup.weights.copy()
    weights[:first_aug] = 0.0  # below 1e-17 there: the filter's memory
    var = np.empty((modes.nclass, width))
    var_mean = np.empty(modes.nclass)
    grid_cov = np.empty((modes.nclass, len(grid), len(grid)))
    for c in range(modes.nclass):
        stored, var_sum, cov_g, step_g = kernels.forward_covariance(
            law.gains, law.dt_s, modes.rows[c], setup.q_d, measurement_var, af, bf, weights,
            first_aug, window.start, grid + window.start)
        full = kernels.backward_filtered_variance(stored, law.gains, window.start, law.dt_s,
                                                  modes.rows[c], af, bf, cf, d)
        var[c] = full[:width]
        var_mean[c] = var_sum / width**2
        grid_cov[c] = kernels.grid_covariance(cov_g, step_g)
        grid_cov[c][np.diag_indices(len(grid))] = var[c][grid]
    return ClassMoments(mean, var, var_mean, grid, grid_cov)

