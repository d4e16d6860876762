"""trials' task variables: `task` (J y with the run's J) and `moment` (l^T y) in npz and zarr."""

from __future__ import annotations

import numpy as np
import pytest

from ipms_mj import cli, open_store, runner, store
from ipms_mj.runner import Plant
from tests.conftest import make_config

SHORT = ["trial.duration_s=0.5", "analysis.steady_s=[0.3,0.5]", "analysis.transient_s=[0.1,0.3]",
         "analysis.filter_hz=0"]


@pytest.mark.parametrize("jacobian", ["total", "force_moment"])
def test_task_and_moment_are_the_jacobian_rows_of_the_true_force(jacobian):
    cfg = make_config(*SHORT, f"task.jacobian='{jacobian}'")
    trials = runner.run(cfg, ntrial=3, seed=2)
    arms = np.array(cfg.apparatus.pad_positions_m)
    jac = cfg.task_jacobian()
    assert trials.task.shape == (3, cfg.trial.nstep, len(jac))
    # A sum of 4 products in another order: within a few ulps of 20 N.
    np.testing.assert_allclose(trials.task, np.einsum("kti,ri->ktr", trials.force, jac),
                               rtol=0, atol=1e-13)
    np.testing.assert_allclose(trials.moment, trials.force @ arms, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(trials.task[..., 0], trials.force[..., 0] + trials.force[..., 1]
                                  + trials.force[..., 2] + trials.force[..., 3])
    alone = runner.run(cfg, ntrial=1, seed=2, first_trial=1)
    np.testing.assert_array_equal(alone.task[0], trials.task[1])  # chunking changes nothing
    np.testing.assert_array_equal(alone.moment[0], trials.moment[1])


def test_the_store_names_the_task_axis_and_signals_selects_them(tmp_path):
    specs = store.plant_signals(make_config(*SHORT), Plant.IDEAL)
    assert specs["task"].dims == ("trial", "time", "task_variable") and specs["task"].tail == (1,)
    assert specs["moment"].dims == ("trial", "time") and specs["moment"].tail == ()
    assert cli.main(["batch", "--out", str(tmp_path), "--trials", "2", "--signals",
                     "moment,force", "--set", *SHORT]) == 0
    st = open_store(tmp_path)
    assert st.signals == ("force", "moment")
    want = runner.run(make_config(*SHORT), ntrial=2)
    np.testing.assert_array_equal(st.read("moment"), want.moment)


def test_the_memory_estimate_counts_the_new_arrays():
    specs = store.plant_signals(make_config(*SHORT), Plant.IDEAL)
    args = {"nstep": 1000, "nagent": 4, "ntrial": 10, "chunk_size": 10, "dtype": "float64",
            "summary_in_memory": False}
    with_them = store.estimate(specs, ("force",), **args)
    without = store.estimate({k: v for k, v in specs.items() if k not in ("task", "moment")},
                             ("force",), **args)
    # 1 task variable + 1 moment per sample, float64, for the 10 trials held.
    assert with_them.memory_bytes - without.memory_bytes == 10 * 1000 * 2 * 8
