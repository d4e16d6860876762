"""``fit`` and ``fit-trial`` on a lab's CSV: refused in one line, or read as ``--fingers`` says."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import LAB_FINGERS, make_config, write_lab_csv

from ipms_mj import cli, runner

pytest.importorskip("ipms_mj.theory")

# 4 trials of 23 s at 25 Hz, as tests/test_fit_study.py keeps fit to a few seconds; the
# config of the data is given to both commands (fit-trial simulates at its rate), and
# fit-trial fits 4 s with the fewest repeats (a second instead of ~6 s).
RATE = ["trial.duration_s=23", "trial.control_rate_hz=25"]
FIT = ["fit", "--no-filter", "--params", "task.zeta", "--set", *RATE]
FIT_TRIAL = ["fit-trial", "--trial", "2", "--window", "0", "4", "--no-filter", "--repeats", "2",
             "--per-repeat", "1", "--set", *RATE]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The trials as the lab's CSV, as the same CSV without its text column, and as an NPZ."""
    root = tmp_path_factory.mktemp("lab")
    trials = runner.run(make_config(*RATE), ntrial=4, seed=3)
    lab = write_lab_csv(root / "lab.csv", trials.t, trials.force)
    numbers = root / "numbers.csv"  # time named 'time', no text: old fit's IndexError
    numbers.write_text("\n".join(line.split(";", 1)[1] for line in lab.read_text()
                                 .replace(";time_s;", ";time;").splitlines()) + "\n")
    text = write_lab_csv(root / "text.csv", trials.t, trials.force,
                         labels=[f"S1T{k}" for k in range(1, 5)])
    late = write_lab_csv(root / "late.csv", trials.t + 1.0, trials.force)  # a lab's clock
    three = root / "three.csv"
    three.write_text("\n".join(["trial,time,a,b,c", *(
        f"{k},{t!r},{','.join(map(repr, row[:3]))}" for k in range(4)
        for t, row in zip(trials.t.tolist(), trials.force[k].tolist(), strict=True))]) + "\n")
    npz = root / "lab.npz"
    np.savez(npz, t=trials.t, force=trials.force, trial_index=np.arange(1, 5),
             agent_names=np.array(LAB_FINGERS))
    return {"lab": lab, "numbers": numbers, "npz": npz, "text": text, "late": late,
            "three": three}


def run(capsys, *argv) -> tuple[int, str, str]:
    code = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize("command", [FIT, FIT_TRIAL], ids=["fit", "fit-trial"])
@pytest.mark.parametrize("name", ["lab", "numbers"])
def test_a_display_column_is_one_line_exit_2(capsys, files, command, name):
    code, out, err = run(capsys, *command[:1], files[name], *command[1:])
    assert code == cli.EXIT_BAD_INPUT and out == "" and len(err.strip().splitlines()) == 1, err
    columns = "'A_index_N', 'A_middle_N', 'B_index_N', 'B_middle_N', 'display_N']"
    assert (f"{files[name]}: {6 if name == 'lab' else 5} columns besides 'trial' and "
            f"{'time_s' if name == 'lab' else 'time'!r}: [") in err and columns in err
    assert (f"; choose 4 of them, in the agents' order, with --fingers COL,COL,COL,COL, or "
            f"give the model {6 if name == 'lab' else 5} agents with --set agents.names=[...]"
            ) in err


def test_fingers_of_another_count_than_the_config_one_line_exit_2(capsys, files):
    code, _, err = run(capsys, "fit", files["npz"], "--fingers", "A_index_N,B_index_N,B_middle_N",
                       *FIT[1:])
    assert code == cli.EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1, err
    assert (f"{files['npz']} [force]: 3 fingers ['A_index_N', 'B_index_N', 'B_middle_N'], but "
            "the config has 4 agents (agents.names): choose 4 with --fingers") in err


def test_with_fingers_fit_reads_the_csv_as_its_npz(capsys, tmp_path, files):
    results = {}
    for name, extra in (("npz", []), ("lab", ["--fingers", ",".join(LAB_FINGERS)])):
        out = tmp_path / f"{name}.json"
        code, _, err = run(capsys, "fit", files[name], *extra, *FIT[1:], "--json", out)
        assert code == 0, err
        results[name] = json.loads(out.read_text())
        assert ("note: reading time from column 'time_s'" in err) == (name == "lab")
    # The same numbers in float64 (repr round-trips), the same computation: equal.
    assert results["lab"]["params"] == results["npz"]["params"]


def test_with_fingers_fit_trial_fits_the_csv(capsys, tmp_path, files):
    # fit-trial reads the file as fit does (cli/labfile.py): one run shows the flags work.
    code, _, err = run(capsys, "fit-trial", files["lab"], "--fingers", ",".join(LAB_FINGERS),
                       *FIT_TRIAL[1:], "--json", tmp_path / "t.json")
    assert code == 0 and "ipms-mj fit-trial: note: reading time from column 'time_s'" in err
    result = json.loads((tmp_path / "t.json").read_text())
    assert result["trial"] == 2 and len(result["table1"]["fingers"]) == 4
    assert result["trial_label"] is None


def test_fit_trial_takes_a_text_label_as_analyze_names_it(capsys, tmp_path, files):
    fingers = ["--fingers", ",".join(LAB_FINGERS)]
    results = {}
    for name, label in (("lab", "2"), ("text", "S1T2")):  # the same trial, the file's 2nd
        out = tmp_path / f"{name}.json"
        code, text, err = run(capsys, "fit-trial", files[name], *fingers, *FIT_TRIAL[1:2],
                              label, *FIT_TRIAL[3:], "--json", out)
        assert code == 0, err
        results[name] = json.loads(out.read_text())
    assert text.startswith(f"trial 'S1T2' of {files['text']}: ")
    assert (results["text"]["trial"], results["text"]["trial_label"]) == (1, "S1T2")
    assert results["text"]["params"] == results["lab"]["params"]  # same numbers, same fit
    code, _, err = run(capsys, "fit-trial", files["text"], *fingers, *FIT_TRIAL[1:])
    assert code == cli.EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1
    assert (f"--trial: must be one of the trials of {files['text']} (S1T1, S1T2, S1T3, S1T4), "
            "got 2") in err


@pytest.mark.parametrize("command", [FIT, FIT_TRIAL], ids=["fit", "fit-trial"])
def test_a_record_not_starting_at_zero_names_the_column_and_step_time(capsys, files, command):
    fingers = ["--fingers", ",".join(LAB_FINGERS)]
    code, out, err = run(capsys, *command[:1], files["late"], *fingers, *command[1:])
    assert code == cli.EXIT_BAD_INPUT and out == "" and len(err.strip().splitlines()) == 1
    assert (f"{files['late']}: column 'time_s' starts at 1 s, but the fit takes the target's "
            "step at t = 0 s; give the step's time in the record with --step-time S (the "
            "samples before it are left out)") in err
    code, _, err = run(capsys, *command[:1], files["late"], *fingers, *command[1:],
                       "--step-time", "1.02")
    assert code == cli.EXIT_BAD_INPUT and "--step-time 1.02: must be the time of a sample" in err


def test_step_time_fits_the_record_from_the_step(capsys, tmp_path, files):
    fingers = ["--fingers", ",".join(LAB_FINGERS)]
    results = {}
    for name, extra in (("lab", []), ("late", ["--step-time", "1"])):
        out = tmp_path / f"{name}.json"
        code, _, err = run(capsys, "fit", files[name], *fingers, *extra, *FIT[1:], "--json", out)
        assert code == 0, err
        results[name] = json.loads(out.read_text())["params"]["task.zeta"]
    # The times differ by rounding ((t + 1) - 1, ~1e-15 s): the two solves take the same
    # path and stop within their tolerance (study.TOLERANCE, 1e-5 relative) of each other
    # (measured: 2e-9). A step one sample (40 ms) off would move zeta by percents.
    assert results["late"]["value"] == pytest.approx(results["lab"]["value"], rel=1e-5)


@pytest.mark.parametrize("command", [FIT, FIT_TRIAL], ids=["fit", "fit-trial"])
def test_a_file_of_fewer_fingers_than_agents_says_to_set_the_agents(capsys, files, command):
    code, _, err = run(capsys, *command[:1], files["three"], *command[1:])
    assert code == cli.EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1
    assert (f"{files['three']}: 3 columns besides 'trial' and 'time': ['a', 'b', 'c'], but "
            "without --fingers a lab file must have 4 (the config's agents, agents.names); "
            "the fit's model has one agent per finger: give the model 3 agents with --set "
            "agents.names=[...]") in err


@pytest.mark.parametrize(("command", "extra"), [
    ("fit", ["--window-steady", "2", "2.9", "--window-step", "0", "1"]),
    ("fit-trial", ["--trial", "1", "--window", "0", "2"]),
])
def test_data_unlike_a_step_response_is_one_line_exit_2(capsys, tmp_path, command, extra):
    # A first-order rise to 5 N: its step fit starts the model where it cannot be evaluated
    # (was: scipy's "Residuals are not finite in the initial point", a traceback).
    t = np.arange(300) / 100.0
    rise = 5.0 * (1.0 - np.exp(-t / 0.3))[None, :, None]
    force = rise + np.random.default_rng(1).normal(0.0, 0.1, (6, 300, 4))
    path = write_lab_csv(tmp_path / "rise.csv", t, force)
    code, _, err = run(capsys, command, path, "--fingers", ",".join(LAB_FINGERS), *extra)
    assert code == cli.EXIT_BAD_INPUT
    assert "the model cannot be evaluated at the starting point" in err.strip().splitlines()[-1]
    assert "Traceback" not in err
