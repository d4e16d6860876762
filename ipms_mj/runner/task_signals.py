"""The task variables of a run's trials: r = J y with the run's Jacobian, and the moment.

Both come from the true finger force ``force`` y (N; on the apparatus the
pads' contact forces tared at t = 0), sample by sample:

- ``task`` (ntrial, nstep, k): r = J y, J = `Config.task_jacobian` (k, N);
  for ``task.jacobian = "total"`` the team's total force (N), for
  ``"force_moment"`` [total force (N), moment (N m)];
- ``moment`` (ntrial, nstep): M = l^T y, N m, l = ``apparatus.pad_positions_m``
  (m; positive M tilts B's end down), on both plants (the ideal plant has no
  beam: its moment is the same function of the forces); only for the
  apparatus's four agents. Its target is 0. The tare does not change it:
  with equal preloads on pads whose arms sum to 0, l^T c_0 = 0.

Each trial's numbers are a fixed-order sum over the fingers (no BLAS), so
they do not depend on the chunking.
"""

from __future__ import annotations

import numpy as np

from ipms_mj.config import Config

NAMES = ("task", "moment")
"""The arrays this module adds to a run's `Trials.extra` (and trials.npz / trials.zarr)."""


def _combine(force: np.ndarray, row: np.ndarray, out: np.ndarray) -> np.ndarray:
    """`out` = sum_i row[i] force[..., i], summed in finger order (one temporary)."""
    np.multiply(force[..., 0], row[0], out=out)
    for i in range(1, len(row)):
        out += row[i] * force[..., i]
    return out


def task_signals(config: Config, force: np.ndarray) -> dict[str, np.ndarray]:
    """``task`` (ntrial, nstep, k) and, for 4 agents, ``moment`` (ntrial, nstep), N and N m.

    Args:
      config: the run's configuration (``task.jacobian``, ``apparatus.pad_positions_m``).
      force: (ntrial, nstep, N) true finger forces, N (NaN after a failure stays NaN).
    """
    jac = config.task_jacobian()
    task = np.empty((*force.shape[:2], len(jac)))
    for r, row in enumerate(jac):
        _combine(force, row, task[..., r])
    out = {"task": task}
    arms = np.asarray(config.apparatus.pad_positions_m, dtype=np.float64)
    if force.shape[2] == len(arms):
        out["moment"] = _combine(force, arms, np.empty(force.shape[:2]))
    return out
