"""Only the signals asked for are computed and held: a chunk's traced allocations, by formula."""

from __future__ import annotations

import tracemalloc

import numpy as np
from conftest import make_config

from ipms_mj import runner
from ipms_mj.plants.base import BLOCK_STEPS
from ipms_mj.runner import Plant, engine
from ipms_mj.store import plant_signals
from ipms_mj.store.zarrstore import TrialStore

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


def test_the_summary_pass_reads_a_chunk_in_pieces_with_the_same_numbers(tmp_path):
    specs = plant_signals(CFG, Plant.IDEAL)
    st = TrialStore.create(tmp_path / "t.zarr", config=CFG, seed=1, plant=Plant.IDEAL, ntrial=7,
                           chunk_size=4, specs=specs, signals=("force",), dtype="float32")
    engine.run_to_store(st, engine.RunSpec(CFG, 1, Plant.IDEAL, signals=("force",)))
    whole, pieces = list(st.iter_marked("force")), list(st.iter_marked("force", piece=3))
    assert [ids.tolist() for ids, _, _ in pieces] == [[0, 1, 2], [3], [4, 5, 6]]
    for k in range(3):
        np.testing.assert_array_equal(np.concatenate([p[k] for p in pieces]),
                                      np.concatenate([w[k] for w in whole]))
