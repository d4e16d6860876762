"""Only the signals asked for are computed and held: a chunk's traced allocations, by formula."""

from __future__ import annotations

import tracemalloc

from conftest import make_config

from ipms_mj import runner
from ipms_mj.plants.base import BLOCK_STEPS
from ipms_mj.runner import Plant
from ipms_mj.store import plant_signals

NTRIAL, NAGENT = 64, 4
CFG = make_config("trial.duration_s=2", "analysis.steady_s=[1,2]", "analysis.transient_s=[0,1]")
FIXED_BYTES = 1_000_000
"""What a chunk allocates besides its (ntrial x nstep) arrays and noise block: the law's
tables (a few float64 per step: 2001 steps, 16 kB each), the trials' generators and
shares (O(ntrial)), numpy's temporaries of one block; 1 MB bounds them with room."""


def _peak(signals):
    """Peak traced bytes while one chunk of NTRIAL trials runs and its `Trials` is made."""
    next(runner.iter_chunks(CFG, ntrial=2, signals=signals))  # compiled code loaded first
    tracemalloc.start()
    try:
        for _ in runner.iter_chunks(CFG, ntrial=NTRIAL, chunk_size=NTRIAL, signals=signals):
            pass
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_force_only_chunk_holds_the_force_and_one_noise_block():
    nstep = CFG.trial.nstep
    force = NTRIAL * nstep * NAGENT * 8
    noise_block = NTRIAL * BLOCK_STEPS * 3 * NAGENT * 8
    bound = force + noise_block + FIXED_BYTES
    assert _peak(("force",)) <= bound
    assert _peak(None) > 4 * bound  # every signal: eight (ntrial, nstep, N) arrays and more


def test_the_store_layout_is_declared_without_a_simulation(monkeypatch):
    def no_run(*args, **kwargs):
        raise AssertionError("a probe simulation ran")

    for plant in (Plant.IDEAL, Plant.APPARATUS):
        monkeypatch.setattr(runner.PLANTS[plant], "simulate", no_run)
        specs = plant_signals(CFG, plant)
        assert specs["force"].tail == (NAGENT,) and specs["moment"].tail == ()
    assert "qpos" in specs and specs["task"].tail == (1,)
