"""Screenshots of a recording by the viewer bundled with rerun-sdk, headless.

The viewer runs as ``rerun --headless`` (an offscreen egui harness; no X
server or window is needed), bound to 127.0.0.1 on a free port, rendering
with whatever Vulkan driver is present: on a machine without a GPU, Mesa's
software rasteriser lavapipe (Debian: mesa-vulkan-drivers, libvulkan1; the
binary itself links libudev1). It is driven over gRPC with
`rerun.experimental.ViewerClient`: open the file, wait for it to load, move
the time cursor, then take screenshots until two in a row are identical (the
first frames still fit plot ranges and fade start-up notifications), and
write the last one. The viewer is stopped (its process group, SIGTERM then
SIGKILL) whatever happens.
"""

from __future__ import annotations

import contextlib
import ctypes.util
import glob
import os
import signal
import socket
import struct
import subprocess
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import rerun_cli
from rerun.experimental import ViewerClient

from ipms_mj.atomic import atomic_open
from ipms_mj.record.timeline import SIM_TIME

HOST = "127.0.0.1"
"""The loopback address every viewer and server of ipms-mj binds to."""
_POLL_S = 0.1
_MAX_SHOTS = 40
_STOP_TIMEOUT_S = 5.0
_VULKAN_ICDS = ("/usr/share/vulkan/icd.d/*.json", "/etc/vulkan/icd.d/*.json")
"""Where Vulkan drivers register (lavapipe: lvp_icd.x86_64.json)."""


def missing_system_deps() -> list[str]:
    """What the headless viewer lacks on this machine, as Debian package names.

    Returns:
      An empty list when the Vulkan loader, a Vulkan driver and libudev are
      all present.
    """
    missing = []
    if ctypes.util.find_library("vulkan") is None:
        missing.append("libvulkan1")
    if not any(glob.glob(pattern) for pattern in _VULKAN_ICDS):
        missing.append("mesa-vulkan-drivers")
    if ctypes.util.find_library("udev") is None:
        missing.append("libudev1")
    return missing


def viewer_binary() -> Path:
    """The ``rerun`` executable bundled with rerun-sdk (found also when the venv is not on PATH)."""
    return Path(rerun_cli.__file__).parent / "rerun"


def grpc_url(host: str, port: int) -> str:
    """The gRPC URL of a viewer or proxy listening at `host`:`port`."""
    return f"rerun+http://{host}:{port}/proxy"


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind((HOST, 0))
        return sock.getsockname()[1]


def _png_size(png: bytes) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk."""
    if png[:8] != b"\x89PNG\r\n\x1a\n":
        raise RuntimeError("the viewer returned something that is not a PNG")
    return struct.unpack(">II", png[16:24])


@contextlib.contextmanager
def _headless_viewer(width: int, height: int, workdir: Path, deadline: float
                     ) -> Iterator[ViewerClient]:
    """Start a headless viewer, yield a client connected to it, and stop it."""
    port = _free_port()
    log_path = workdir / "viewer.log"
    env = dict(os.environ, RERUN_APP_ONLY="true", XDG_RUNTIME_DIR=str(workdir))
    env.setdefault("RUST_LOG", "error")  # fewer start-up notifications over the views
    command = [str(viewer_binary()), "--headless",
               "--bind", HOST, "--port", str(port), "--window-size", f"{width}x{height}",
               "--hide-welcome-screen"]
    with open(log_path, "wb") as log:
        proc = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=log,
                                stderr=subprocess.STDOUT, env=env, start_new_session=True)
    try:
        while True:
            try:
                client = ViewerClient.connect(grpc_url(HOST, port))
                client.get_state()
                break
            except (ConnectionError, RuntimeError):
                if proc.poll() is not None or time.monotonic() > deadline:
                    tail = log_path.read_text(errors="replace")[-2000:]
                    raise RuntimeError(f"the headless viewer did not start (exit code "
                                       f"{proc.poll()}); its log ends with:\n{tail}") from None
                time.sleep(_POLL_S)
        yield client
    finally:
        _stop(proc)


def _stop(proc: subprocess.Popen) -> None:
    """Stop the viewer's process group: SIGTERM, then SIGKILL if it lingers."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(_STOP_TIMEOUT_S)
            return
        except subprocess.TimeoutExpired:
            continue


def _load(client: ViewerClient, recording: Path, time_s: float, deadline: float) -> None:
    """Open `recording`, wait until it is loaded, and put the cursor at `time_s`."""
    opened = client.open(str(recording))
    if not opened.store_ids and not opened.loading:
        errors = [entry.message for entry in client.get_logs() if entry.level == "ERROR"]
        raise ValueError(f"the viewer cannot open {recording}: "
                         f"{' / '.join(errors) or 'it holds no recording'}")
    state = client.get_state()
    while state.loading or not state.recordings:
        if time.monotonic() > deadline:
            raise RuntimeError(f"the viewer did not finish loading {recording} in time")
        time.sleep(_POLL_S)
        state = client.get_state()
    timelines = {t.name: t for r in state.recordings for t in r.timelines}
    if SIM_TIME not in timelines:
        raise ValueError(f"{recording} has no {SIM_TIME!r} timeline, only {sorted(timelines)}")
    start_s, end_s = timelines[SIM_TIME].start / 1e9, timelines[SIM_TIME].end / 1e9
    if not start_s <= time_s <= end_s:
        raise ValueError(f"--time {time_s} s is outside {recording}'s {SIM_TIME} range "
                         f"[{start_s}, {end_s}] s")
    client.set_time(SIM_TIME, duration=time_s, play_state="paused")


def _settled_screenshot(client: ViewerClient, deadline: float) -> bytes:
    """Screenshots until two in a row are identical (or time runs out); the last one."""
    previous = client.take_screenshot()
    for _ in range(_MAX_SHOTS):
        png = client.take_screenshot()
        if png == previous or time.monotonic() > deadline:
            return png
        previous = png
    return previous


def screenshot(recording: str | os.PathLike[str], out: str | os.PathLike[str], *,
               time_s: float, width: int = 1280, height: int = 720,
               timeout_s: float = 120.0) -> Path:
    """Render `recording` at `time_s` in a headless viewer and save it as PNG.

    Args:
      recording: the ``.rrd`` file.
      out: the PNG to write (atomically).
      time_s: where to put the time cursor on ``sim_time``, s.
      width: screenshot width, px.
      height: screenshot height, px.
      timeout_s: give up after this long, s.

    Returns:
      `out` as a `Path`.

    Raises:
      ValueError: if the recording does not exist, cannot be read, has no
        ``sim_time`` timeline, or `time_s` is outside it.
      RuntimeError: if the viewer cannot start or render (the message ends
        with the viewer's log, or names the missing system packages).
    """
    recording = Path(recording).resolve()
    if not recording.is_file():
        raise ValueError(f"no recording at {recording}")
    missing = missing_system_deps()
    if missing:
        raise RuntimeError(f"the headless viewer needs the Debian packages {missing} "
                           "(run scripts/ci_system_deps.sh)")
    deadline = time.monotonic() + timeout_s
    with tempfile.TemporaryDirectory(prefix="ipms_mj_viewer_") as workdir, \
            _headless_viewer(width, height, Path(workdir), deadline) as client:
        _load(client, recording, time_s, deadline)
        png = _settled_screenshot(client, deadline)
    if _png_size(png) != (width, height):
        raise RuntimeError(f"the viewer rendered {_png_size(png)}, not {(width, height)}")
    with atomic_open(out, "wb") as handle:
        handle.write(png)
    return Path(out)
