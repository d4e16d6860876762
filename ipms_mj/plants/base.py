"""The plant protocol: built from its own parameters, one method that simulates a chunk of trials.

A plant takes the shares and the noise of a chunk of trials and returns one
`Chunk`: trial-major arrays (ntrial, nstep, ...) that it allocated and owns,
and each trial's failure. Trial k's numbers depend on its own shares and noise
only, never on the other trials of the chunk.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Protocol

import numpy as np

from ipms_mj.config import Config
from ipms_mj.streams import Noise

COMMON = ("force", "rate", "measured", "estimate", "estimate_rate", "u", "a_task", "u_perp")
"""Arrays every plant's chunk holds: (ntrial, nstep, N) true force y (N), its rate
(N/s), measured force (N), the posterior estimates yhat (N) and ydothat (N/s),
the command u (N/s^2), the inter-agent part u_perp (N/s^2); a_task (ntrial,
nstep) the task-level command (N/s^2, u_par = a_task 1)."""


@dataclasses.dataclass(frozen=True)
class Chunk:
    """A chunk of simulated trials, trial-major.

    Attributes:
      arrays: the `COMMON` arrays, then the plant's own, each (ntrial, nstep, ...).
        A failed trial's samples from its failure on are not meaningful.
      failed_at: (ntrial,) int, the first failed step of each trial, or -1.
      messages: why each trial failed ("" where it did not), with its step and time.
    """

    arrays: dict[str, np.ndarray]
    failed_at: np.ndarray
    messages: tuple[str, ...]

    def __post_init__(self):
        missing = [name for name in COMMON if name not in self.arrays]
        if missing:
            raise ValueError(f"Chunk.arrays lacks {missing}")
        ntrial = len(self.failed_at)
        wrong = {k: v.shape for k, v in self.arrays.items() if v.shape[0] != ntrial}
        if wrong or len(self.messages) != ntrial:
            raise ValueError(f"Chunk of {ntrial} trials: arrays {wrong}, "
                             f"{len(self.messages)} messages")


def common_arrays(ntrial: int, nstep: int, nagent: int) -> dict[str, np.ndarray]:
    """Uninitialised `COMMON` arrays of a chunk, C-contiguous float64."""
    return {name: np.empty((ntrial, nstep) if name == "a_task" else (ntrial, nstep, nagent))
            for name in COMMON}


class PlantProtocol(Protocol):
    """What the runner needs of a plant."""

    @classmethod
    def from_config(cls, config: Config, *, threads: int = 0) -> PlantProtocol:
        """The plant of `config`'s sections (its own parameters only); `threads` for batches.

        Raises:
          ConfigError: if `config` cannot run on this plant.
        """
        ...

    def simulate(self, shares: np.ndarray, noise: Noise, *,
                 progress: Callable[[int], None] | None = None) -> Chunk:
        """Simulate a chunk of trials.

        Args:
          shares: (ntrial, N) sharing ratios, each row summing to 1.
          noise: the trials' noise (`ipms_mj.streams.Noise`), from step 0.
          progress: called with the number of control steps just completed
            (of every trial of the chunk).

        Returns:
          The chunk's trial-major arrays and failures.
        """
        ...
