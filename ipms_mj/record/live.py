"""Live views of a recording besides its file: a viewer spawned here, one elsewhere, a web viewer.

`open_live` checks the request and starts what it needs before the
simulation, so that a bad URL, a taken port or a missing viewer fails first
(ValueError naming the command-line flag). It returns a `LiveView`, which
`record_plants(live=)` streams the recording to besides the file: gRPC URLs,
and for ``--serve-web`` the servers to keep running (`WebViewer.serve`).

- spawn: `rerun.spawn` starts the viewer bundled with rerun-sdk on this
  machine, listening on 127.0.0.1:`SPAWN_PORT` (a viewer already listening
  there is reused, as rerun does); it needs a display.
- connect: a viewer (or ``rerun --serve-grpc`` proxy) already listening at a
  ``rerun+http://HOST:PORT/proxy`` URL, e.g. through an ssh tunnel to the
  researcher's desktop; the peer is probed first (`_problem`).
- serve-web: this process hosts a gRPC proxy on 127.0.0.1:PORT+1
  (`rerun.GrpcServerSink`, which buffers what it receives for viewers that
  connect later) and rerun's web viewer on PORT (`rerun.serve_web_viewer`;
  rerun binds it on every interface, the data stays on loopback). The
  servers belong to their own recording stream, so they outlive the
  recording's stream, which is closed to finish the file.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import socket
import sys
import time
import urllib.parse
import uuid

import rerun as rr
import rerun.blueprint as rrb

from ipms_mj.record.stream import APPLICATION_ID
from ipms_mj.record.viewer import HOST, grpc_url, viewer_binary

SPAWN_PORT = 9876
"""Port of the viewer `--spawn` starts (or reuses): rerun's default."""

_SCHEMES = ("rerun", "rerun+http", "rerun+https")
_PROBE_TIMEOUT_S = 3.0
_H2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])
"""A client's HTTP/2 connection preface and an empty SETTINGS frame (RFC 9113, 3.4)."""


def _problem(host: str, port: int, *, tls: bool = False) -> str | None:
    """What keeps a recording from being streamed to `host`:`port`; None if nothing.

    A viewer or proxy is a gRPC server: over plain TCP it answers the HTTP/2
    preface with a SETTINGS frame. A peer that accepts but stays silent is
    refused too: rerun 0.41's gRPC sink waited for one without end (> 200 s
    measured) when the stream closed, and so did the file's completion.
    With TLS only the connection is tried.
    """
    try:
        with socket.create_connection((host, port), timeout=_PROBE_TIMEOUT_S) as sock:
            if tls:
                return None
            sock.sendall(_H2_PREFACE)
            head = b""
            while len(head) < 9:  # a frame header
                chunk = sock.recv(9 - len(head))
                if not chunk:
                    break
                head += chunk
    except TimeoutError:
        return f"{host}:{port} does not answer as a Rerun viewer (no gRPC reply)"
    except OSError as err:
        return f"no viewer is listening at {host}:{port} ({err.strerror or err})"
    if len(head) < 9 or head[3] != 4:
        return f"{host}:{port} does not answer as a Rerun viewer (no gRPC reply)"
    return None


def check_connect_url(url: str) -> str:
    """`url`, once it is a viewer's gRPC URL and a gRPC server answers there.

    Raises:
      ValueError: naming ``--connect``, if `url` is not
        ``rerun+http://HOST:PORT/proxy`` (or ``rerun://``, ``rerun+https://``)
        with an explicit port, nothing accepts connections at HOST:PORT, or
        (``rerun+http``) the peer does not answer as an HTTP/2 server.
    """
    form = "rerun+http://HOST:PORT/proxy, e.g. rerun+http://127.0.0.1:9876/proxy"
    parts = urllib.parse.urlsplit(url)
    try:
        port = parts.port
    except ValueError:
        port = None
    if (parts.scheme not in _SCHEMES or not parts.hostname or port is None or port < 1
            or parts.path != "/proxy" or parts.query or parts.fragment):
        raise ValueError(f"--connect: expected {form}, got {url!r}")
    problem = _problem(parts.hostname, port, tls=parts.scheme != "rerun+http")
    if problem is not None:
        raise ValueError(f"--connect {url}: {problem}; start one there with 'rerun', or open "
                         "the ssh tunnel first")
    return url


def _check_free(port: int, host: str, what: str) -> None:
    """Raise ValueError naming ``--serve-web`` unless `port` can be bound on `host`."""
    with socket.socket() as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as rerun's servers bind
        try:
            sock.bind((host, port))
        except OSError as err:
            raise ValueError(f"--serve-web: port {port} ({what}) cannot be used on {host}: "
                             f"{err.strerror}") from None


def _check_display() -> None:
    """Raise ValueError naming ``--spawn`` when a Linux machine has no display."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        raise ValueError("--spawn: no display (DISPLAY and WAYLAND_DISPLAY are unset); on a "
                         "headless machine use --serve-web PORT or --connect URL")


def spawn_viewer() -> str:
    """Start the bundled viewer on 127.0.0.1:`SPAWN_PORT` (or reuse one there); its URL.

    Raises:
      ValueError: naming ``--spawn``, if there is no display, no viewer
        binary, or the viewer does not start listening.
    """
    _check_display()
    stream = rr.RecordingStream(APPLICATION_ID, send_properties=False)  # spawn needs one
    try:
        rr.spawn(port=SPAWN_PORT, connect=False, hide_welcome_screen=True,
                 executable_path=str(viewer_binary()), recording=stream)
    except RuntimeError as err:
        raise ValueError(f"--spawn: {err}") from None
    problem = _problem(HOST, SPAWN_PORT)
    if problem is not None:
        raise ValueError(f"--spawn: the viewer did not start: {problem} (its messages, if "
                         "any, are above)")
    return grpc_url(HOST, SPAWN_PORT)


class WebViewer:
    """Rerun's web viewer on `port` and a gRPC proxy on 127.0.0.1:`port` + 1, in this process.

    Attributes:
      port: the web viewer's HTTP port.
      grpc_url: the proxy's URL, where the recording is streamed.
      page_url: the address to open in a browser.
      recording_id: the rerun recording id the streamed recording must have.
    """

    def __init__(self, port: int, recording_id: str | None = None):
        """Check both ports, then start both servers.

        Args:
          port: the web viewer's HTTP port; the data are served on `port` + 1.
          recording_id: the id the recording will have (None: a fresh one,
            which `record_plants(live=)` then gives the recording).

        Raises:
          ValueError: naming ``--serve-web``, if `port` is not in 1 .. 65534
            or either port cannot be bound.
        """
        if not 1 <= port <= 65534:
            raise ValueError(f"--serve-web: PORT must be in 1 .. 65534 (PORT + 1 serves the "
                             f"data), got {port}")
        _check_free(port, "0.0.0.0", "the web viewer")  # noqa: S104 (where rerun binds it)
        _check_free(port + 1, HOST, "the viewer's data, PORT + 1")
        self.port = port
        # The proxy announces its stream's recording: it must be the recording's own id, or
        # viewers list an empty recording beside it. This stream logs nothing itself.
        self.recording_id = recording_id or uuid.uuid4().hex
        self._stream = rr.RecordingStream(APPLICATION_ID, recording_id=self.recording_id,
                                          send_properties=False)
        sink = rr.GrpcServerSink(bind_ip=HOST, port=port + 1)
        try:
            self._stream.set_sinks(sink)
            rr.serve_web_viewer(web_port=port, open_browser=False)
        except RuntimeError as err:
            self.close()
            raise ValueError(f"--serve-web {port}: {err}") from None
        self.grpc_url = sink.uri
        self.page_url = (f"http://{HOST}:{port}/?url="
                         f"{urllib.parse.quote(self.grpc_url, safe='')}")

    def activate(self, blueprint: rrb.Blueprint) -> None:
        """Make `blueprint` the active one of viewers that connect later.

        Seen with rerun 0.41: a web viewer that connected to the proxy after
        the recording had been streamed laid it out by rerun's heuristics, the
        recording's default blueprint not made active. Sent as active by the
        proxy's own stream (the file is not touched), it is.
        """
        self._stream.send_blueprint(blueprint, make_active=True, make_default=True)

    def serve(self, seconds: float | None) -> None:
        """Keep serving for `seconds` (None: until Ctrl-C); Ctrl-C ends it early."""
        end = None if seconds is None else time.monotonic() + seconds
        with contextlib.suppress(KeyboardInterrupt):
            while end is None or (left := end - time.monotonic()) > 0:
                time.sleep(0.2 if end is None else min(0.2, left))

    def close(self) -> None:
        """Stop the gRPC proxy (the web page's server stops with the process)."""
        self._stream.disconnect()


@dataclasses.dataclass
class LiveView:
    """Where a recording is shown while it is written.

    Attributes:
      urls: gRPC URLs to stream the recording to.
      web: the web viewer being served, or None.
    """

    urls: tuple[str, ...]
    web: WebViewer | None = None

    @property
    def recording_id(self) -> str | None:
        """The rerun recording id the recording must have (None: any)."""
        return None if self.web is None else self.web.recording_id


def open_live(*, spawn: bool = False, connect: str | None = None,
              serve_web: int | None = None, recording_id: str | None = None
              ) -> LiveView | None:
    """Check and start the live view asked for (at most one); None when none is.

    Args:
      spawn: start (or reuse) a viewer on this machine.
      connect: the gRPC URL of a viewer already running.
      serve_web: HTTP port of a web viewer served by this process.
      recording_id: the rerun recording id the recording will be given, if
        the caller chooses one (a served web viewer must know it first).

    Raises:
      ValueError: naming the flag (``--spawn``, ``--connect``,
        ``--serve-web``), when the request is malformed or cannot be served.
    """
    asked = [spawn, connect is not None, serve_web is not None]
    if sum(asked) > 1:
        raise ValueError("--spawn, --connect and --serve-web: give at most one")
    if spawn:
        return LiveView((spawn_viewer(),))
    if connect is not None:
        return LiveView((check_connect_url(connect),))
    if serve_web is not None:
        web = WebViewer(serve_web, recording_id)
        return LiveView((web.grpc_url,), web)
    return None
