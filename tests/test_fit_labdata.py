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
    npz = root / "lab.npz"
    np.savez(npz, t=trials.t, force=trials.force, trial_index=np.arange(1, 5),
             agent_names=np.array(LAB_FINGERS))
    return {"lab": lab, "numbers": numbers, "npz": npz}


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
    assert "name the 4 finger columns, in the agents' order, with --fingers" in err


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
    assert code == 0 and "note: reading time from column 'time_s'" in err, err
    result = json.loads((tmp_path / "t.json").read_text())
    assert result["trial"] == 2 and len(result["table1"]["fingers"]) == 4
