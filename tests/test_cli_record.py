"""Recordings from the command line: defaults, which trials, failing fast, lazy rerun import."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import rerun.chunk as rc
from numpy.testing import assert_array_equal

from ipms_mj import cli, load_trials
from ipms_mj import trials as trials_mod
from ipms_mj.record import TrialPaths

SHORT = ["--set", "trial.duration_s=1", "trial.control_rate_hz=200",
         "analysis.steady_s=[0.5,1]", "analysis.transient_s=[0.2,0.5]"]


def entity_paths(path) -> set[str]:
    """Every entity path in a recording."""
    return {chunk.to_record_batch().schema.metadata[b"rerun:entity_path"].decode().lstrip("/")
            for chunk in rc.RrdReader(path).store().stream()}


def scalar_series(path, entity: str) -> np.ndarray:
    """The values of one Scalars entity, in time order."""
    rows = []
    for chunk in rc.RrdReader(path).store().stream():
        batch = chunk.to_record_batch()
        if (batch.schema.metadata[b"rerun:entity_path"].decode().lstrip("/") == entity
                and "sim_time" in batch.schema.names):
            rows += zip(batch.column("sim_time").cast("int64").to_pylist(),
                        (v[0] for v in batch.column("Scalars:scalars").to_pylist()), strict=True)
    return np.array([value for _, value in sorted(rows)])


def trial_roots(path) -> set[str]:
    return {p.split("/")[0] for p in entity_paths(path) if p.startswith("trial_")}


def test_simulate_records_by_default(tmp_path, capsys):
    out = tmp_path / "sim"
    assert cli.main(["simulate", "--plant", "ideal", "--out", str(out), *SHORT]) == 0
    rrd = out / cli.RECORDING_NAME
    assert f"recording of trial(s) [0] -> {rrd}" in capsys.readouterr().out
    trials = trials_mod.load(out / "trials.npz")
    paths = TrialPaths.of("", 0, trials.agent_names)
    entities = entity_paths(rrd)
    assert set(paths.series(beam_angle=False)) <= entities
    assert not any(e.startswith(f"{paths.root}/apparatus") for e in entities)  # ideal: no 3D
    assert_array_equal(scalar_series(rrd, paths.finger_force("b_index", "true")),
                       trials.force[0, :, 2])


def test_simulate_rrd_path_and_no_rrd(tmp_path):
    assert cli.main(["simulate", "--out", str(tmp_path / "a"), "--rrd", str(tmp_path / "x.rrd"),
                     *SHORT]) == 0
    assert (tmp_path / "x.rrd").is_file() and not (tmp_path / "a" / cli.RECORDING_NAME).exists()
    assert cli.main(["simulate", "--out", str(tmp_path / "b"), "--no-rrd", *SHORT]) == 0
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == ["run.json", "summary.json",
                                                                  "trials.npz"]
    with pytest.raises(SystemExit):
        cli.main(["simulate", "--rrd", str(tmp_path / "y.rrd"), "--no-rrd"])


@pytest.mark.parametrize("command", [["simulate"], ["batch", "--trials", "2"], ["compare"]])
def test_unwritable_rrd_fails_before_the_run_and_leaves_nothing_behind(tmp_path, capsys,
                                                                       command):
    (tmp_path / "file").write_text("not a directory")
    out, rrd = tmp_path / "runs" / "out", tmp_path / "file" / "r.rrd"
    code = cli.main([*command, "--out", str(out), "--rrd", str(rrd), *SHORT])
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert err.startswith(f"ipms-mj {command[0]}: error: --rrd: cannot write a recording to {rrd}")
    assert sorted(tmp_path.iterdir()) == [tmp_path / "file"]  # no --out, no runs/ left


def test_batch_creates_the_rrd_directory_as_docs_recording_shows(tmp_path, capsys):
    rrd = tmp_path / "runs" / "b" / "first.rrd"  # neither runs/ nor runs/b exists
    assert cli.main(["batch", "--trials", "2", "--out", str(tmp_path / "runs" / "batch"),
                     "--rrd", str(rrd), *SHORT]) == 0
    assert trial_roots(rrd) == {"trial_0"}


@pytest.mark.parametrize("command", ["simulate", "batch"])
def test_an_rrd_naming_a_directory_is_refused_before_any_work(tmp_path, capsys, command):
    (tmp_path / "old").mkdir()
    for rrd in (f"{tmp_path}/new/", str(tmp_path / "old")):  # was: a file named new, or old's
        with pytest.raises(SystemExit) as exit_info:
            cli.main([command, "--out", str(tmp_path / "run"), "--rrd", rrd, *SHORT])
        assert exit_info.value.code == cli.EXIT_BAD_INPUT
        assert (f"error: argument --rrd: must name a file, got the directory {rrd!r}"
                in capsys.readouterr().err)
    assert sorted(tmp_path.iterdir()) == [tmp_path / "old"]


def test_a_refused_batch_removes_the_directories_it_created(tmp_path, capsys):
    (tmp_path / "kept").mkdir()  # there before: stays, although empty
    code = cli.main(["batch", "--trials", "2", "--out", str(tmp_path / "kept" / "batch"),
                     "--rrd", str(tmp_path / "kept" / "new" / "r.rrd"), "--signals", "nope",
                     *SHORT])
    assert code == cli.EXIT_BAD_INPUT  # refused after --out and --rrd's directory were made
    assert "--signals: must be a comma-separated subset" in capsys.readouterr().err
    assert sorted(tmp_path.rglob("*")) == [tmp_path / "kept"]


def test_batch_records_the_given_trials(tmp_path, capsys):
    out = tmp_path / "b"
    rrd = out / "some.rrd"  # in the output directory, which the batch creates
    assert cli.main(["batch", "--trials", "4", "--out", str(out), "--rrd", str(rrd),
                     "--rrd-trials", "3", "1", *SHORT]) == 0
    assert f"recording of trial(s) [3, 1] -> {rrd}" in capsys.readouterr().out
    assert trial_roots(rrd) == {"trial_1", "trial_3"}
    trials = load_trials(out)  # trials.zarr
    paths = TrialPaths.of("", 3, trials.agent_names)
    assert_array_equal(scalar_series(rrd, paths.finger_force("a_middle", "measured")),
                       trials.measured[3, :, 1])
    assert cli.main(["batch", "--trials", "2", "--out", str(out), "--overwrite", "--rrd",
                     str(rrd), *SHORT]) == 0
    assert trial_roots(rrd) == {"trial_0"}  # by default the first


@pytest.mark.parametrize(("args", "message"), [
    (["--rrd-trials", "1"], "--rrd-trials: give --rrd PATH too"),
    (["--rrd", "{t}/r.rrd", "--rrd-trials", "0", "3"], "--rrd-trials: [3] are not trials"),
    (["--rrd", "{t}/r.rrd", "--rrd-trials", "1", "1"], "--rrd-trials: each trial at most once"),
])
def test_bad_rrd_trials_fail_before_the_run(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    argv = ["batch", "--trials", "3", "--out", str(out), *SHORT,
            *(a.format(t=tmp_path) for a in args)]
    assert cli.main(argv) == cli.EXIT_BAD_INPUT
    assert message in capsys.readouterr().err
    assert not (out / "trials.npz").exists()


def test_a_batch_without_rrd_never_imports_rerun(tmp_path):
    code = (f"import sys; from ipms_mj import cli; "
            f"assert cli.main(['batch', '--trials', '2', '--out', {str(tmp_path)!r}, "
            f"*{SHORT!r}]) == 0; "
            "assert 'rerun' not in sys.modules and 'ipms_mj.record' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=120)


def test_apparatus_runs_are_recorded_in_3d(tmp_path):
    out = tmp_path / "app"
    assert cli.main(["simulate", "--plant", "apparatus", "--out", str(out), *SHORT]) == 0
    trials = trials_mod.load(out / "trials.npz")
    paths = TrialPaths.of("", 0, trials.agent_names)
    entities = entity_paths(out / cli.RECORDING_NAME)
    assert set(paths.series(beam_angle=True)) <= entities
    assert {paths.pad_force(name) for name in trials.agent_names} <= entities
    assert f"{paths.apparatus}/bodies/beam" in entities
    assert_array_equal(scalar_series(out / cli.RECORDING_NAME, paths.beam_angle),
                       trials.beam_angle[0])
