"""Compiled standard normals: numpy's own numbers, from the generators' own state."""

from __future__ import annotations

import threading

import numba
import numpy as np
import pytest

from ipms_mj._native import noise as native_noise
from ipms_mj._native import ziggurat
from ipms_mj.plants.streams import Noise, trial_generators


@numba.njit
def _draw(generators, out):
    """out[t] filled, in order, from the generator of row t of `generators`."""
    for t in range(out.shape[0]):
        row = out[t].ravel()
        for i in range(row.size):
            row[i] = ziggurat.standard_normal(generators[t])


def _held_elsewhere(lock) -> bool:
    """Whether another thread cannot take `lock` now."""
    taken = []

    def take():
        taken.append(lock.acquire(blocking=False))
        if taken[0]:
            lock.release()

    thread = threading.Thread(target=take)
    thread.start()
    thread.join()
    return not taken[0]


@pytest.mark.parametrize("bit_generator", [np.random.PCG64, np.random.SFC64, np.random.Philox])
def test_draws_are_numpys_and_advance_the_generator(bit_generator):
    ours, twin = (np.random.Generator(bit_generator(7)) for _ in range(2))
    out = np.empty((1, 1_000_000))
    _draw(ziggurat.addresses(ours)[None], out)
    np.testing.assert_array_equal(out[0], twin.standard_normal(out.shape[1]))
    # the rare branches ran: beyond r = 3.654 every draw comes from the tail
    assert np.sum(np.abs(out) > 3.6541528853610087) > 50
    # the Generator goes on from where the compiled draws left it
    np.testing.assert_array_equal(ours.standard_normal(1000), twin.standard_normal(1000))


@numba.njit
def _draw_steps(generators, scale, out):
    """out (m, 3, ntrial, N): each trial's noise, step after step, as the apparatus draws it."""
    for t in range(out.shape[2]):
        for j in range(out.shape[0]):
            native_noise.step_noise(generators[t], scale, out[j, :, t, :])


def test_lent_noise_is_the_blocks_noise():
    def noise():
        gens = [trial_generators(3, k)[1] for k in range(4)]
        return Noise(gens, 4, np.array([[1e-4, 3e-4], [3e-4, 1e-2]]), 0.01), gens

    lent, gens = noise()
    out = np.empty((300, 3, 4, 4))
    with lent.lent() as generators:
        assert generators.shape == (4, ziggurat.NADDRESSES)
        assert all(_held_elsewhere(g.bit_generator.lock) for g in gens)  # no Python draws meanwhile
        _draw_steps(generators, lent.scale, out)
    assert not any(_held_elsewhere(g.bit_generator.lock) for g in gens)
    blocks = noise()[0]
    parts = [blocks.block(0, 100).copy(), blocks.block(100, 300)]  # (ntrial, m, 3, N) each
    np.testing.assert_array_equal(out, np.concatenate(parts, axis=1).transpose(1, 2, 0, 3))
    with pytest.raises(ValueError, match="lent to compiled code"):
        lent.block(0, 10)


def test_block_scales_numpys_normals():
    gen, twin = (trial_generators(3, 0)[1] for _ in range(2))
    q_d = np.array([[1e-4, 3e-4], [3e-4, 1e-2]])
    drawn = Noise([gen], 4, q_d, 0.01).block(0, 50)[0]  # (50, 3, 4): [w_force, w_rate, v]
    unit = twin.standard_normal((50, 3, 4))  # the trial's stream, step after step
    c = np.linalg.cholesky(q_d)
    # the same IEEE products and sums, in the same order: equal to the last bit
    np.testing.assert_array_equal(drawn[:, 0], c[0, 0] * unit[:, 0])
    np.testing.assert_array_equal(drawn[:, 1], c[1, 1] * unit[:, 1] + c[1, 0] * unit[:, 0])
    np.testing.assert_array_equal(drawn[:, 2], 0.1 * unit[:, 2])


def test_noise_is_lent_only_from_the_start():
    noise = Noise.zeros(2, 4)
    noise.block(0, 10)
    with pytest.raises(ValueError, match="only from step 0, not 10"), noise.lent():
        pass
    with Noise.zeros(2, 4).lent() as generators:
        assert generators is None
