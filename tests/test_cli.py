"""The command line: outputs, round trips, errors before work, atomic writes."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from ipms_mj import cli, load_trials, open_store, runner
from ipms_mj import config as config_mod
from ipms_mj.atomic import atomic_open
from ipms_mj.runner import engine

# Analysis windows that fit in the 1 s trials: batch checks them before simulating.
SHORT = ["--set", "trial.duration_s=1", "trial.control_rate_hz=200",
         "analysis.steady_s=[0.5,1]", "analysis.transient_s=[0.2,0.5]"]


def test_config_show_loads_back(tmp_path, capsys):
    assert cli.main(["config", "show", "--preset", "representative-trial",
                     "--set", "consensus.eta=6.5"]) == 0
    text = capsys.readouterr().out
    cfg = config_mod.from_toml(text)
    assert cfg.consensus.eta == 6.5 and cfg.task.zeta == 0.8
    path = tmp_path / "c.toml"
    path.write_text(text)
    assert cli.main(["config", "show", "--config", str(path)]) == 0
    assert capsys.readouterr().out == text


def test_simulate_writes_the_interface_arrays(tmp_path, capsys):
    out = tmp_path / "sim"
    assert cli.main(["simulate", "--plant", "ideal", "--seed", "4", "--out", str(out), *SHORT]) == 0
    with np.load(out / "trials.npz") as npz:
        for name in ("t", "force", "rate", "measured", "estimate", "u", "u_par", "u_perp",
                     "shares", "desired"):
            assert name in npz.files, name
        assert npz["force"].shape == (1, 201, 4)
        assert npz["t"][-1] == pytest.approx(1.0)
    run = json.loads((out / "run.json").read_text())
    assert run["seed"] == 4 and run["n_trials"] == 1 and run["plant"] == "ideal"
    assert run["config"]["trial"]["duration_s"] == 1.0
    assert {"numpy", "mujoco", "filterpy"} <= set(run["versions"])
    assert run["wall_time_s"] > 0


def test_batch_equals_library_run(tmp_path):
    out = tmp_path / "b"
    assert cli.main(["batch", "--trials", "3", "--seed", "2", "--out", str(out), *SHORT]) == 0
    loaded = load_trials(out)  # trials.zarr
    cfg = config_mod.from_dict(config_mod.parse_set(SHORT[1:]))
    direct = runner.run(cfg, ntrial=3, seed=2)
    np.testing.assert_array_equal(loaded.force, direct.force)
    np.testing.assert_array_equal(loaded.u_par, direct.u_par)
    assert loaded.agent_names == direct.agent_names


@pytest.mark.parametrize(("args", "message"), [
    (["--set", "consensus.eta=0"], "consensus.eta: must be a finite number > 0, got 0.0"),
    (["--set", "noise.nope=1"], "noise.nope: unknown key"),
    (["--config", "/nonexistent.toml"], "cannot read config"),
])
def test_bad_input_fails_before_running(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    assert cli.main(["batch", "--trials", "2", "--out", str(out), *args]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (out / "trials.npz").exists()


def test_bad_cli_arguments_exit_2():
    for argv in (["batch", "--trials", "0"], ["simulate", "--seed", "-3"],
                 ["simulate", "--plant", "nope"]):
        with pytest.raises(SystemExit) as err:
            cli.main(argv)
        assert err.value.code == 2


def test_failed_trials_are_reported_and_the_rest_written(tmp_path, capsys):
    out = tmp_path / "div"
    code = cli.main(["batch", "--trials", "2", "--out", str(out),
                     "--set", "trial.control_rate_hz=10", "consensus.eta=1000",
                     "analysis.filter_hz=0"])
    assert code == cli.EXIT_TRIALS_FAILED
    assert "trial 0: state became NaN or inf at step" in capsys.readouterr().err
    run = json.loads((out / "run.json").read_text())
    assert set(run["failed_trials"]) == {"0", "1"}
    assert load_trials(out).failed.all()


def test_interrupted_write_leaves_no_file(tmp_path):
    target = tmp_path / "trials.npz"
    with pytest.raises(KeyboardInterrupt), atomic_open(target) as handle:
        handle.write(b"partial")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_condition_is_applied_last(tmp_path, capsys):
    assert cli.main(["config", "show", "--set", "apparatus.condition=fixed",
                     "--condition", "moving"]) == 0
    assert config_mod.from_toml(capsys.readouterr().out).apparatus.condition.value == "moving"
    out = tmp_path / "m"
    assert cli.main(["simulate", "--no-rrd", "--out", str(out), "--condition", "moving",
                     *SHORT]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["config"]["apparatus"]["condition"] == "moving"
    with pytest.raises(SystemExit):
        cli.main(["batch", "--condition", "tilted"])


def test_threads_are_passed_to_the_runner(tmp_path, monkeypatch):
    calls = []

    def recording_run(*args, **kwargs):
        calls.append(kwargs["threads"])
        return runner.run(*args, **kwargs)

    def recording_chunks(*args, **kwargs):  # batch's chunks (engine.RunSpec.simulate)
        calls.append(kwargs["threads"])
        return runner.iter_chunks(*args, **kwargs)

    monkeypatch.setattr(engine, "iter_chunks", recording_chunks)
    monkeypatch.setattr(cli.simulate, "run", recording_run)
    assert cli.main(["batch", "--trials", "2", "--threads", "1", "--out", str(tmp_path / "b"),
                     *SHORT]) == 0
    assert cli.main(["simulate", "--no-rrd", "--out", str(tmp_path / "s"), *SHORT]) == 0
    assert calls == [1, 0]  # 0: all cores


def test_console_script_help():
    for args in ([], ["simulate"], ["batch"], ["analyze"], ["config", "show"]):
        result = subprocess.run([sys.executable, "-m", "ipms_mj.cli", *args, "--help"],
                                capture_output=True, text=True, check=True)
        assert "usage: ipms-mj" in result.stdout


def test_interrupt_exits_130_and_leaves_no_file(tmp_path, monkeypatch, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(engine, "iter_chunks", interrupted)
    out = tmp_path / "int"
    assert cli.main(["batch", "--trials", "2", "--out", str(out), *SHORT]) == cli.EXIT_INTERRUPTED
    assert "a batch resumes with --resume" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["trials.zarr"]  # its store, to resume
    assert not open_store(out).done().any()
