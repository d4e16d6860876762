"""``ipms-mj analyze`` and ``batch``'s summary.json: the library's numbers, the schema, errors."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from ipms_mj import cli, runner
from ipms_mj import trials as trials_mod
from ipms_mj.analysis import SCHEMA_KEYS, format_report, summarize
from ipms_mj.cli.analyze import INPUT_KEY
from ipms_mj.runner import engine

# 3 s at 200 Hz: long enough for the 0-2 s step fit; windows that fit in it.
CONFIG = ["--set", "trial.duration_s=3", "trial.control_rate_hz=200",
          "analysis.steady_s=[2,3]", "analysis.transient_s=[0.5,2]"]
WINDOWS = ["--window-steady", "2", "3", "--window-transient", "0.5", "2"]
STEADY_S, TRANSIENT_S, STEP_S = (2.0, 3.0), (0.5, 2.0), (0.0, 2.0)

# Issue 3's schema: every key, nested, and nothing else below them.
SCHEMA = {
    "n_trials": None,
    "rmse": {"mean": None, "se": None, "per_trial": None},
    "pca": {"explained_variance_pct": None, "angle_deg": None,
            "trial_means": {"explained_variance_pct": None, "angle_deg": None}},
    "ucm": {mode: dict.fromkeys(("v_ucm", "v_ort", "v_tot", "dv", "dvz"))
            for mode in ("across_trials", "pooled", "trial_means")},
    "step_fit": {"zeta": {"mean": None, "sd": None}, "omega_n": {"mean": None, "sd": None}},
    "estimates": {"c_m": None, "transient_var_n2": None, "r": None},
}


@pytest.fixture(scope="module")
def batch_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("batch")
    assert cli.main(["batch", "--trials", "8", "--seed", "3", "--format", "npz", "--out", str(out),
                     *CONFIG]) == 0
    return out


@pytest.fixture(scope="module")
def batch(batch_dir):
    return trials_mod.load(batch_dir / "trials.npz")  # written with --format npz


def analyze(capsys, *argv) -> tuple[int, str, str]:
    code = cli.main(["analyze", *map(str, argv)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def read_analyze_json(path) -> dict:
    """analyze's --json without its "input" extra (the file read), checked for its keys."""
    summary = json.loads(path.read_text())
    assert set(summary.pop(INPUT_KEY)) == {"path", "signal", "step_time_s", "trial_labels",
                                           "time_column", "trial_column"}
    return summary


def analyze_json(capsys, tmp_path, *argv) -> dict:
    out = tmp_path / "summary.json"
    code, _, err = analyze(capsys, *argv, "--json", out)
    assert code == 0, err
    return read_analyze_json(out)


def library(trials, **kwargs) -> dict:
    """summarize on the arrays, with the CLI's defaults, as JSON reads it back."""
    summary = summarize(trials.t, trials.force, target_force_n=trials.target_force_n,
                        steady=STEADY_S, transient=TRANSIENT_S, step_window=STEP_S,
                        trial_ids=trials.trial_index, agent_names=trials.agent_names, **kwargs)
    return json.loads(json.dumps(summary))


def assert_schema(value, schema, where="summary"):
    assert isinstance(value, dict), where
    assert set(schema) <= set(value), f"{where}: lacks {set(schema) - set(value)}"
    for key, inner in schema.items():
        if inner is not None:
            assert set(value[key]) == set(inner), f"{where}.{key}"
            assert_schema(value[key], inner, f"{where}.{key}")


def test_analyze_gives_the_numbers_of_summarize_on_the_arrays(capsys, tmp_path, batch_dir, batch):
    code, out, err = analyze(capsys, batch_dir / "trials.npz", *WINDOWS, "--json",
                             tmp_path / "a.json")
    assert code == 0, err
    expected = library(batch, filter_hz=15.0, drop_outliers=False)
    assert read_analyze_json(tmp_path / "a.json") == expected
    assert format_report(expected) in out


def test_json_has_exactly_the_schema_keys(capsys, tmp_path, batch_dir):
    summary = analyze_json(capsys, tmp_path, batch_dir / "trials.npz", *WINDOWS)
    assert list(summary)[:len(SCHEMA_KEYS)] == list(SCHEMA) == list(SCHEMA_KEYS)
    assert_schema(summary, SCHEMA)
    assert set(summary) - set(SCHEMA) == {"settings", "trials", "details"}  # the extras


def test_batch_summary_equals_analyze_of_its_trials(capsys, tmp_path, batch_dir):
    written = json.loads((batch_dir / cli.SUMMARY_NAME).read_text())
    assert written.pop(cli.FAILED_KEY) == []
    assert written.pop("run_id") == json.loads((batch_dir / "run.json").read_text())["run_id"]
    assert_schema(written, SCHEMA)
    # Neither the config's analysis section nor analyze drops outliers by default.
    assert written == analyze_json(capsys, tmp_path, batch_dir / "trials.npz", *WINDOWS)


def test_csv_and_npz_of_the_same_data_give_the_same_json(capsys, tmp_path, batch):
    npz, csv = tmp_path / "forces.npz", tmp_path / "forces.csv"
    ids = batch.trial_index + 100
    np.savez(npz, t=batch.t, force=batch.force, agent_names=np.array(batch.agent_names),
             trial_index=ids)
    rows = [f"{k},{float(t)!r},{','.join(repr(float(f)) for f in batch.force[row, j])}"
            for j, t in enumerate(batch.t) for row, k in enumerate(ids)]  # trials interleaved
    csv.write_text("trial,time," + ",".join(batch.agent_names) + "\n" + "\n".join(rows) + "\n")
    from_npz = analyze_json(capsys, tmp_path, npz, *WINDOWS)
    from_csv = analyze_json(capsys, tmp_path, csv, *WINDOWS)
    assert from_csv == from_npz
    assert from_csv["trials"]["ids"] == ids.tolist()
    assert from_csv["settings"]["target_force_n"] == 5.0  # neither file says: the default


def test_filter_flags(capsys, tmp_path, batch_dir, batch):
    path = batch_dir / "trials.npz"
    assert analyze_json(capsys, tmp_path, path, *WINDOWS, "--no-filter") == library(
        batch, filter_hz=None)
    summary = analyze_json(capsys, tmp_path, path, *WINDOWS, "--filter-hz", "10")
    assert summary["settings"]["filter"]["cutoff_hz"] == 10.0
    with pytest.raises(SystemExit) as exc:
        cli.main(["analyze", str(path), "--filter-hz", "10", "--no-filter"])
    assert exc.value.code == cli.EXIT_BAD_INPUT
    assert "not allowed with argument" in capsys.readouterr().err


@pytest.mark.parametrize("suffix", [".csv", ".txt", ".npy"])
def test_jacobian_file(capsys, tmp_path, batch_dir, batch, suffix):
    jac = np.array([[1.0, 1.0, 1.0, 1.0], [-0.25, -0.25, 0.25, 0.25]])  # force and moment
    path = tmp_path / f"jac{suffix}"
    if suffix == ".npy":
        np.save(path, jac)
    else:
        np.savetxt(path, jac, delimiter="," if suffix == ".csv" else " ", header="rows: tasks")
    summary = analyze_json(capsys, tmp_path, batch_dir / "trials.npz", *WINDOWS,
                           "--jacobian", path)
    assert summary == library(batch, jacobian=jac)
    assert summary["details"]["ucm"]["n_ort"] == 2


def test_drop_outliers_reports_which_trials_and_why(capsys, tmp_path, batch):
    force = batch.force.copy()
    force[2, :, 1] *= 0.05  # trial 2's a_middle presses far below 1 N
    path = tmp_path / "outlier.npz"
    np.savez(path, t=batch.t, force=force, agent_names=np.array(batch.agent_names))
    kept = analyze_json(capsys, tmp_path, path, *WINDOWS)
    assert kept["n_trials"] == 8 and kept["trials"]["outliers"]["trial_ids"] == [2]
    code, out, _ = analyze(capsys, path, *WINDOWS, "--drop-outliers", "--json",
                           tmp_path / "d.json")
    dropped = read_analyze_json(tmp_path / "d.json")
    assert code == 0 and dropped["n_trials"] == 7 and 2 not in dropped["trials"]["ids"]
    assert "outliers (some finger's mean force < 1 N): 1, dropped" in out
    assert "trial 2: mean force below 1 N for a_middle" in out


def _file(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


# Each case: (the arguments, given the batch directory and tmp_path; what the message names).
BAD_INPUTS = {
    "missing file": (lambda d, t: [t / "nope.npz"], "{t}/nope.npz: no such file"),
    "missing column": (lambda d, t: [_file(t, "a.csv", "trial,a,b\n0,1,2\n")],
                       "{t}/a.csv: missing column 'time'"),
    "NaN sample": (lambda d, t: [_file(t, "n.csv", "trial,time,a,b\n0,0,1,2\n0,0.1,nan,2\n"),
                                 "--fingers", "a,b"],
                   "{t}/n.csv: column 'a' must be finite, got nan at line 3"),
    "window outside": (lambda d, t: [d / "trials.npz"],
                       "--window-steady must lie within the data, [0, 3] s"),
    "reversed window": (lambda d, t: [d / "trials.npz", "--window-steady", "3", "2"],
                        "--window-steady must be (start, stop) with start < stop"),
    "filter above Nyquist": (lambda d, t: [d / "trials.npz", *WINDOWS, "--filter-hz", "120"],
                             "--filter-hz: filter cut-off must lie in (0, fs/2)"),
    "jacobian width": (lambda d, t: [d / "trials.npz", *WINDOWS,
                                     "--jacobian", _file(t, "j.csv", "1,1,1\n")],
                       "--jacobian {t}/j.csv: has 3 columns, but the data has 4 fingers"),
    "jacobian rank": (lambda d, t: [d / "trials.npz", *WINDOWS,
                                    "--jacobian", _file(t, "j.csv", "0,0,0,0\n")],
                      "--jacobian {t}/j.csv: jacobian must have rank in [1, 3]"),
    "jacobian file": (lambda d, t: [d / "trials.npz", "--jacobian", t / "j.csv"],
                      "--jacobian {t}/j.csv: no such file"),
    "json directory": (lambda d, t: [d / "trials.npz", "--json", t / "no" / "s.json"],
                       "--json {t}/no/s.json: directory {t}/no does not exist"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_exits_2_with_one_line_naming_it(capsys, tmp_path, batch_dir, case):
    make_args, message = BAD_INPUTS[case]
    # A later --json (the "json directory" case) overrides this one.
    code, out, err = analyze(capsys, "--json", tmp_path / "out.json",
                             *make_args(batch_dir, tmp_path))
    assert code == cli.EXIT_BAD_INPUT
    assert err.startswith("ipms-mj analyze: error: ") and len(err.strip().splitlines()) == 1
    assert message.format(t=tmp_path) in err
    assert out == "" and not (tmp_path / "out.json").exists()


def test_batch_summary_leaves_out_failed_trials_and_reports_outliers(
        capsys, tmp_path, monkeypatch):
    def chunks_with_a_failure(*args, **kwargs):  # trial 1 diverges, trial 2 is an outlier
        for trials in runner.iter_chunks(*args, **kwargs):  # one chunk of trials 0..5
            force = trials.force.copy()
            force[1, 300:] = np.nan
            force[2, :, 3] *= 0.05
            yield dataclasses.replace(
                trials, signals={**trials.signals, "force": force},
                failed=np.arange(trials.ntrial) == 1, failures={1: "trial 1: diverged (test)"})

    monkeypatch.setattr(engine, "iter_chunks", chunks_with_a_failure)
    out = tmp_path / "b"
    code = cli.main(["batch", "--trials", "6", "--out", str(out), *CONFIG,
                     "--set", "analysis.drop_outliers=true"])
    assert code == cli.EXIT_TRIALS_FAILED
    printed = capsys.readouterr().out
    summary = json.loads((out / cli.SUMMARY_NAME).read_text())
    assert summary[cli.FAILED_KEY] == [1]
    assert summary["trials"]["n_in"] == 5 and summary["n_trials"] == 4
    assert summary["trials"]["outliers"]["trial_ids"] == [2]
    assert "left out 1 failed trial(s): [1]" in printed
    assert "outlier, dropped: trial 2: mean force below 1 N for b_middle" in printed


def test_batch_windows_that_do_not_fit_fail_before_simulating(capsys, tmp_path):
    out = tmp_path / "never"
    code = cli.main(["batch", "--trials", "2", "--out", str(out),
                     "--set", "trial.duration_s=10", "trial.control_rate_hz=200"])
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "analysis.steady_s must lie within the data, [0, 10] s, got [16, 23] s" in err
    assert "--set analysis.steady_s=[START,END]" in err
    assert not out.exists()
    code = cli.main(["batch", "--trials", "2", "--out", str(out), *CONFIG,
                     "analysis.transient_s=[0.5,4]"])
    assert code == cli.EXIT_BAD_INPUT and "analysis.transient_s" in capsys.readouterr().err


def test_a_batch_of_one_trial_has_a_summary_without_across_trial_statistics(tmp_path):
    out = tmp_path / "one"
    assert cli.main(["batch", "--trials", "1", "--out", str(out), *CONFIG]) == 0
    summary = json.loads((out / cli.SUMMARY_NAME).read_text())
    assert summary["n_trials"] == 1 and summary["ucm"]["across_trials"]["dv"] is None
    assert summary["ucm"]["pooled"]["dv"] is not None
