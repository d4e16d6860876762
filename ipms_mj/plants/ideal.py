"""The ideal plant: N noisy double integrators in force (model.md section 2).

z_{k+1} = F z_k + B u_k + w_k,  z = [y, ydot]   (exact ZOH discretisation)
m_k     = y_k + v_k

It has no beam: a moment task variable (task.jacobian = "force_moment") is
the moment of the agents' estimated forces, held at its target (0) from the
forces alone; beam feedback is the apparatus's (MOVING).
"""

from __future__ import annotations

from collections.abc import Callable, Collection

import numpy as np

from controllers import ideal_loop, laws, protocol
from controllers.law import LawParams
from controllers.protocol import Law, Offer
from ipms_mj.config import Config, law_of, law_params
from ipms_mj.plants import base
from ipms_mj.plants.base import BLOCK_STEPS
from ipms_mj.plants.streams import Noise

_CHECKED = ("force", "rate", "measured", "estimate", "estimate_rate", "u")
"""The arrays whose first non-finite sample dates a trial's failure."""


class IdealPlant:
    """The law closing the loop on N noisy double integrators (`base.PlantProtocol`)."""

    def __init__(self, law: LawParams, kind: Law | None = None, settings: object = None):
        """The plant of a law.

        Args:
          law: the task and noise the law is built on (its control period and
            steps are the plant's).
          kind: the law that closes the loop (`controllers.protocol`); None: the paper's.
          settings: its settings (None: their defaults).
        """
        self.law = law
        self.kind = kind or laws.LAWS[laws.DEFAULT]
        self.built = self.kind.build(law, settings or self.kind.settings(), Offer())
        self._loop = protocol.specialise(ideal_loop, self.kind)

    @classmethod
    def from_config(cls, config: Config, *, threads: int = 0) -> IdealPlant:  # noqa: ARG003
        """The plant of `config`'s law; it runs on one thread whatever `threads` says."""
        return cls(law_params(config), *law_of(config))

    def empty(self, ntrial: int, names: Collection[str] | None = None) -> dict[str, np.ndarray]:
        """The `base.COMMON` arrays of `ntrial` trials, then the law's own, uninitialised.

        `names`: only these (None: all).
        """
        nstep, n = self.law.nstep, self.law.nagent
        shapes = {name: arr.shape[1:] for name, arr in base.common_arrays(0, nstep, n).items()}
        for name, arr in base.law_arrays(self.built.signals, 0, nstep, n).items():
            shapes.setdefault(name, arr.shape[1:])
        return base.chosen(shapes, ntrial, names)

    def simulate(self, shares: np.ndarray, noise: Noise, *,  # noqa: PLR0913
                 progress: Callable[[int], None] | None = None,
                 out: dict[str, np.ndarray] | None = None,
                 names: Collection[str] | None = None) -> base.Chunk:
        """Simulate a chunk of trials (`base.PlantProtocol.simulate`).

        A trial fails at its first step whose state is NaN or inf.
        """
        law = self.law
        ntrial, n = shares.shape
        arrays = base.outputs(self.empty, ntrial, out, names)
        failed_at = np.full(ntrial, -1)
        state = np.zeros((2, ntrial, n))  # [force, rate] of every trial and agent
        law_state = self.built.initial(shares)
        plant = tuple(arrays.get(name, np.empty((0, 0, n))) for name in base.PLANT_SIGNALS)
        records = base.law_records(self.built.signals, arrays, ntrial, law.nstep, n)
        written = set(base.PLANT_SIGNALS) | {s.name for s in self.built.signals}
        checked = [name for name in _CHECKED if name in written and name in arrays]
        for start in range(0, law.nstep, BLOCK_STEPS):
            stop = min(start + BLOCK_STEPS, law.nstep)
            self._loop.ideal_steps(start, self.built.const, law.dt_s, noise.block(start, stop),
                                   state, law_state, plant, records)
            if not np.isfinite(state).all():
                _mark_failures([arrays[name] for name in checked], failed_at, start, stop,
                               np.isfinite(state).all(axis=(0, 2)))
            if progress is not None:
                progress(stop - start)
        messages = tuple("" if k < 0 else
                         f"state became NaN or inf at step {k} (t = {k * law.dt_s:.6g} s)"
                         for k in failed_at)
        return base.Chunk(arrays, failed_at, messages)


def _mark_failures(arrays: list[np.ndarray], failed_at: np.ndarray, start: int,  # noqa: PLR0913
                   stop: int, finite: np.ndarray) -> None:
    """Record each newly failed trial's first non-finite step in steps start..stop-1.

    NaN and inf never turn finite again in this linear loop (overflow is
    silent in the compiled loop), so checking the state once per block finds
    every failure. Arrays are (ntrial, nstep, N); with none held, a trial
    whose state is not `finite` at the block's end fails at its first step.
    """
    bad = np.zeros((len(failed_at), stop - start), dtype=bool)
    if not arrays:
        bad[~finite, 0] = True
    for arr in arrays:
        bad |= ~np.isfinite(arr[:, start:stop]).all(axis=-1)
    for row in np.flatnonzero(bad.any(axis=1) & (failed_at < 0)):
        failed_at[row] = start + int(np.argmax(bad[row]))
