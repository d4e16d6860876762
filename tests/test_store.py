"""trials.zarr: round trip, --signals, --dtype, interrupted + --resume, full disk, budget."""

from __future__ import annotations

import errno
import json

import numpy as np
import pytest

from ipms_mj import cli, load_trials, open_store, runner, store
from ipms_mj.runner import Plant, engine
from ipms_mj.store import budget
from ipms_mj.store.zarrstore import TrialStore
from tests.conftest import make_config

# 0.5 s trials: the analysis windows must lie within them.
SHORT = ["trial.duration_s=0.5", "analysis.steady_s=[0.3,0.5]", "analysis.transient_s=[0.1,0.3]",
         "analysis.filter_hz=0"]
ARGS = ["--set", *SHORT]
CFG = make_config(*SHORT)


def assert_same_trials(got, want):
    """Every array and every failure message equal, bit for bit."""
    a, b = got.arrays(), want.arrays()
    assert set(a) == set(b)
    for name, value in b.items():
        np.testing.assert_array_equal(a[name], value, err_msg=name)
        assert a[name].dtype == value.dtype, name
    assert got.failures == want.failures


def batch(tmp_path, *argv):
    return cli.main(["batch", "--out", str(tmp_path), *argv, *ARGS])


def test_round_trip_is_bit_identical_and_xarray_reads_the_dims(tmp_path):
    specs = store.plant_signals(CFG, Plant.IDEAL)
    st = TrialStore.create(tmp_path / "t.zarr", config=CFG, seed=4, plant=Plant.IDEAL, ntrial=9,
                           chunk_size=4, specs=specs, signals=tuple(specs), dtype="float64")
    engine.run_to_store(st, engine.RunSpec(CFG, 4, Plant.IDEAL))
    assert_same_trials(load_trials(tmp_path / "t.zarr"), runner.run(CFG, ntrial=9, seed=4))
    xr = pytest.importorskip("xarray")
    ds = xr.open_zarr(tmp_path / "t.zarr", consolidated=False)
    assert ds["force"].dims == ("trial", "time", "finger")
    assert ds["force"].shape == (9, CFG.trial.nstep, 4)
    assert ds["force"].encoding["chunks"] == (4, CFG.trial.nstep, 4)
    assert ds["done"].dims == ("chunk",) and bool(ds["done"].all())
    np.testing.assert_array_equal(ds["force"].values, load_trials(tmp_path / "t.zarr").force)


def test_signals_and_dtype_choose_what_is_stored(tmp_path, capsys):
    assert batch(tmp_path, "--trials", "5", "--chunk", "2", "--signals", "measured,force",
                 "--dtype", "float32") == 0
    st = open_store(tmp_path)
    assert st.signals == ("force", "measured")  # the plant's order
    assert {"force", "measured"} <= set(st.group.array_keys())
    assert not {"rate", "u", "estimate"} & set(st.group.array_keys())
    want = runner.run(CFG, ntrial=5)
    assert st.group["force"].dtype == np.float32
    np.testing.assert_array_equal(st.read("measured"), want.measured.astype(np.float32))
    chunks = list(st.iter_chunks("force"))
    assert [ids.tolist() for ids, _ in chunks] == [[0, 1], [2, 3], [4]]
    np.testing.assert_array_equal(np.concatenate([f for _, f in chunks]),
                                  want.force.astype(np.float32).astype(np.float64))
    with pytest.raises(ValueError, match="stores force,measured, not rate"):
        load_trials(tmp_path)
    capsys.readouterr()
    assert cli.main(["analyze", str(tmp_path), "--window-steady", "0.3", "0.5",
                     "--window-transient", "0.1", "0.3"]) == 0  # analyze reads trials.zarr
    assert "trials analysed: 5 of 5" in capsys.readouterr().out


@pytest.mark.parametrize(("argv", "message"), [
    (["--signals", "force,nope"], "--signals: must be a comma-separated subset of force,rate"),
    (["--signals", "measured"], "--signals: must include force"),
    (["--format", "npz", "--dtype", "float32"], "--dtype: only with --format zarr"),
    (["--format", "npz", "--resume"], "--resume: only with --format zarr"),
    (["--resume"], "--resume: "),  # nothing to resume
    (["--trials", "10000000"], "--trials 10000000: needs "),  # disk or memory
    (["--scheduler", "nonsense"], "--scheduler nonsense: cannot connect"),
    (["--format", "npz", "--trials", "200000", "--set", "trial.duration_s=23",
      "analysis.steady_s=[16,23]"], "of memory"),
])
def test_bad_batch_arguments_fail_in_one_line_before_running(tmp_path, capsys, argv, message):
    assert cli.main(["batch", "--out", str(tmp_path / "o"), *ARGS, *argv]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o" / "trials.zarr").exists()


def test_a_run_that_does_not_fit_the_disk_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(budget.shutil, "disk_usage", lambda _: type("U", (), {"free": 10**6}))
    assert batch(tmp_path, "--trials", "50") == cli.EXIT_BAD_INPUT  # 50 x 501 x 32 x 8 B > 1 MB
    assert "of disk" in capsys.readouterr().err


def _stop_after(monkeypatch, nchunk, error):
    """Make the store's writer raise `error` once `nchunk` chunks are written."""
    real, written = TrialStore.write_chunk, []

    def write(self, index, trials):
        if len(written) == nchunk:
            raise error
        real(self, index, trials)
        written.append(index)

    monkeypatch.setattr(TrialStore, "write_chunk", write)
    return written


def _counting_run(monkeypatch):
    calls = []

    def counted(*args, **kwargs):
        calls.append(kwargs["first_trial"])
        return runner.iter_chunks(*args, **kwargs)

    monkeypatch.setattr(engine, "iter_chunks", counted)
    return calls


def test_interrupted_batch_resumes_with_only_the_missing_chunks(tmp_path, capsys, monkeypatch):
    _stop_after(monkeypatch, 2, KeyboardInterrupt())
    assert batch(tmp_path, "--trials", "10", "--chunk", "3", "--seed", "5") == cli.EXIT_INTERRUPTED
    assert open_store(tmp_path).done().tolist() == [True, True, False, False]
    monkeypatch.undo()
    assert batch(tmp_path, "--trials", "10", "--chunk", "4", "--seed", "5",
                 "--resume") == cli.EXIT_BAD_INPUT
    assert "chunk_size is 3 there, 4 here" in capsys.readouterr().err
    calls = _counting_run(monkeypatch)
    assert batch(tmp_path, "--trials", "10", "--chunk", "3", "--seed", "5", "--resume") == 0
    assert calls == [6, 9]
    assert_same_trials(load_trials(tmp_path), runner.run(CFG, ntrial=10, seed=5))
    assert json.loads((tmp_path / "summary.json").read_text())["n_trials"] == 10


def test_a_full_disk_stops_in_one_line_and_keeps_the_finished_chunks(tmp_path, capsys,
                                                                     monkeypatch):
    _stop_after(monkeypatch, 2, OSError(errno.ENOSPC, "No space left on device"))
    assert batch(tmp_path, "--trials", "7", "--chunk", "2") == cli.EXIT_RUN_STOPPED
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "disk full" in err[0] and "2 of 4 chunks are written" in err[0]
    assert open_store(tmp_path).done().tolist() == [True, True, False, False]
    monkeypatch.undo()
    assert batch(tmp_path, "--trials", "7", "--chunk", "2", "--resume") == 0
    assert_same_trials(load_trials(tmp_path), runner.run(CFG, ntrial=7))


def test_format_npz_writes_the_same_trials_npz(tmp_path):
    assert batch(tmp_path, "--trials", "3", "--format", "npz", "--chunk", "2") == 0
    assert not (tmp_path / "trials.zarr").exists()
    assert_same_trials(load_trials(tmp_path / "trials.npz"), runner.run(CFG, ntrial=3))


def test_estimate_counts_the_chunk_not_the_run():
    specs = store.plant_signals(CFG, Plant.IDEAL)
    kw = {"nstep": 1000, "nagent": 4, "chunk_size": 10, "dtype": "float64",
          "summary_in_memory": False}
    small, large = (store.estimate(specs, tuple(specs), ntrial=n, **kw) for n in (100, 10**6))
    assert small.memory_bytes == large.memory_bytes
    assert large.disk_bytes == 10**4 * small.disk_bytes
    f32 = store.estimate(specs, ("force",), ntrial=100, **{**kw, "dtype": "float32"})
    assert f32.disk_bytes == 100 * 1000 * 4 * 4


def test_chunk_iterators_mark_or_leave_out_the_failed_trials(tmp_path):
    cfg = make_config("trial.control_rate_hz=10", "consensus.eta=1000",
                      "analysis.filter_hz=0")  # every trial diverges (as in test_cli)
    specs = store.plant_signals(cfg, Plant.IDEAL)
    st = TrialStore.create(tmp_path / "f.zarr", config=cfg, seed=0, plant=Plant.IDEAL,
                           ntrial=3, chunk_size=2, specs=specs, signals=("force",),
                           dtype="float64")
    engine.run_to_store(st, engine.RunSpec(cfg, 0, Plant.IDEAL))
    marked = list(st.iter_marked())
    assert [ids.tolist() for ids, _, _ in marked] == [[0, 1], [2]]
    assert all(failed.all() for _, _, failed in marked)
    assert [len(ids) for ids, _ in st.iter_chunks()] == [0, 0]
    assert set(st.failures()) == {0, 1, 2}
    assert "state became NaN or inf" in st.failures()[2]


def test_analyze_streams_a_store_to_the_numbers_of_its_npz_and_of_summary_json(tmp_path, capsys):
    # The same 7 trials in chunks of 3 (trials.zarr) and as one trials.npz; analyze streams
    # the store chunk by chunk and must give the npz's numbers, and batch's own summary.json.
    assert batch(tmp_path / "z", "--trials", "7", "--chunk", "3", "--seed", "2") == 0
    assert batch(tmp_path / "n", "--trials", "7", "--format", "npz", "--seed", "2") == 0
    windows = ["--window-steady", "0.3", "0.5", "--window-transient", "0.1", "0.3",
               "--fingers", "b_middle,a_index,a_middle"]  # a subset, reordered
    got = {}
    for name, path in (("z", tmp_path / "z"), ("n", tmp_path / "n" / "trials.npz")):
        assert cli.main(["analyze", str(path), *windows, "--json",
                         str(tmp_path / f"{name}.json")]) == 0
        got[name] = json.loads((tmp_path / f"{name}.json").read_text())
        got[name].pop("input")
    assert got["z"] == got["n"]  # trial by trial sums: the chunking changes no bit
    capsys.readouterr()
    assert cli.main(["analyze", str(tmp_path / "z"), "--window-steady", "0.3", "0.5",
                     "--window-transient", "0.1", "0.3", "--no-filter", "--json",
                     str(tmp_path / "all.json")]) == 0  # the batch's analysis settings
    summary = json.loads((tmp_path / "z" / "summary.json").read_text())
    mine = json.loads((tmp_path / "all.json").read_text())
    assert mine["ucm"] == summary["ucm"] and mine["pca"] == summary["pca"]
