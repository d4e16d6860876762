"""Live views (--spawn, --connect, --serve-web): the run's recording reaches a receiver.

The receivers are the ``rerun`` binary bundled with rerun-sdk, started by the
tests on free loopback ports as ``rerun --serve-grpc --save FILE`` (a gRPC
proxy that saves what it receives; it needs no GPU or display), or as a
client of the served proxy (``rerun --save FILE URL``). What they saved is
compared with the run's own ``.rrd`` file. Every process a test starts is
stopped in its teardown.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
import warnings
from pathlib import Path

import pytest
import rerun.chunk as rc
from conftest import make_config

from ipms_mj import cli
from ipms_mj.record import LiveStreamError, TrialPaths, live, record_trials, stream
from ipms_mj.record.viewer import HOST, grpc_url, viewer_binary
from ipms_mj.runner import run

SHORT = ["--set", "trial.duration_s=1", "trial.control_rate_hz=200",
         "analysis.steady_s=[0.5,1]", "analysis.transient_s=[0.2,0.5]"]
DEADLINE_S = 20.0
"""Generous bound for a receiver to start or to have saved everything (it takes < 1 s)."""


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind((HOST, 0))
        return sock.getsockname()[1]


def listening(port: int) -> bool:
    with socket.socket() as sock:
        return sock.connect_ex((HOST, port)) == 0


def ended(pid: int) -> bool:
    """Whether process `pid` has exited (reaped here if it is a child of the tests)."""
    with contextlib.suppress(ChildProcessError):
        if os.waitpid(pid, os.WNOHANG)[0] == pid:
            return True
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] == "Z"
    except (FileNotFoundError, IndexError):
        return True


def stop(pid: int) -> None:
    """SIGINT (receivers then finish their file), then SIGKILL if it lingers."""
    for sig in (signal.SIGINT, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, sig)
        end = time.monotonic() + 5
        while time.monotonic() < end:
            if ended(pid):
                return
            time.sleep(0.05)


def scalars(path: Path) -> dict[str, list]:
    """Entity path -> sorted (sim_time ns, value) of every Scalars entity; {} if unreadable."""
    table: dict[str, list] = {}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a streamed file has no footer: it is read whole
            chunks = list(rc.RrdReader(path).stream().collect().stream())
    except (OSError, RuntimeError, ValueError):  # not there yet, or its last message partial
        return {}
    for chunk in chunks:
        batch = chunk.to_record_batch()
        if "Scalars:scalars" in batch.schema.names and "sim_time" in batch.schema.names:
            entity = batch.schema.metadata[b"rerun:entity_path"].decode()
            table.setdefault(entity, []).extend(zip(
                batch.column("sim_time").cast("int64").to_pylist(),
                (v[0] for v in batch.column("Scalars:scalars").to_pylist()), strict=True))
    return {entity: sorted(rows) for entity, rows in table.items()}


def received(path: Path, expected: dict[str, list]) -> dict[str, list]:
    """What the receiver saved at `path`, once it equals `expected` or the deadline passed."""
    end = time.monotonic() + DEADLINE_S
    got = scalars(path)
    while got != expected and time.monotonic() < end:
        time.sleep(0.1)
        got = scalars(path)
    return got


def wait_listening(port: int, proc: subprocess.Popen) -> None:
    end = time.monotonic() + DEADLINE_S
    while not listening(port):
        assert proc.poll() is None and time.monotonic() < end, "the receiver did not start"
        time.sleep(0.05)


@pytest.fixture
def receiver(tmp_path):
    """A ``rerun --serve-grpc --save`` proxy on a free loopback port: (URL, file, process)."""
    port, saved = free_port(), tmp_path / "received.rrd"
    proc = subprocess.Popen([str(viewer_binary()), "--serve-grpc", "--bind", HOST, "--port",
                             str(port), "--save", str(saved)], stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=dict(os.environ, RERUN_APP_ONLY="true"))
    try:
        wait_listening(port, proc)
        yield grpc_url(HOST, port), saved, proc
    finally:
        stop(proc.pid)


@pytest.mark.parametrize(("command", "roots"), [
    (["simulate"], {"trial_0"}),  # the apparatus: 3D too
    (["batch", "--plant", "ideal", "--trials", "3", "--rrd-trials", "0", "2"],
     {"trial_0", "trial_2"}),
])
def test_connect_streams_the_recording_to_a_running_viewer(tmp_path, receiver, command, roots,
                                                           capsys):
    url, saved, _ = receiver
    out, rrd = tmp_path / "run", tmp_path / "run.rrd"
    assert cli.main([*command, "--out", str(out), "--rrd", str(rrd), "--connect", url,
                     *SHORT]) == 0
    assert f"streamed to {url}" in capsys.readouterr().out
    expected = scalars(rrd)
    assert {entity.split("/")[1] for entity in expected} == roots
    assert received(saved, expected) == expected


@pytest.fixture
def fake_display_viewer(tmp_path, monkeypatch):
    """`--spawn`'s viewer replaced by a saving proxy (a GUI cannot open here): its file."""
    port, saved, pid_file = free_port(), tmp_path / "spawned.rrd", tmp_path / "viewer.pid"
    script = tmp_path / "rerun"
    script.write_text(f'#!/bin/sh\necho $$ > "{pid_file}"\nexec "{viewer_binary()}" '
                      f'--serve-grpc --bind {HOST} --save "{saved}" "$@"\n')
    script.chmod(0o755)
    monkeypatch.setattr(live, "viewer_binary", lambda: script)
    monkeypatch.setattr(live, "SPAWN_PORT", port)
    monkeypatch.setenv("DISPLAY", ":99")
    try:
        yield port, saved
    finally:
        if pid_file.exists():
            stop(int(pid_file.read_text()))


def test_spawn_starts_the_viewer_and_streams_to_it(tmp_path, fake_display_viewer, capsys):
    port, saved = fake_display_viewer
    out = tmp_path / "run"
    assert cli.main(["simulate", "--plant", "ideal", "--out", str(out), "--spawn", *SHORT]) == 0
    assert f"streamed to {grpc_url(HOST, port)}" in capsys.readouterr().out
    expected = scalars(out / cli.RECORDING_NAME)
    assert expected and received(saved, expected) == expected


def test_serve_web_serves_the_page_and_the_recording_until_interrupted(tmp_path):
    web, out = free_port(), tmp_path / "run"
    while listening(web + 1):
        web = free_port()
    pulled, puller_port = tmp_path / "pulled.rrd", free_port()
    server = subprocess.Popen(
        [sys.executable, "-m", "ipms_mj.cli", "simulate", "--plant", "ideal", "--out", str(out),
         "--serve-web", str(web), *SHORT], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True)
    puller = None
    try:
        lines = []
        while not (lines and lines[-1].startswith("serving the recording at")):
            line = server.stdout.readline()
            assert line, f"the run ended early: {''.join(lines)}"
            lines.append(line)
        page = lines[-1].split()[4]
        assert page.startswith(f"http://{HOST}:{web}/?url=")
        with urllib.request.urlopen(page, timeout=DEADLINE_S) as response:
            assert response.status == 200 and b"Rerun" in response.read()
        puller = subprocess.Popen([str(viewer_binary()), "--save", str(pulled), "--bind", HOST,
                                   "--port", str(puller_port), grpc_url(HOST, web + 1)],
                                  stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL,
                                  env=dict(os.environ, RERUN_APP_ONLY="true"))
        expected = scalars(out / cli.RECORDING_NAME)
        assert expected and received(pulled, expected) == expected
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # no footer
            served = rc.RrdReader(pulled).recordings()
        assert [entry.recording_id for entry in served] == [  # one: the proxy's is the same
            entry.recording_id for entry in rc.RrdReader(out / cli.RECORDING_NAME).recordings()]
        assert server.poll() is None  # still serving, until Ctrl-C
        server.send_signal(signal.SIGINT)
        rest, _ = server.communicate(timeout=DEADLINE_S)
        assert server.returncode == 0 and "stopped serving" in rest
    finally:
        for proc in (puller, server):
            if proc is not None:
                stop(proc.pid)


def test_serve_for_stops_serving_by_itself_and_closes_the_data_port(tmp_path, monkeypatch,
                                                                   capsys):
    # In this process the web page's server could not be stopped (rerun has no call for it),
    # so it is left out; the data proxy is the real one.
    pages = []
    monkeypatch.setattr(live.rr, "serve_web_viewer", lambda **kwargs: pages.append(kwargs))
    web = free_port()
    start = time.monotonic()
    assert cli.main(["simulate", "--plant", "ideal", "--out", str(tmp_path), "--serve-web",
                     str(web), "--serve-for", "0.5", *SHORT]) == 0
    assert time.monotonic() - start >= 0.5
    out = capsys.readouterr().out
    assert "until 0.5 s have passed" in out and out.endswith("stopped serving\n")
    assert pages == [{"web_port": web, "open_browser": False}]
    assert not listening(web + 1)


def _listener(host: str, port: int) -> socket.socket:
    sock = socket.socket()
    sock.bind((host, port))
    sock.listen()
    return sock


def _bad(tmp_path, request):
    """(flags, the message's start) of each refused live request; sockets stay open till the end."""
    taken = free_port()
    request.addfinalizer(_listener("0.0.0.0", taken).close)
    below_taken = free_port()
    request.addfinalizer(_listener(HOST, below_taken + 1).close)
    nobody = grpc_url(HOST, free_port())
    silent = free_port()  # accepts (the kernel's backlog) but never answers
    request.addfinalizer(_listener(HOST, silent).close)
    return [
        ([f"--connect={grpc_url(HOST, silent)}"],
         f"--connect {grpc_url(HOST, silent)}: {HOST}:{silent} does not answer as a Rerun"),
        (["--connect", "http://127.0.0.1:9876/proxy"], "--connect: expected rerun+http://"),
        (["--connect", "rerun+http://127.0.0.1/proxy"], "--connect: expected"),
        (["--connect", "rerun+http://127.0.0.1:99999/proxy"], "--connect: expected"),
        (["--connect", "rerun+http://127.0.0.1:9876/viewer"], "--connect: expected"),
        (["--connect", nobody], f"--connect {nobody}: no viewer is listening"),
        (["--serve-web", str(taken)], f"--serve-web: port {taken} (the web viewer) cannot"),
        (["--serve-web", str(below_taken)], f"--serve-web: port {below_taken + 1} (the viewer's"),
        (["--spawn", "--no-rrd"], "--spawn: a live view shows the run's recording"),
        (["--serve-for", "3"], "--serve-for: give --serve-web PORT too"),
        (["--connect", nobody, "--serve-for", "3"], "--serve-for: only with --serve-web"),
    ]


def test_bad_live_requests_fail_in_one_line_before_the_run(tmp_path, request, monkeypatch,
                                                           capsys):
    monkeypatch.setattr(live, "_PROBE_TIMEOUT_S", 0.3)  # the silent peer: loopback answers in ms
    for flags, message in _bad(tmp_path, request):
        out = tmp_path / "run"
        assert cli.main(["simulate", "--plant", "ideal", "--out", str(out), *flags,
                         *SHORT]) == cli.EXIT_BAD_INPUT, flags
        err = capsys.readouterr().err
        assert err.startswith(f"ipms-mj simulate: error: {message}"), (flags, err)
        assert err.count("\n") == 1 and not (out / "trials.npz").exists(), flags


@pytest.mark.parametrize("command", [["batch", "--trials", "2"],  # no --rrd
                                     ["compare", "--trials", "2", "--no-rrd"]])
def test_batch_and_compare_stream_only_with_a_recording(tmp_path, command, capsys):
    url = grpc_url(HOST, free_port())
    assert cli.main([*command, "--out", str(tmp_path), "--connect", url,
                     *SHORT]) == cli.EXIT_BAD_INPUT
    assert "--connect: a live view shows the run's recording" in capsys.readouterr().err


def test_spawn_without_a_display_or_a_viewer_fails_naming_it(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    args = ["simulate", "--plant", "ideal", "--out", str(tmp_path), "--spawn", *SHORT]
    if sys.platform.startswith("linux"):
        assert cli.main(args) == cli.EXIT_BAD_INPUT
        assert "--spawn: no display" in capsys.readouterr().err
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(live, "viewer_binary", lambda: tmp_path / "no" / "rerun")
    assert cli.main(args) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.startswith("ipms-mj simulate: error: --spawn: ") and "no/rerun" in err
    assert not (tmp_path / "trials.npz").exists()


@pytest.mark.parametrize("flags", [["--serve-web", "0"], ["--serve-web", "65535"],
                                   ["--serve-web", "web"], ["--spawn", "--connect", "x"]])
def test_malformed_live_flags_are_usage_errors(tmp_path, flags, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["simulate", "--out", str(tmp_path), *flags])
    assert exit_info.value.code == cli.EXIT_BAD_INPUT
    assert flags[0] in capsys.readouterr().err.splitlines()[-1]


def test_a_viewer_that_went_away_costs_a_warning_not_the_file(tmp_path, receiver, monkeypatch):
    url, _, proc = receiver
    view = live.open_live(connect=url)  # the probe finds the receiver...
    stop(proc.pid)  # ...which is gone when the recording is sent
    monkeypatch.setattr(stream, "LIVE_FLUSH_TIMEOUT_S", 0.5)
    trials = run(make_config("trial.duration_s=1", "trial.control_rate_hz=200"))
    path = tmp_path / "r.rrd"
    start = time.monotonic()
    with pytest.raises(LiveStreamError, match="did not get the whole recording"):
        record_trials(path, trials, live=view)
    print(f"gave up after {time.monotonic() - start:.1f} s")
    assert set(scalars(path)) == {f"/{p}" for p in TrialPaths.of("", 0, trials.agent_names)
                                  .series(beam_angle=False, moment=True)}  # complete


def test_a_served_proxy_takes_the_callers_recording_id(tmp_path, monkeypatch):
    monkeypatch.setattr(live.rr, "serve_web_viewer", lambda **kwargs: None)  # as above
    view = live.open_live(serve_web=free_port(), recording_id="run-7")
    try:
        assert view.recording_id == "run-7"
        trials = run(make_config("trial.duration_s=1", "trial.control_rate_hz=200"))
        record_trials(tmp_path / "r.rrd", trials, live=view)
    finally:
        view.web.close()
    assert [e.recording_id for e in rc.RrdReader(tmp_path / "r.rrd").recordings()] == ["run-7"]
