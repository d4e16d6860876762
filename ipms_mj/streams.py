"""Per-trial random streams: trial k's draws do not depend on the batch it runs in.

Trial k of a run with seed S uses ``SeedSequence(S, spawn_key=(k,))``, the
k-th child of ``SeedSequence(S)``; its two children feed the shares and the
noise, so that fixing the shares does not change the noise. Each trial's noise
generator yields, step after step, three unit normals per agent: process
noise on [force, rate], then measurement noise (layout (nstep, 3, N)). Drawn
in blocks, the stream is the same as drawn at once.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np

from ipms_mj import ziggurat


def trial_generators(seed: int, trial: int) -> tuple[np.random.Generator, np.random.Generator]:
    """(shares generator, noise generator) of trial `trial` of a run seeded `seed`."""
    shares_seq, noise_seq = np.random.SeedSequence(seed, spawn_key=(trial,)).spawn(2)
    return np.random.default_rng(shares_seq), np.random.default_rng(noise_seq)


class Noise:
    """The noise of a batch of trials, drawn and scaled block by block, in time order.

    w_k = chol(Q_d) n_k[:2] on [force (N), rate (N/s)], v_k = sqrt(R) n_k[2] (N).
    """

    def __init__(
        self,
        generators: list[np.random.Generator] | None,
        nagent: int,
        q_d: np.ndarray,
        measurement_var: float,
        *,
        ntrial: int | None = None,
    ):
        """Set up the noise of len(generators) trials; generators None: no noise.

        Args:
          generators: each trial's noise generator, or None for noise-free runs.
          nagent: N.
          q_d: (2, 2) per-step process covariance Q_d.
          measurement_var: R, N^2.
          ntrial: number of trials when generators is None.
        """
        self._generators = generators
        self.ntrial = len(generators) if generators is not None else int(ntrial)
        self.nagent = nagent
        self._chol = np.linalg.cholesky(q_d) if np.any(q_d) else np.zeros((2, 2))
        self._sd = float(np.sqrt(measurement_var))
        self._next = 0
        self._unit: np.ndarray | None = None
        self._time_major: np.ndarray | None = None

    @classmethod
    def zeros(cls, ntrial: int, nagent: int) -> Noise:
        """No noise (the theorems' noise-free runs)."""
        return cls(None, nagent, np.zeros((2, 2)), 0.0, ntrial=ntrial)

    def block(self, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """Noise of steps start..stop-1 (call for consecutive blocks from 0).

        Returns:
          w (stop - start, 2, ntrial, N): process noise on [force (N), rate (N/s)];
          v (stop - start, ntrial, N): measurement noise, N. Time-major views of
          a buffer that the next call overwrites.
        """
        m, nt, na = stop - start, self.ntrial, self.nagent
        unit = self.unit_block(start, stop)
        if self._generators is None:
            return np.zeros((m, 2, nt, na)), np.zeros((m, nt, na))
        if self._time_major is None or self._time_major.shape[0] < m:
            self._time_major = np.empty((m, 3, nt, na))
        out = self._time_major[:m]
        np.copyto(out, unit.transpose(1, 2, 0, 3))  # one strided pass, then contiguous work
        c00, c10, c11, sd = self.scale
        out[:, 1] *= c11
        out[:, 1] += c10 * out[:, 0]  # w_rate = c11 n1 + c10 n0
        out[:, 0] *= c00  # w_force = c00 n0
        out[:, 2] *= sd
        return out[:, :2], out[:, 2]

    @property
    def scale(self) -> tuple[float, float, float, float]:
        """(c00, c10, c11, sd): w_force = c00 n0, w_rate = c11 n1 + c10 n0, v = sd n2."""
        c = self._chol
        return float(c[0, 0]), float(c[1, 0]), float(c[1, 1]), self._sd

    @contextlib.contextmanager
    def lent(self) -> Iterator[np.ndarray | None]:
        """Lend the trials' generators to compiled code that draws the unit normals itself.

        That code draws each trial's normals with `ziggurat.standard_normal`,
        step after step, in the order of `unit_block` (the same numbers).
        Meanwhile each generator's lock is held, so no Python code draws from
        it; afterwards the stream's position is not known here, and
        `unit_block` refuses to go on.

        Yields:
          (ntrial, ziggurat.NADDRESSES) int64 `ziggurat.addresses` of each
          trial's generator, or None for noise-free runs.
        """
        if self._next != 0:
            raise ValueError(f"noise can be lent only from step 0, not {self._next}")
        self._next = -1
        if self._generators is None:
            yield None
            return
        with contextlib.ExitStack() as locks:
            for gen in self._generators:
                locks.enter_context(gen.bit_generator.lock)
            yield np.array([ziggurat.addresses(gen) for gen in self._generators])

    def unit_block(self, start: int, stop: int) -> np.ndarray:
        """The unit normals of steps start..stop-1, trial-major: C-contiguous (ntrial, m, 3, N).

        Noise-free runs get zeros. The next call overwrites it; `scale` turns
        them into the noise exactly as `block` does.
        """
        if start != self._next:
            raise ValueError("noise lent to compiled code cannot be drawn here" if self._next < 0
                             else f"noise blocks must be consecutive: expected start "
                                  f"{self._next}, got {start}")
        self._next = stop
        m, nt, na = stop - start, self.ntrial, self.nagent
        if self._unit is None or self._unit.shape[1] != m:
            self._unit = np.zeros((nt, m, 3, na))  # each trial's draws, contiguous
        unit = self._unit
        if self._generators is not None:
            for row, gen in enumerate(self._generators):
                gen.standard_normal(out=unit[row])
        return unit
