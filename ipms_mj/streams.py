"""Per-trial random streams: trial k's draws do not depend on the batch it runs in.

Trial k of a run with seed S uses ``SeedSequence(S, spawn_key=(k,))``, the
k-th child of ``SeedSequence(S)``; its first two children feed the shares and
the noise, so that fixing the shares does not change the noise; a third feeds
the noise of the measured beam (`beam_generator`, apparatus with beam
feedback only), so that it changes neither. Each trial's noise
generator yields, step after step, three unit normals per agent: process
noise on [force, rate], then measurement noise (layout (nstep, 3, N)). Drawn
in blocks, the stream is the same as drawn at once.

Both plants draw them in compiled code (`ipms_mj._native.noise.step_noise`),
from the generators' own state (`ipms_mj._native.ziggurat`: numpy's own
numbers).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np

from ipms_mj._native import noise as native_noise
from ipms_mj._native import ziggurat


def trial_generators(seed: int, trial: int) -> tuple[np.random.Generator, np.random.Generator]:
    """(shares generator, noise generator) of trial `trial` of a run seeded `seed`."""
    shares_seq, noise_seq = np.random.SeedSequence(seed, spawn_key=(trial,)).spawn(2)
    return np.random.default_rng(shares_seq), np.random.default_rng(noise_seq)


def beam_generator(seed: int, trial: int) -> np.random.Generator:
    """The beam-noise generator of trial `trial`: its stream's third child.

    It draws two unit normals per sample: the measured angle's, then the rate's.
    """
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(trial,)).spawn(3)[2])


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
        beam: tuple[list[np.random.Generator], tuple[float, float]] | None = None,
    ):
        """Set up the noise of len(generators) trials; generators None: no noise.

        Args:
          generators: each trial's noise generator, or None for noise-free runs.
          nagent: N.
          q_d: (2, 2) per-step process covariance Q_d.
          measurement_var: R, N^2.
          ntrial: number of trials when generators is None.
          beam: each trial's beam-noise generator and the (angle rad, rate rad/s)
            noise SDs of the measured beam, or None (no beam feedback).
        """
        self._generators = generators
        self.ntrial = len(generators) if generators is not None else int(ntrial)
        self.nagent = nagent
        chol = np.linalg.cholesky(q_d) if np.any(q_d) else np.zeros((2, 2))
        self.scale = np.array([chol[0, 0], chol[1, 0], chol[1, 1], np.sqrt(measurement_var)])
        """(c00, c10, c11, sd): w_force = c00 n0, w_rate = c11 n1 + c10 n0, v = sd n2."""
        self._next = 0
        self._block: np.ndarray | None = None
        self._addresses = (None if generators is None
                           else np.array([ziggurat.addresses(gen) for gen in generators]))
        self._beam = [] if beam is None else beam[0]
        self.beam_scale = np.array((0.0, 0.0) if beam is None else beam[1], dtype=float)
        """(angle SD rad, rate SD rad/s) of the measured beam's noise."""
        self.beam_addresses = (None if beam is None
                               else np.array([ziggurat.addresses(gen) for gen in beam[0]]))
        """(ntrial, ziggurat.NADDRESSES) the beam generators' addresses, for compiled
        code while `lent` (or None)."""

    @classmethod
    def zeros(cls, ntrial: int, nagent: int) -> Noise:
        """No noise (the theorems' noise-free runs)."""
        return cls(None, nagent, np.zeros((2, 2)), 0.0, ntrial=ntrial)

    def block(self, start: int, stop: int) -> np.ndarray:
        """Noise of steps start..stop-1 (call for consecutive blocks from 0).

        Returns:
          (ntrial, stop - start, 3, N) each trial's noise of each step:
          [w_force (N), w_rate (N/s), v (N)] (process noise on force and rate,
          measurement noise). A buffer that the next call overwrites.
        """
        if start != self._next:
            raise ValueError("noise lent to compiled code cannot be drawn here" if self._next < 0
                             else f"noise blocks must be consecutive: expected start "
                                  f"{self._next}, got {start}")
        self._next = stop
        shape = (self.ntrial, stop - start, 3, self.nagent)
        if self._block is None or self._block.shape != shape:
            self._block = np.zeros(shape)
        if self._generators is not None:
            with self._locked() as generators:
                native_noise.draw_block(generators, self.scale, self._block)
        return self._block

    @contextlib.contextmanager
    def lent(self) -> Iterator[np.ndarray | None]:
        """Lend the trials' generators to compiled code that draws the noise itself.

        That code draws each trial's noise with `_native.noise.step_noise`, step after step
        from step 0 (the numbers `block` would give). Meanwhile each
        generator's lock is held, so no Python code draws from it; afterwards
        the stream's position is not known here, and `block` refuses to go on.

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
        with self._locked() as generators:
            yield generators

    @contextlib.contextmanager
    def _locked(self) -> Iterator[np.ndarray]:
        """The generators' addresses, with their locks held."""
        with contextlib.ExitStack() as locks:
            for gen in [*self._generators, *self._beam]:
                locks.enter_context(gen.bit_generator.lock)
            yield self._addresses
