"""Lab data via the CLI: analyze's data flags, export (round trip), plot, reading a recording."""

from __future__ import annotations

import dataclasses
import json
import re
import struct
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
import scipy.io
from conftest import LAB_FINGERS, write_lab_csv

from ipms_mj import cli
from ipms_mj import trials as trials_mod
from ipms_mj.analysis import summarize
from ipms_mj.cli.analyze import INPUT_KEY

# 3 s at 200 Hz: long enough for the 0-2 s step fit; windows that fit in it.
CONFIG = ["--set", "trial.duration_s=3", "trial.control_rate_hz=200",
          "analysis.steady_s=[2,3]", "analysis.transient_s=[0.5,2]"]
WINDOWS = ["--window-steady", "2", "3", "--window-transient", "0.5", "2"]
LIBRARY_WINDOWS = {"steady": (2.0, 3.0), "transient": (0.5, 2.0), "step_window": (0.0, 2.0)}
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def batch_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("batch")
    assert cli.main(["batch", "--trials", "6", "--seed", "5", "--format", "npz", "--out",
                     str(out), *CONFIG]) == 0  # trials.npz: the file these tests analyse
    return out


@pytest.fixture(scope="module")
def batch(batch_dir):
    return trials_mod.load(batch_dir / "trials.npz")


def run(capsys, *argv) -> tuple[int, str, str]:
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def analyze_json(capsys, tmp_path, *argv) -> tuple[dict, dict]:
    """analyze's --json: the summary and, apart, its "input" extra."""
    out = tmp_path / "summary.json"
    code, _, err = run(capsys, "analyze", *argv, *WINDOWS, "--json", out)
    assert code == 0, err
    summary = json.loads(out.read_text())
    return summary, summary.pop(INPUT_KEY)


def library(t, force, names, ids, **kwargs) -> dict:
    """summarize with the CLI's defaults, as JSON reads it back."""
    kwargs.setdefault("target_force_n", 5.0)
    summary = summarize(t, force, trial_ids=ids, agent_names=names, **LIBRARY_WINDOWS,
                        **kwargs)
    return json.loads(json.dumps(summary))


FLAGS = {  # analyze's flags and what summarize gets for them
    "--target": (["--target", "4.5"], lambda b: {"target_force_n": 4.5}),
    "--team-output": (["--team-output", "sum"], lambda b: {"team_output": "sum"}),
    "--signal": (["--signal", "measured"], lambda b: {"force": b.measured}),
    "--fingers": (["--fingers", "b_middle,a_index,b_index"],
                  lambda b: {"force": b.force[:, :, [3, 0, 2]],
                             "names": ("b_middle", "a_index", "b_index")}),
}


@pytest.mark.parametrize("flag", list(FLAGS))
def test_data_flags_give_the_numbers_of_summarize(capsys, tmp_path, batch_dir, batch, flag):
    argv, change = FLAGS[flag]
    summary, read = analyze_json(capsys, tmp_path, batch_dir / "trials.npz", *argv)
    args = {"force": batch.force, "names": batch.agent_names, **change(batch)}
    force, names = args.pop("force"), args.pop("names")
    assert summary == library(batch.t, force, names, batch.trial_index, **args)
    assert read["signal"] == ("measured" if flag == "--signal" else "force")


def _shifted_npz(path, batch, shift_s):
    np.savez(path, t=batch.t + shift_s, force=batch.force, trial_index=batch.trial_index,
             agent_names=np.array(batch.agent_names), target_force_n=batch.target_force_n)
    return path


def test_step_time_moves_the_step_to_zero(capsys, tmp_path, batch):
    path = _shifted_npz(tmp_path / "late.npz", batch, 2.0)  # the record runs 2-5 s
    code, _, err = run(capsys, "analyze", path, *WINDOWS)
    assert code == cli.EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1
    assert (f"error: {path} [force]: the record spans 2-5 s, so the step fit's window 0-2 s "
            "after the target's step (at t = 0) lies before it; give the step's time in the "
            "record with --step-time S") in err
    summary, read = analyze_json(capsys, tmp_path, path, "--step-time", "2")
    t = batch.t + 2.0 - 2.0  # what the CLI computes; the original to rounding
    np.testing.assert_allclose(t, batch.t, rtol=0, atol=1e-15)
    assert summary == library(t, batch.force, batch.agent_names, batch.trial_index)
    assert read["step_time_s"] == 2.0


def test_a_record_not_starting_at_zero_is_noted(capsys, tmp_path, batch):
    path = _shifted_npz(tmp_path / "late.npz", batch, 1.0)  # the record runs 1-4 s
    code, _, err = run(capsys, "analyze", path, *WINDOWS[:3], "--window-transient", "1", "2")
    assert code == 0 and ("ipms-mj analyze: note: the record starts at t = 1 s; the analyses "
                          "take the target's step at t = 0 s (the windows count from it): if "
                          "the step is elsewhere, give its time in the record with "
                          "--step-time S\n") in err, err
    code, _, err = run(capsys, "analyze", path, *WINDOWS, "--step-time", "1")
    assert code == 0 and "record starts" not in err, err


def test_a_three_finger_csv_is_told_what_each_command_can_do(capsys, tmp_path, batch):
    path = tmp_path / "three.csv"
    rows = [f"{k},{t!r},{','.join(repr(float(f)) for f in batch.force[k, j, :3])}"
            for k in range(batch.ntrial) for j, t in enumerate(batch.t.tolist())]
    path.write_text("\n".join(["trial,time,a,b,c", *rows]) + "\n")
    found = (f"{path}: 3 columns besides 'trial' and 'time': ['a', 'b', 'c'], but without "
             "--fingers a lab file must have 4 (the config's agents, agents.names); choose the "
             "finger columns, in order, with --fingers COL,COL,... ")
    for command, count in (("analyze", "(2 or more)"),
                           ("export", "(any number: export reads no config)")):
        code, _, err = run(capsys, command, path, *(WINDOWS if command == "analyze" else
                                                    ["--to", "mat"]))
        assert code == cli.EXIT_BAD_INPUT and f"{found}{count}" in err, err
    assert run(capsys, "analyze", path, *WINDOWS, "--fingers", "a,b,c")[0] == 0  # as it says


def test_export_keeps_text_labels_and_analyze_reads_them_back(capsys, tmp_path, batch):
    labels = [f"S1T{k + 1}" for k in range(batch.ntrial)]
    path = write_lab_csv(tmp_path / "text.csv", batch.t, batch.force, labels=labels)
    fingers = ["--fingers", ",".join(LAB_FINGERS)]
    code, _, err = run(capsys, "export", path, "--to", "mat", *fingers)
    assert code == 0 and (f"ipms-mj export: note: {path} has text trial labels: trial_index "
                          "is 0-5 in order of first appearance, the labels are in "
                          "trial_labels") in err, err
    mat = tmp_path / "text.mat"
    assert [str(c[0]) for c in scipy.io.loadmat(mat)["trial_labels"].ravel()] == labels
    csv_back = tmp_path / "back.csv"
    assert run(capsys, "export", path, "--to", "csv", *fingers, "--out", csv_back)[0] == 0
    assert csv_back.read_text().splitlines()[1].startswith("S1T1,0,")
    expected = library(batch.t, batch.force, LAB_FINGERS, list(range(batch.ntrial)))
    for back in (mat, csv_back):
        summary, read = analyze_json(capsys, tmp_path, back)
        assert read["trial_labels"] == labels and summary == expected, back
    big = write_lab_csv(tmp_path / "big.csv", batch.t, batch.force,
                        labels=[10**20 + k for k in range(batch.ntrial)])
    code, _, err = run(capsys, "export", big, "--to", "mat", *fingers)  # was: OverflowError
    assert code == cli.EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1
    assert "column 'trial' must hold integers within +-9007199254740992" in err


def test_text_labels_semicolons_and_extra_columns(capsys, tmp_path, batch_dir, batch):
    path = tmp_path / "lab.csv"
    lines = ["session;trial;time;" + ";".join(batch.agent_names)]
    for row in range(batch.ntrial):
        lines += [f"S1;S1T{row};{t!r};" + ";".join(repr(float(f)) for f in batch.force[row, j])
                  for j, t in enumerate(batch.t.tolist())]
    path.write_text("\n".join(lines) + "\n")
    fingers = ",".join(batch.agent_names)  # without: 'session' is not a number
    from_csv, read = analyze_json(capsys, tmp_path, path, "--fingers", fingers)
    code, _, err = run(capsys, "analyze", path, *WINDOWS, "--fingers", fingers)
    assert code == 0
    assert (f"note: {path} has text trial labels: trials 0-5 are S1T0, S1T1, S1T2, S1T3, "
            "S1T4, S1T5 (in order of first appearance") in err
    from_npz, _ = analyze_json(capsys, tmp_path, batch_dir / "trials.npz")
    assert from_csv == from_npz  # the batch's trial_index is 0..5, the labels' order
    assert read["trial_labels"] == [f"S1T{k}" for k in range(6)]


def test_a_lab_csv_with_a_display_column_is_refused_until_fingers_name_them(
        capsys, tmp_path, batch):
    path = write_lab_csv(tmp_path / "lab.csv", batch.t, batch.force)
    code, out, err = run(capsys, "analyze", path, *WINDOWS)  # was: display_N a fifth finger
    assert code == cli.EXIT_BAD_INPUT and out == "" and len(err.strip().splitlines()) == 1
    assert (f"error: {path}: 6 columns besides 'trial' and 'time_s': ['subject_pair', "
            "'A_index_N', 'A_middle_N', 'B_index_N', 'B_middle_N', 'display_N'], but without "
            "--fingers a lab file must have 4 (the config's agents, agents.names); choose the "
            "finger columns, in order, with --fingers COL,COL,... (2 or more)") in err
    fingers = ",".join(LAB_FINGERS)
    code, _, err = run(capsys, "analyze", path, *WINDOWS, "--fingers", f"{fingers},display_N")
    assert code == cli.EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1
    assert f"{path}: column 'display_N' is (nearly) a linear combination" in err
    code, _, err = run(capsys, "analyze", path, *WINDOWS, "--fingers", fingers)
    assert code == 0 and "ipms-mj analyze: note: reading time from column 'time_s'\n" in err
    summary, read = analyze_json(capsys, tmp_path, path, "--fingers", fingers)
    ids = [k + 1 for k in range(batch.ntrial)]  # the file's labels
    assert summary == library(batch.t, batch.force, LAB_FINGERS, ids)  # the planted answer
    assert (read["time_column"], read["trial_column"]) == ("time_s", "trial")


def test_time_and_trial_columns_named_by_flags(capsys, tmp_path, batch):
    path = write_lab_csv(tmp_path / "lab.csv", batch.t, batch.force, time="clock", trial="rep")
    fingers = ["--fingers", ",".join(LAB_FINGERS)]
    code, _, err = run(capsys, "analyze", path, *WINDOWS, *fingers)
    assert code == cli.EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1
    assert f"{path}: missing column 'trial' (or another spelling" in err
    assert "name it with --trial-column COL" in err
    flags = ["--time-column", "clock", "--trial-column", "rep"]
    code, _, err = run(capsys, "analyze", path, *WINDOWS, *fingers, *flags)
    assert code == 0 and "reading" not in err  # named, so nothing to say
    summary, read = analyze_json(capsys, tmp_path, path, *fingers, *flags)
    assert summary == library(batch.t, batch.force, LAB_FINGERS, [k + 1 for k in range(6)])
    assert (read["time_column"], read["trial_column"]) == ("clock", "rep")


# Each case: (analyze's arguments given the batch directory and tmp_path; the message).
BAD = {
    "step outside": (lambda d, t: [d / "trials.npz", "--step-time", "10"],
                     "--step-time 10: must lie within the record of {d}/trials.npz [force], "
                     "[0, 3) s"),
    "unknown finger": (lambda d, t: [d / "trials.npz", "--fingers", "a_index,thumb"],
                       "{d}/trials.npz: --fingers a_index,thumb: must be distinct names among "
                       "the file's fingers"),
    "unknown signal": (lambda d, t: [d / "trials.npz", "--signal", "speed"],
                       "{d}/trials.npz: missing arrays ['speed']"),
    "one finger": (lambda d, t: [d / "trials.npz", "--fingers", "a_index"],
                   "{d}/trials.npz [force]: the analyses need at least 2 fingers (a task and "
                   "its null space), got ['a_index']"),
    "v7.3 .mat": (lambda d, t: [_v73(t)], "{t}/v73.mat: a MATLAB v7.3 (HDF5) file"),
    "signal of a CSV": (lambda d, t: [_csv(t), "--signal", "measured"],
                        "{t}/x.csv: --signal 'measured': this CSV holds one signal"),
}


def _v73(tmp_path):
    """A file with the header of a MATLAB v7.3 file (version field 0x0200)."""
    path = tmp_path / "v73.mat"
    path.write_bytes(b"MATLAB 7.3 MAT-file".ljust(116) + b"\0" * 8 + b"\x00\x02IM" + b"\0" * 512)
    return path


def _csv(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("trial\ttime\ta\tb\n0\t0\t1\t2\n0\t0.5\t1\t2\n")
    return path


@pytest.mark.parametrize("case", list(BAD))
def test_bad_data_flags_exit_2_with_one_line(capsys, tmp_path, batch_dir, case):
    make_args, message = BAD[case]
    code, out, err = run(capsys, "analyze", *make_args(batch_dir, tmp_path), *WINDOWS)
    assert code == cli.EXIT_BAD_INPUT and out == ""
    assert err.startswith("ipms-mj analyze: error: ") and len(err.strip().splitlines()) == 1
    assert message.format(d=batch_dir, t=tmp_path) in err


@pytest.mark.parametrize(("argv", "message"), [
    (["--team-output", "median"], "argument --team-output: invalid choice: 'median'"),
    (["--target", "-1"], "argument --target: must be a finite number > 0, got '-1'"),
    (["--step-time", "nan"], "argument --step-time: must be a finite number, got 'nan'"),
    (["--fingers", "a,,b"], "argument --fingers: must be comma-separated names, got 'a,,b'"),
])
def test_bad_flag_values_exit_2_naming_the_flag(capsys, batch_dir, argv, message):
    with pytest.raises(SystemExit) as exit_info:  # argparse: its usage line, then the error
        cli.main(["analyze", str(batch_dir / "trials.npz"), *argv])
    assert exit_info.value.code == cli.EXIT_BAD_INPUT
    assert f"ipms-mj analyze: error: {message}" in capsys.readouterr().err


@pytest.mark.parametrize("fmt", ["csv", "mat"])
def test_export_then_analyze_gives_the_same_summary(capsys, tmp_path, batch_dir, fmt):
    out = tmp_path / f"run.{fmt}"
    code, stdout, err = run(capsys, "export", batch_dir, "--to", fmt, "--out", out)
    assert code == 0 and stdout == f"-> {out}\n", err
    # The CSV gives no target: the default, which the batch used too.
    assert analyze_json(capsys, tmp_path, out)[0] == analyze_json(
        capsys, tmp_path, batch_dir / "trials.npz")[0]


def test_export_and_plot_read_a_chunked_store_like_its_npz(capsys, tmp_path, batch_dir):
    store_dir = tmp_path / "zarr"
    assert cli.main(["batch", "--trials", "6", "--seed", "5", "--chunk", "4", "--out",
                     str(store_dir), *CONFIG]) == 0  # the same trials, into trials.zarr
    capsys.readouterr()
    csv = tmp_path / "from_store.csv"
    assert run(capsys, "export", store_dir, "--to", "csv", "--out", csv)[0] == 0
    assert analyze_json(capsys, tmp_path, csv)[0] == analyze_json(
        capsys, tmp_path, batch_dir / "trials.npz")[0]
    assert run(capsys, "plot", store_dir)[0] == 0 and (store_dir / "batch.png").is_file()


def test_export_signals(capsys, tmp_path, batch_dir, batch):
    csv = tmp_path / "two.csv"
    assert run(capsys, "export", batch_dir, "--to", "csv", "--out", csv, "--signals",
               "force,measured")[0] == 0
    assert csv.read_text().splitlines()[0] == "trial,time," + ",".join(
        f"{s}.{n}" for s in ("force", "measured") for n in batch.agent_names)
    assert (analyze_json(capsys, tmp_path, csv, "--signal", "measured")[0]
            == analyze_json(capsys, tmp_path, batch_dir / "trials.npz", "--signal", "measured")[0])
    mat = tmp_path / "m.mat"
    assert run(capsys, "export", batch_dir, "--to", "mat", "--out", mat, "--signals",
               "estimate")[0] == 0
    variables = {k for k in scipy.io.loadmat(mat) if not k.startswith("__")}
    assert "estimate" in variables and not {"force", "measured", "u"} & variables
    assert {"t", "desired", "target_force_n", "agent_names", "trial_index", "failed"} <= variables


def test_export_leaves_failed_trials_out_of_the_csv_and_marks_them_in_the_mat(
        capsys, tmp_path, batch):
    failed = np.zeros(batch.ntrial, dtype=bool)
    failed[2] = True
    signals = {k: v.copy() for k, v in batch.signals.items()}
    signals["force"][2, 100:] = np.nan  # a failed trial's samples after the failure
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    dataclasses.replace(batch, failed=failed, signals=signals).save(run_dir / "trials.npz")
    code, _, err = run(capsys, "export", run_dir, "--to", "csv")
    assert code == 0 and "note: trial 2 failed in simulation: left out of the CSV" in err
    assert run(capsys, "export", run_dir, "--to", "mat")[0] == 0
    summaries = [analyze_json(capsys, tmp_path, run_dir / name)[0]
                 for name in ("trials.npz", "trials.csv", "trials.mat")]
    assert summaries[0]["trials"]["ids"] == [0, 1, 3, 4, 5]
    assert summaries[0] == summaries[1] == summaries[2]


def test_export_converts_a_lab_csv_with_its_column_flags(capsys, tmp_path, batch):
    path = write_lab_csv(tmp_path / "lab.csv", batch.t, batch.force)
    code, _, err = run(capsys, "export", path, "--to", "mat")  # display_N: five columns
    assert code == cli.EXIT_BAD_INPUT and "with --fingers COL,COL,... (any number: export " \
        "reads no config)" in err
    assert not (tmp_path / "lab.mat").exists()
    fingers = ["--fingers", ",".join(LAB_FINGERS)]
    code, out, err = run(capsys, "export", path, "--to", "mat", *fingers)
    assert code == 0 and out == f"-> {tmp_path / 'lab.mat'}\n"
    assert "note: reading time from column 'time_s'" in err
    mat = scipy.io.loadmat(tmp_path / "lab.mat")
    np.testing.assert_array_equal(mat["force"], batch.force)  # repr in the CSV: exact
    assert mat["trial_index"].ravel().tolist() == [k + 1 for k in range(batch.ntrial)]
    code, _, err = run(capsys, "export", tmp_path / "lab.mat", "--to", "csv")
    assert code == cli.EXIT_BAD_INPUT and "lab.csv: exists" in err  # the lab's file is kept
    back = tmp_path / "back.csv"
    assert run(capsys, "export", tmp_path / "lab.mat", "--to", "csv", "--out", back)[0] == 0
    ids = [k + 1 for k in range(batch.ntrial)]
    assert analyze_json(capsys, tmp_path, back)[0] == library(batch.t, batch.force,
                                                              LAB_FINGERS, ids)


EXPORT_BAD = {
    "no directory": (lambda d, t: [t / "none", "--to", "csv"],
                     "{t}/none: not a directory (expected a run directory"),
    "no trials": (lambda d, t: [t, "--to", "csv"], "{t}: no trials.zarr or trials.npz"),
    "extension": (lambda d, t: [d, "--to", "mat", "--out", t / "x.csv"],
                  "--out {t}/x.csv: must end in .mat"),
    "out directory": (lambda d, t: [d, "--to", "csv", "--out", t / "no" / "x.csv"],
                      "--out {t}/no/x.csv: directory {t}/no does not exist"),
    "signals": (lambda d, t: [d, "--to", "csv", "--out", t / "x.csv", "--signals", "force,speed"],
                "--signals force,speed: must be distinct names among force, rate, measured"),
    "lab flags on a run": (lambda d, t: [d, "--to", "csv", "--out", t / "x.csv", "--fingers",
                                         "a,b"],
                           "--fingers, --time-column and --trial-column are for a lab's"),
    "lab signals": (lambda d, t: [_csv(t).rename(t / "lab.csv"), "--to", "mat", "--out",
                                  t / "x.mat", "--signals", "u", "--fingers", "a,b"],
                    "--signals u: a lab file holds the force only"),
}


@pytest.mark.parametrize("case", list(EXPORT_BAD))
def test_export_bad_input_exits_2_with_one_line(capsys, tmp_path, batch_dir, case):
    make_args, message = EXPORT_BAD[case]
    code, out, err = run(capsys, "export", *make_args(batch_dir, tmp_path))
    assert code == cli.EXIT_BAD_INPUT and out == ""
    assert err.startswith("ipms-mj export: error: ") and len(err.strip().splitlines()) == 1
    assert message.format(t=tmp_path) in err
    assert not list(tmp_path.glob("x.*"))


def _png_size(path) -> tuple[int, int]:
    """(width, height) from a PNG's signature and IHDR chunk."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_plot_writes_a_png_of_the_batch(capsys, tmp_path, batch_dir):
    code, out, err = run(capsys, "plot", batch_dir, "--out", tmp_path / "b.png")
    assert code == 0, err
    assert _png_size(tmp_path / "b.png") == (1600, 2000)
    image = matplotlib.image.imread(tmp_path / "b.png")  # (height, width, RGBA) in [0, 1]
    ink = (image[:, :, :3] < 0.8).any(axis=2).mean()
    # Lines, bands, text and grey steady windows, on a white background: neither empty
    # nor a filled block (the default figure of a 182-trial batch has 8.6 %).
    assert 0.03 < ink < 0.6, ink


@pytest.mark.parametrize(("argv", "message"), [
    (["--out", "x.jpg"], "--out x.jpg: must end in .png"),
    (["--signal", "speed"], "--signal speed: must be distinct names among force, rate"),
    (["--size", "50", "600"], "--size 50 600: must be at least 100 100 pixels"),
])
def test_plot_bad_input_exits_2_with_one_line(capsys, batch_dir, argv, message):
    code, out, err = run(capsys, "plot", batch_dir, *argv)
    assert code == cli.EXIT_BAD_INPUT and out == ""
    assert err.startswith("ipms-mj plot: error: ") and len(err.strip().splitlines()) == 1
    assert message in err


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """``ipms-mj simulate`` of one 0.5 s trial (ideal plant) into DIR/out."""
    root = tmp_path_factory.mktemp("sim")
    assert cli.main(["simulate", "--plant", "ideal", "--out", str(root / "out"), "--set",
                     "trial.duration_s=0.5", "analysis.steady_s=[0.3,0.5]",
                     "analysis.transient_s=[0.1,0.3]"]) == 0
    return root


def test_plot_of_one_trial_another_signal_and_size(capsys, short_run):
    code, out, err = run(capsys, "plot", short_run / "out", "--size", "800", "600",
                         "--signal", "measured")
    assert code == 0, err
    assert out == f"-> {short_run / 'out' / 'batch.png'}\n"  # the default file
    assert _png_size(short_run / "out" / "batch.png") == (800, 600)


def test_recording_read_back_as_docs_recording_md_shows(short_run, monkeypatch):
    text = (ROOT / "docs" / "recording.md").read_text()
    section = text[text.index("## Reading a recording back"):]
    snippet = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    monkeypatch.chdir(short_run)  # the snippet reads out/recording.rrd
    names: dict = {}
    exec(compile(snippet, "docs/recording.md", "exec"), names)  # noqa: S102 (our own docs)
    trials = trials_mod.load(short_run / "out" / "trials.npz")
    # Time: nanoseconds in the file, round(t * 1e9); the values: float64 as logged.
    np.testing.assert_allclose(names["t"], trials.t, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(names["average"], trials.force[0].mean(axis=1))


def test_a_run_directory_of_trials_npz_reads_as_its_file(capsys, tmp_path, batch_dir):
    # batch --format npz: analyze, fit and fit-trial said "is a directory" (fit's help
    # promises "a batch directory ... as for 'analyze'").
    assert (analyze_json(capsys, tmp_path, batch_dir)[0]
            == analyze_json(capsys, tmp_path, batch_dir / "trials.npz")[0])
