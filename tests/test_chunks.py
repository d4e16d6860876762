"""Chunks: a trial's numbers do not depend on the chunking; `iter_chunks` yields owned chunks."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_config

from ipms_mj import runner
from ipms_mj.config import ConfigError
from ipms_mj.runner import Plant

_CASES = {  # short trials; 9 of them make chunks of 1, 7 (7 + 2) and 256 (all)
    Plant.IDEAL: ("trial.duration_s=0.5", "trial.control_rate_hz=500"),
    Plant.APPARATUS: ("trial.duration_s=0.2", "apparatus.condition=moving"),
}
NTRIAL = 9


@pytest.mark.parametrize("plant", list(_CASES))
def test_every_array_is_bit_identical_for_chunks_of_1_7_and_256(plant):
    cfg = make_config(*_CASES[plant])
    runs = {size: runner.run(cfg, ntrial=NTRIAL, seed=3, plant=plant, chunk_size=size)
            for size in (1, 7, 256)}
    reference = runs[256].arrays()
    for size in (1, 7):
        arrays = runs[size].arrays()
        assert arrays.keys() == reference.keys()
        for name, arr in arrays.items():
            np.testing.assert_array_equal(arr, reference[name], err_msg=f"{name}, chunk {size}")
        assert runs[size].failures == runs[256].failures


@pytest.mark.parametrize("plant", list(_CASES))
def test_iter_chunks_yields_self_contained_chunks_that_join_into_run(plant):
    cfg = make_config(*_CASES[plant])
    steps = []
    chunks = list(runner.iter_chunks(cfg, ntrial=NTRIAL, seed=3, plant=plant, first_trial=2,
                                     chunk_size=4, progress=steps.append))
    assert [c.trial_index.tolist() for c in chunks] == [[2, 3, 4, 5], [6, 7, 8, 9], [10]]
    assert sum(steps) == NTRIAL * cfg.trial.nstep
    whole = runner.run(cfg, ntrial=NTRIAL, seed=3, plant=plant, first_trial=2, chunk_size=4)
    for name, arr in whole.arrays().items():
        parts = [c.arrays()[name] for c in chunks]
        joined = np.concatenate(parts) if arr.shape[:1] == (NTRIAL,) else parts[0]
        np.testing.assert_array_equal(joined, arr, err_msg=name)
    first, others = chunks[0].arrays(), [c.arrays() for c in chunks[1:]]
    for name, arr in first.items():  # no chunk's array is a view into another's memory
        assert not any(np.shares_memory(arr, other[name]) for other in others), name


def test_iter_chunks_checks_its_arguments_and_the_config_before_it_returns():
    with pytest.raises(ValueError, match="chunk_size: must be an integer >= 1, got 0"):
        runner.iter_chunks(make_config(), ntrial=2, chunk_size=0)
    with pytest.raises(ConfigError, match="apparatus.timestep_s: must divide"):
        runner.iter_chunks(make_config("apparatus.timestep_s=0.0003"), plant=Plant.APPARATUS)
