"""Only the signals asked for are computed and held: a chunk's traced allocations, by formula."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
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


@pytest.mark.parametrize("plant", [Plant.IDEAL, Plant.APPARATUS])
@pytest.mark.parametrize("signals", [("force",), ("u_par", "moment"), ("rate", "estimate")])
def test_signals_asked_for_are_those_of_the_whole_run_and_the_others_nan(plant, signals):
    cfg = make_config("trial.duration_s=0.2", "trial.control_rate_hz=200",
                      "apparatus.condition=moving")
    whole = runner.run(cfg, ntrial=3, seed=2, plant=plant, chunk_size=2, threads=1)
    part = runner.run(cfg, ntrial=3, seed=2, plant=plant, chunk_size=2, threads=1,
                      signals=signals)
    computed = runner.held(cfg, signals)  # those asked for and what they are made of
    for name in set(signals) | (computed & set(part.signals)):
        np.testing.assert_array_equal(part.arrays()[name], whole.arrays()[name], err_msg=name)
    for name, arr in part.signals.items():
        assert name in computed or np.isnan(arr).all(), name
    assert set(part.extra) == set(signals) - set(part.signals)


def test_a_signal_the_plant_does_not_return_is_refused():
    with pytest.raises(ValueError, match=r"signals: must be among force, .*got \['qpos'\]"):
        runner.run(CFG, signals=("force", "qpos"))
