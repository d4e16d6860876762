"""The plant protocol: built from its own parameters, one method that simulates a chunk of trials.

A plant takes the shares and the noise of a chunk of trials and returns one
`Chunk`: trial-major arrays (ntrial, nstep, ...) that it allocated and owns,
and each trial's failure. Trial k's numbers depend on its own shares and noise
only, never on the other trials of the chunk.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Collection
from typing import Protocol

import numpy as np

from controllers.protocol import Signal
from ipms_mj.config import Config
from ipms_mj.plants.streams import Noise

BLOCK_STEPS = 128
"""Control steps a plant simulates per block: one compiled call (the ideal
plant's kernel on one noise block, whose buffers stay in cache; the
apparatus's `Batch.step`), then one failure check and one progress report."""

COMMON = ("force", "rate", "measured", "estimate", "estimate_rate", "u", "a_task", "u_perp")
"""Arrays every plant's chunk holds: (ntrial, nstep, N) true force y (N), its rate
(N/s), measured force (N), the posterior estimates yhat (N) and ydothat (N/s),
the command u (N/s^2), the inter-agent part u_perp (u_cons, in null(J), N/s^2);
a_task (ntrial, nstep) the first task variable's command (N/s^2; for J = 1^T the
task-level command, u_par = a_task 1; else u_par = u - u_perp)."""

PLANT_SIGNALS = ("force", "rate", "measured", "u")
"""The `COMMON` arrays the plant records; the others are the law's (NaN if it lacks one)."""


@dataclasses.dataclass(frozen=True)
class Chunk:
    """A chunk of simulated trials, trial-major.

    Attributes:
      arrays: the `COMMON` arrays, then the plant's own, each (ntrial, nstep, ...)
        (only those asked for: `PlantProtocol.empty`).
        A failed trial's samples from its failure on are not meaningful.
      failed_at: (ntrial,) int, the first failed step of each trial, or -1.
      messages: why each trial failed ("" where it did not), with its step and time.
    """

    arrays: dict[str, np.ndarray]
    failed_at: np.ndarray
    messages: tuple[str, ...]

    def __post_init__(self):
        ntrial = len(self.failed_at)
        wrong = {k: v.shape for k, v in self.arrays.items() if v.shape[0] != ntrial}
        if wrong or len(self.messages) != ntrial:
            raise ValueError(f"Chunk of {ntrial} trials: arrays {wrong}, "
                             f"{len(self.messages)} messages")


def outputs(empty: Callable[..., dict[str, np.ndarray]], ntrial: int,
            out: dict[str, np.ndarray] | None,
            names: Collection[str] | None = None) -> dict[str, np.ndarray]:
    """`out` checked against what `empty(ntrial, names)` would make, or that if None.

    Raises:
      ValueError: if `out` lacks an array, or one's shape, dtype or layout differs.
    """
    if out is None:
        return empty(ntrial, names)
    wanted = {name: (arr.shape, arr.dtype) for name, arr in empty(0, names).items()}
    for name, (shape, dtype) in wanted.items():
        arr = out.get(name)
        if (arr is None or arr.shape != (ntrial, *shape[1:]) or arr.dtype != dtype
                or not arr.flags.c_contiguous):
            raise ValueError(f"out[{name!r}]: needs a C-contiguous {dtype} array of shape "
                             f"{(ntrial, *shape[1:])}, got "
                             f"{None if arr is None else (arr.shape, arr.dtype, arr.strides)}")
    return {name: out[name] for name in wanted}


def law_records(signals: tuple[Signal, ...], arrays: dict[str, np.ndarray], ntrial: int,
                nstep: int, nagent: int) -> tuple[np.ndarray, ...]:
    """The (ntrial, nstep, width) views of `arrays` a law's step records its `signals` into.

    A signal without an array is not recorded (a (0, 0, width) placeholder);
    a common law signal the law does not write is NaN.
    """
    for name in COMMON:
        if name in arrays and name not in PLANT_SIGNALS and all(s.name != name for s in signals):
            arrays[name].fill(np.nan)
    return tuple(arrays[s.name].reshape(ntrial, nstep, s.size(nagent)) if s.name in arrays
                 else np.empty((0, 0, s.size(nagent))) for s in signals)


def law_arrays(signals: tuple[Signal, ...], ntrial: int, nstep: int,
               nagent: int) -> dict[str, np.ndarray]:
    """Uninitialised arrays of a law's signals: (ntrial, nstep) for width 1, else (.., width)."""
    return {s.name: np.empty((ntrial, nstep) if s.size(nagent) == 1 and s.width != "N"
                             else (ntrial, nstep, s.size(nagent))) for s in signals}


def common_arrays(ntrial: int, nstep: int, nagent: int) -> dict[str, np.ndarray]:
    """Uninitialised `COMMON` arrays of a chunk, C-contiguous float64."""
    return {name: np.empty((ntrial, nstep) if name == "a_task" else (ntrial, nstep, nagent))
            for name in COMMON}


def chosen(shapes: dict[str, tuple[int, ...]], ntrial: int,
           names: Collection[str] | None) -> dict[str, np.ndarray]:
    """Uninitialised (ntrial, *shape) float64 arrays of `shapes`, only `names` (None: all)."""
    return {name: np.empty((ntrial, *shape)) for name, shape in shapes.items()
            if names is None or name in names}


class PlantProtocol(Protocol):
    """What the runner needs of a plant."""

    @classmethod
    def from_config(cls, config: Config, *, threads: int = 0) -> PlantProtocol:
        """The plant of `config`'s sections (its own parameters only); `threads` for batches.

        Raises:
          ConfigError: if `config` cannot run on this plant.
        """
        ...

    def empty(self, ntrial: int, names: Collection[str] | None = None) -> dict[str, np.ndarray]:
        """Uninitialised, C-contiguous arrays of `ntrial` trials: those `simulate` fills.

        `names`: only these (None: every array the plant and its law declare);
        ``empty(0)`` declares them, with their shapes, at no cost.
        """
        ...

    def simulate(self, shares: np.ndarray, noise: Noise, *,  # noqa: PLR0913
                 progress: Callable[[int], None] | None = None,
                 out: dict[str, np.ndarray] | None = None,
                 names: Collection[str] | None = None) -> Chunk:
        """Simulate a chunk of trials, computing and holding only the arrays `names` (None: all).

        Args:
          shares: (ntrial, N) sharing ratios, each row summing to 1.
          noise: the trials' noise (`ipms_mj.plants.streams.Noise`), from step 0.
          progress: called with the number of control steps just completed
            (of every trial of the chunk).
          out: the arrays to fill, as `empty(ntrial, names)` would make them (e.g.
            rows of a whole run's, C-contiguous); None: allocated here.
          names: the arrays to compute and hold (`empty`); None: all.

        Returns:
          The chunk's trial-major arrays (`out`, if given) and failures.
        """
        ...
