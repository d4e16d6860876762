"""compare, sweep and reproduce from the command line."""

from __future__ import annotations

import csv
import json

import pytest
from test_cli_record import entity_paths

from ipms_mj import cli
from ipms_mj.cli.compare_sweep_reproduce import parse_grid

SHORT = ["--set", "trial.duration_s=3", "analysis.steady_s=[2,3]",
         "analysis.transient_s=[0.5,2]"]


def test_compare_writes_json_markdown_and_figures(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert cli.main(["compare", "--trials", "2", "--out", str(out), "--no-rrd", *SHORT]) == 0
    data = json.loads((out / "compare.json").read_text())
    assert {"ideal", "apparatus", "between_plants", "config", "seed", "n_trials"} <= set(data)
    # Default apparatus: the plants differ, but by less than one sd of the
    # sensor noise (0.015 N); ~0.005 N was measured for the team average.
    assert 0 < data["between_plants"]["whole"]["rmse_team_n"] < 0.015
    for name in ("compare.md", "team_average.png", "fingers.png", "between_plants.png",
                 "synergy.png"):
        assert (out / name).stat().st_size > 0, name
    assert "Between plants" in capsys.readouterr().out


def test_reproduce_tables_equal_analyze_of_the_same_batch(tmp_path, capsys):
    out = tmp_path / "rep"
    assert cli.main(["reproduce", "--trials", "3", "--seed", "5", "--out", str(out), *SHORT]) == 0
    tables = json.loads((out / "reproduce.json").read_text())
    assert tables["seed"] == 5 and tables["n_trials"] == 3 and "config" in tables
    assert (out / "reproduce.md").read_text().count("## Table") == 3
    batch = tmp_path / "b"
    assert cli.main(["batch", "--plant", "ideal", "--trials", "3", "--seed", "5",
                     "--out", str(batch), *SHORT]) == 0
    assert cli.main(["analyze", str(batch), "--window-steady", "2", "3",
                     "--window-transient", "0.5", "2", "--json", str(tmp_path / "a.json")]) == 0
    analyzed = json.loads((tmp_path / "a.json").read_text())
    ideal = tables["plants"]["ideal"]
    assert ideal["rmse"]["mean"] == analyzed["rmse"]["mean"]
    assert ideal["pca"] == analyzed["pca"]
    assert ideal["ucm"] == analyzed["ucm"]


def test_sweep_runs_a_grid_and_resumes(tmp_path, capsys):
    out = tmp_path / "sw"
    argv = ["sweep", "apparatus.contact_stiffness_n_per_m=2000,20000", "--trials", "2",
            "--out", str(out), *SHORT]
    assert cli.main(argv) == 0
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [float(r["apparatus.contact_stiffness_n_per_m"]) for r in rows] == [2000.0, 20000.0]
    assert (out / "sweep.png").exists()
    before = (out / "sweep.json").read_text()
    capsys.readouterr()
    assert cli.main([*argv, "--resume"]) == 0  # everything kept, nothing rerun
    assert "2 grid point(s): 0 run, 2 kept" in capsys.readouterr().out
    assert json.loads((out / "sweep.json").read_text())["points"] == json.loads(before)["points"]


def test_compare_records_both_plants_in_one_file(tmp_path):
    out = tmp_path / "cmp"
    assert cli.main(["compare", "--trials", "2", "--out", str(out), *SHORT]) == 0
    entities = entity_paths(out / cli.RECORDING_NAME)
    assert any(e.startswith("ideal/trial_0/fingers/") for e in entities)
    assert any(e.startswith("apparatus/trial_0/apparatus/") for e in entities)  # its 3D scene
    assert not any(e.startswith("ideal/trial_0/apparatus/bodies") for e in entities)


@pytest.mark.parametrize(("grid", "message"), [
    ("bogus", "expected KEY=V1,V2"),
    ("apparatus.contact_stiffness_n_per_m=-5", "apparatus.contact_stiffness_n_per_m: must be"),
    ("apparatus.condition=fixed,wobbly", "apparatus.condition: must be one of"),
])
def test_bad_sweep_grids_fail_before_work(tmp_path, capsys, grid, message):
    assert cli.main(["sweep", grid, "--out", str(tmp_path / "never")]) == cli.EXIT_BAD_INPUT
    assert message in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_joint_sweep_keys_parse():
    grid = parse_grid(["a.k,a.d=1:2,3:4", "b.v=[1, 2],[3, 4]", "c.w=fixed,moving"])
    assert grid == {("a.k", "a.d"): [[1, 2], [3, 4]], "b.v": [[1, 2], [3, 4]],
                    "c.w": ["fixed", "moving"]}


def test_failed_trials_exit_3_and_one_trial_left_still_writes_everything(tmp_path, capsys):
    # Without a preload the noisy commands lift fingers off in the first
    # milliseconds: with a 20 ms allowance two of three apparatus trials fail.
    lift_off = [*SHORT, "apparatus.preload_n=0", "apparatus.max_contact_loss_s=0.02"]
    out = tmp_path / "cmp"
    assert cli.main(["compare", "--trials", "3", "--out", str(out), "--no-rrd",
                     *lift_off]) == cli.EXIT_TRIALS_FAILED
    assert "lost contact" in capsys.readouterr().err
    assert (out / "synergy.png").exists() and (out / "compare.json").exists()
    rep = tmp_path / "rep"
    assert cli.main(["reproduce", "--trials", "3", "--out", str(rep),
                     *lift_off]) == cli.EXIT_TRIALS_FAILED
    tables = json.loads((rep / "reproduce.json").read_text())
    assert tables["plants"]["apparatus"]["rmse"]["se"] is None  # one trial left
    assert "n/a" in (rep / "reproduce.md").read_text()


def test_resume_of_another_sweep_is_a_one_line_error(tmp_path, capsys):
    out = tmp_path / "sw"
    base = ["--trials", "2", "--out", str(out), *SHORT]
    assert cli.main(["sweep", "apparatus.contact_stiffness_n_per_m=2000", *base]) == 0
    code = cli.main(["sweep", "apparatus.contact_stiffness_n_per_m=2000", "--resume", *base,
                     "consensus.eta=6"])
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.startswith("ipms-mj sweep: error: --resume:") and len(err.splitlines()) == 1


@pytest.mark.parametrize("command", [["compare"], ["reproduce"], ["sweep", "consensus.eta=6,7"]])
def test_more_trials_than_memory_holds_is_one_line_before_work(tmp_path, capsys, command):
    # 10^7 trials x 23 s of both plants in memory: hundreds of TB, far beyond any machine.
    code = cli.main([*command, "--trials", "10000000", "--out", str(tmp_path / "o")])
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert "--trials 10000000: needs about" in err and "run fewer trials" in err
