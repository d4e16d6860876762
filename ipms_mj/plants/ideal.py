"""The ideal plant: N noisy double integrators in force (model.md section 2).

z_{k+1} = F z_k + B u_k + w_k,  z = [y, ydot]   (exact ZOH discretisation)
m_k     = y_k + v_k

It has no beam: a moment task variable (task.jacobian = "force_moment") is
the moment of the agents' estimated forces, held at its target (0) from the
forces alone; beam feedback is the apparatus's (MOVING).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from controllers import kernels
from controllers.law import LawParams, TeamController
from ipms_mj.config import Config
from ipms_mj.laws import law_params
from ipms_mj.plants import base
from ipms_mj.streams import Noise

BLOCK_STEPS = 128
"""Steps per noise block (its buffers stay in cache), per compiled call and per
NaN/inf check."""

_CHECKED = ("force", "rate", "measured", "estimate", "estimate_rate", "u")
"""The arrays whose first non-finite sample dates a trial's failure."""


class IdealPlant:
    """The law closing the loop on N noisy double integrators (`base.PlantProtocol`)."""

    def __init__(self, law: LawParams):
        """The plant of a law.

        Args:
          law: the controllers' parameters (their control period and steps are the plant's).
        """
        self.law = law

    @classmethod
    def from_config(cls, config: Config, *, threads: int = 0) -> IdealPlant:  # noqa: ARG003
        """The plant of `config`'s law; it runs on one thread whatever `threads` says."""
        return cls(law_params(config))

    def empty(self, ntrial: int) -> dict[str, np.ndarray]:
        """The `base.COMMON` arrays of `ntrial` trials, uninitialised."""
        return base.common_arrays(ntrial, self.law.nstep, self.law.nagent)

    def simulate(self, shares: np.ndarray, noise: Noise, *,
                 progress: Callable[[int], None] | None = None,
                 out: dict[str, np.ndarray] | None = None) -> base.Chunk:
        """Simulate a chunk of trials (`base.PlantProtocol.simulate`).

        A trial fails at its first step whose state is NaN or inf.
        """
        law = self.law
        ntrial, n = shares.shape
        ctrl = TeamController(law, shares)
        arrays = base.outputs(self.empty, ntrial, out)
        failed_at = np.full(ntrial, -1)
        state = np.zeros((2, ntrial, n))  # [force, rate] of every trial and agent
        for start in range(0, law.nstep, BLOCK_STEPS):
            stop = min(start + BLOCK_STEPS, law.nstep)
            kernels.ideal_steps(start, law.gains, ctrl.offsets, ctrl.matrix, ctrl.bias,
                                law.spread, law.dt_s, noise.block(start, stop), state,
                                ctrl.prior, *arrays.values())
            if not np.isfinite(state).all():
                _mark_failures([arrays[name] for name in _CHECKED], failed_at, start, stop)
            if progress is not None:
                progress(stop - start)
        messages = tuple("" if k < 0 else
                         f"state became NaN or inf at step {k} (t = {k * law.dt_s:.6g} s)"
                         for k in failed_at)
        return base.Chunk(arrays, failed_at, messages)


def _mark_failures(arrays: list[np.ndarray], failed_at: np.ndarray, start: int,
                   stop: int) -> None:
    """Record each newly failed trial's first non-finite step in steps start..stop-1.

    NaN and inf never turn finite again in this linear loop (overflow is
    silent in the compiled loop), so checking the state once per block finds
    every failure. Arrays are (ntrial, nstep, N).
    """
    bad = np.zeros((len(failed_at), stop - start), dtype=bool)
    for arr in arrays:
        bad |= ~np.isfinite(arr[:, start:stop]).all(axis=-1)
    for row in np.flatnonzero(bad.any(axis=1) & (failed_at < 0)):
        failed_at[row] = start + int(np.argmax(bad[row]))
