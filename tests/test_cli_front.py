"""Sharp edges of the command line: one line and the documented exit code for each."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import uuid
from pathlib import Path

import numpy as np
import pytest

import ipms_mj
from ipms_mj import cli, entry
from ipms_mj.cli import run_output
from ipms_mj.store import provenance

SHORT = ["--set", "trial.duration_s=1", "trial.control_rate_hz=200",
         "analysis.steady_s=[0.5,1]", "analysis.transient_s=[0.2,0.5]"]


def one_line_error(capsys, command: str) -> str:
    """The single stderr line of a failed command, checked to start as the CLI's errors do."""
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"ipms-mj {command}: error: "), err
    return err


def checkout_git() -> dict:
    """``commit`` and ``dirty`` of the checkout these tests (and, installed -e, ipms-mj) run from.

    Asked of git itself, not of `provenance`; skips outside a git checkout.
    """
    root = Path(__file__).resolve().parents[1]
    assert Path(ipms_mj.__file__).resolve().parents[1] == root, "ipms-mj not installed -e here"
    head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=False)
    if head.returncode != 0:
        pytest.skip(f"{root} is not a git checkout: {head.stderr.strip()}")
    status = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                             "--untracked-files=no"], capture_output=True, text=True, check=True)
    return {"commit": head.stdout.strip(), "dirty": bool(status.stdout.strip())}


def test_version_names_the_package_and_the_commit(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["--version"])
    assert stop.value.code == 0
    printed = capsys.readouterr().out.strip()
    assert printed.startswith(f"ipms-mj {provenance.package_version()} (git "
                              f"{checkout_git()['commit']}")


def test_run_json_records_provenance_and_every_file_the_run_id(tmp_path):
    config = tmp_path / "rep.toml"
    config.write_text("[consensus]\neta = 6.0\n")
    out = tmp_path / "run"
    argv = ["simulate", "--plant", "ideal", "--config", str(config), "--out", str(out), *SHORT]
    assert cli.main(argv) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["argv"] == ["ipms-mj", *argv]
    assert run["config_file"] == {"path": str(config.resolve()),
                                  "sha256": hashlib.sha256(config.read_bytes()).hexdigest()}
    assert run["set"] == SHORT[1:]
    assert run["preset"] is None  # a --config run without --preset
    assert run["git"] == checkout_git()
    assert run["versions"]["ipms-mj"] == provenance.package_version()
    assert json.loads((out / "summary.json").read_text())["run_id"] == run["run_id"]
    import rerun.chunk as rc  # noqa: PLC0415 (only this test reads a recording)

    props = [chunk.to_record_batch() for chunk in rc.RrdReader(out / "recording.rrd")
             .store().stream() if "run_id" in chunk.to_record_batch().schema.names]
    assert [b.column("run_id").to_pylist() for b in props] == [[[run["run_id"]]]]


@pytest.mark.parametrize(("extra", "preset"), [([], "paper"),
                                               (["--preset", "paper-zeta-wn"], "paper-zeta-wn")])
def test_run_json_names_the_preset_used(tmp_path, extra, preset):
    out = tmp_path / "b"
    assert cli.main(["batch", "--trials", "2", "--out", str(out), *extra, *SHORT]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["preset"] == preset and run["config_file"] is None
    assert str(uuid.UUID(run["run_id"])) == run["run_id"]


def test_config_file_that_is_not_utf8(tmp_path, capsys):
    path = tmp_path / "latin1.toml"
    path.write_bytes("[task]\n# Kraft in N, Gr\xf6\xdfe\ntarget_force_n = 5.0\n".encode("latin-1"))
    assert cli.main(["config", "show", "--config", str(path)]) == cli.EXIT_BAD_INPUT
    err = one_line_error(capsys, "config")
    assert f"{path}: not a TOML file: TOML is UTF-8 text, byte 23 is b'\\xf6'" in err


def test_share_sampling_that_cannot_succeed(tmp_path, capsys):
    # Draws of N(1/4, 100 I) fall inside [0, 1]^4 with probability ~1e-6: one draw fails.
    cov = "[[100,0,0,0],[0,100,0,0],[0,0,100,0],[0,0,0,100]]"
    code = cli.main(["batch", "--trials", "2", "--out", str(tmp_path / "s"), *SHORT,
                     f"shares.covariance={cov}", "shares.max_draws=1"])
    assert code == cli.EXIT_BAD_INPUT
    assert "shares.max_draws = 1 draws" in one_line_error(capsys, "batch")
    assert not (tmp_path / "s" / "trials.npz").exists()


@pytest.mark.parametrize(("args", "message"), [
    (["batch", "--condition", "moving"],
     "--condition moving: applies to the apparatus only, but the plant is ideal; "
     "add --plant apparatus"),
    (["batch", "--set", "trial.duration_s=1.0025", "trial.control_rate_hz=200"],
     "trial.duration_s: must be a whole number of control steps of 0.005 s "
     "(trial.control_rate_hz = 200), e.g. 1 or 1.005, got 1.0025"),
    (["batch", "--set", "agents.names=['a','b','c']"],
     "shares.covariance: the default is the paper's 4x4 C_m, for 4 agents; agents.names "
     "has 3: set shares.covariance to a 3x3 symmetric positive-definite matrix"),
    (["simulate", "--set", "agents.names=['a','b','c','d']"],
     "agents.names: the apparatus has the four pads"),
    (["sweep", "consensus.eta=6", "--overwrite", "--resume", *SHORT],
     "--overwrite: cannot be combined with --resume"),
])
def test_no_ops_and_contradictions_are_errors(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    assert cli.main([*args, "--out", str(out)]) == cli.EXIT_BAD_INPUT
    assert message in one_line_error(capsys, args[0])
    assert not out.exists() or not any(out.iterdir())


def test_out_holding_another_run_is_refused_and_overwrite_replaces_only_run_files(
        tmp_path, capsys):
    out = tmp_path / "b"
    argv = ["batch", "--trials", "2", "--out", str(out), *SHORT]
    assert cli.main(argv) == 0
    (out / "notes.txt").write_text("mine")
    (out / "recording.rrd").write_text("a stale recording of another run")
    first = json.loads((out / "run.json").read_text())["run_id"]
    capsys.readouterr()
    assert cli.main(argv) == cli.EXIT_BAD_INPUT
    err = one_line_error(capsys, "batch")
    assert (f"--out {out}: holds an earlier run's files (trials.zarr, run.json, summary.json, "
            "recording.rrd); choose another directory or give --overwrite to replace them, "
            "--resume to continue") in err
    assert json.loads((out / "run.json").read_text())["run_id"] == first  # untouched
    for refused in (["--signals", "speed"], ["--trials", "10000000"]):  # checks after --out's
        assert cli.main([*argv, "--overwrite", *refused]) == cli.EXIT_BAD_INPUT
        capsys.readouterr()  # was: the earlier run removed before the refusal
        assert json.loads((out / "run.json").read_text())["run_id"] == first
        assert (out / "recording.rrd").is_file() and (out / "trials.zarr").is_dir()
    assert cli.main([*argv, "--overwrite"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "run.json", "summary.json",
                                                     "trials.zarr"]
    assert json.loads((out / "run.json").read_text())["run_id"] != first


def test_sweep_into_a_finished_sweep_without_resume_is_refused(tmp_path, capsys):
    out = tmp_path / "sw"
    out.mkdir()
    (out / "sweep.json").write_text("{}")  # refused before anything is read or simulated
    code = cli.main(["sweep", "consensus.eta=6,7", "--trials", "2", "--out", str(out), *SHORT])
    assert code == cli.EXIT_BAD_INPUT
    assert "holds an earlier run's files (sweep.json); choose another directory or give " \
           "--overwrite to replace them, --resume to continue" in one_line_error(capsys, "sweep")
    assert run_output.previous_run_files(out) == [out / "sweep.json"]


def test_progress_counts_writing_and_analysis(tmp_path, monkeypatch):
    bars = []

    class Spy(run_output.ProgressBar):
        def __init__(self, total, label):
            super().__init__(total, label)
            self.seen = []
            bars.append(self)

        def __call__(self, amount):
            super().__call__(amount)
            self.seen.append(self.done)

    monkeypatch.setattr(run_output, "ProgressBar", Spy)
    assert cli.main(["batch", "--trials", "3", "--chunk", "1", "--out", str(tmp_path / "p"),
                     *SHORT]) == 0
    (bar,) = bars
    simulated = 3 * 201  # trials x samples
    assert bar.seen[-1] == bar.total > 2 * simulated
    assert any(simulated < done < bar.total for done in bar.seen)  # the summary's chunks


def _python(code: str, tmp_path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120, check=False)


def test_ctrl_c_during_start_up_is_one_line_and_130(tmp_path):
    # Ctrl-C arrives while the command line's libraries load (here: as numpy is imported).
    result = _python("""
        import importlib.abc, os, signal, sys
        class CtrlC(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path, target=None):
                if name == "numpy":
                    os.kill(os.getpid(), signal.SIGINT)
                return None
        sys.meta_path.insert(0, CtrlC())
        sys.argv = ["ipms-mj", "batch"]
        from ipms_mj import entry
        sys.exit(entry.main())
        """, tmp_path)
    assert result.returncode == 130, result.stderr
    assert result.stderr.strip() == "ipms-mj: interrupted during start-up; nothing was written"


def test_sigterm_removes_temporary_files_and_exits_143(tmp_path, monkeypatch, capsys):
    # SIGTERM arrives while trials.npz is being written (handled as the console script does).
    savez = np.savez

    def killed(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        savez(*args, **kwargs)

    monkeypatch.setattr(np, "savez", killed)
    previous = entry.handle_sigterm()
    try:
        code = cli.main(["batch", "--trials", "2", "--format", "npz", "--out",
                         str(tmp_path / "t"), *SHORT])
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert code == 143
    assert capsys.readouterr().err.strip() == (
        "ipms-mj batch: terminated (SIGTERM); files already written are complete, none is "
        "half-written (a sweep or a batch resumes with --resume)")
    assert list((tmp_path / "t").iterdir()) == []  # no trials.npz, no hidden .tmp file
