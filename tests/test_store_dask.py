"""Chunks on a 2-worker local Dask cluster: bit-identical to in-process; a killed worker loses
nothing; the CLI's --scheduler; compare with a client."""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest

from ipms_mj import cli, load_trials, runner, store
from ipms_mj import compare as compare_mod
from ipms_mj.runner import Plant, engine
from ipms_mj.store.zarrstore import TrialStore
from tests.test_store import ARGS, CFG, assert_same_trials

distributed = pytest.importorskip("distributed")

NTRIAL = 9  # chunk 7: one full chunk and a partial one; chunk 256: one partial chunk


@pytest.fixture(scope="module")
def client():
    """One cluster for the module: starting one costs seconds on this machine."""
    with engine.dask_client(workers=2) as dask_client:
        dask_client.wait_for_workers(2)
        yield dask_client


@pytest.fixture(scope="module")
def references():
    """Each plant's trials from one in-process run of all of them (chunk 256)."""
    return {plant: runner.run(CFG, ntrial=NTRIAL, seed=11, plant=plant, threads=1)
            for plant in Plant}


def _store(path, plant, chunk):
    specs = store.plant_signals(CFG, plant)
    return TrialStore.create(path, config=CFG, seed=11, plant=plant, ntrial=NTRIAL,
                             chunk_size=chunk, specs=specs, signals=tuple(specs),
                             dtype="float64")


@pytest.mark.parametrize("plant", list(Plant))
@pytest.mark.parametrize("chunk", [1, 7, 256])
def test_in_process_and_two_workers_store_the_same_trials(tmp_path, client, references,
                                                           plant, chunk):
    spec = engine.RunSpec(CFG, 11, plant, threads=1)
    for where, dask_client in (("here", None), ("dask", client)):
        st = _store(tmp_path / f"{where}.zarr", plant, chunk)
        engine.run_to_store(st, spec, client=dask_client)
        assert_same_trials(load_trials(st.path), references[plant])


def test_gathered_chunks_on_dask_equal_the_in_process_run(client, references):
    got = engine.run_trials(CFG, ntrial=NTRIAL, seed=11, plant=Plant.APPARATUS, chunk_size=4,
                            threads=1, client=client)
    assert_same_trials(got, references[Plant.APPARATUS])


def test_cli_batch_on_a_scheduler_equals_in_process(tmp_path, client):
    address = client.scheduler.address
    for name, where in (("here", []), ("dask", ["--scheduler", address])):
        assert cli.main(["batch", "--trials", "5", "--chunk", "2", "--out",
                         str(tmp_path / name), *where, *ARGS]) == 0
    assert_same_trials(load_trials(tmp_path / "dask"), load_trials(tmp_path / "here"))
    summaries = [json.loads((tmp_path / name / "summary.json").read_text())
                 for name in ("dask", "here")]
    assert all(summary.pop("run_id") for summary in summaries)  # each run has its own id
    assert summaries[0] == summaries[1]


def test_compare_with_a_client_gives_the_same_numbers(client):
    here = compare_mod.compare(CFG, ntrial=2, seed=1, threads=1)
    there = compare_mod.compare(CFG, ntrial=2, seed=1, threads=1, client=client)
    assert here.to_json() == there.to_json()


def test_a_worker_killed_mid_run_loses_and_duplicates_nothing(tmp_path, client, references):
    """Runs last: the nanny restarts the killed worker, but that takes seconds."""
    pids = client.run(os.getpid)  # worker address -> pid
    killed = []

    def kill_one_worker(_steps):  # after the first chunk: the other worker is mid-chunk
        if not killed:
            victim = sorted(pids.values())[0]
            os.kill(victim, signal.SIGKILL)
            killed.append(victim)

    st = _store(tmp_path / "k.zarr", Plant.APPARATUS, 1)
    engine.run_to_store(st, engine.RunSpec(CFG, 11, Plant.APPARATUS, threads=1), client=client,
                        progress=kill_one_worker)
    assert killed and killed[0] not in client.run(os.getpid).values()  # it really died
    assert st.done().all()
    assert_same_trials(load_trials(st.path), references[Plant.APPARATUS])
    np.testing.assert_array_equal(st.read("trial_index"), np.arange(NTRIAL))
