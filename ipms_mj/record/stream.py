"""Where a recording goes: a writability check, an atomic ``.rrd`` file sink, live viewers.

The stream writes to a hidden temporary file beside the target,
``.<name>.<random>.rrd.tmp``, through rerun's own file sink (its encoder runs
on a background thread while Python logs; writing the bytes of a memory
recording afterwards measured ~1.5x slower). Only once the stream is flushed,
closed (footer written) and synced is the file renamed over the target, so a
reader finds the complete file or none; an exception removes the temporary
file, a kill leaves only the hidden temporary file. Live viewers
(`ipms_mj.record.live`) are further sinks of the same stream, given as gRPC
URLs: they get what the file gets, as it is logged.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

from ipms_mj.atomic import publish

APPLICATION_ID = "ipms_mj"
"""Rerun application id of every recording (the viewer keys blueprints on it)."""

LIVE_FLUSH_TIMEOUT_S = 10.0
"""How long the end of a recording waits for its live viewers to take the data, s."""


class LiveStreamError(RuntimeError):
    """A live viewer did not get the whole recording; raised once the file is complete."""


def check_writable(path: str | os.PathLike[str]) -> Path:
    """Fail fast unless a recording can be written at `path`.

    Creates and removes a probe file in the target directory, so a read-only
    file system or missing permissions are caught as well as a missing
    directory.

    Args:
      path: the ``.rrd`` file to write.

    Returns:
      `path` as a `Path`.

    Raises:
      ValueError: naming `path`, if its directory does not exist or is not
        writable, or `path` is a directory.
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"cannot write a recording to {path}: it is a directory")
    if not path.parent.exists():
        raise ValueError(f"cannot write a recording to {path}: directory {path.parent} "
                         "does not exist")
    if not path.parent.is_dir():
        raise ValueError(f"cannot write a recording to {path}: {path.parent} is not a directory")
    try:
        fd, probe = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".probe")
    except OSError as err:
        raise ValueError(f"cannot write a recording to {path}: {err.strerror}") from err
    os.close(fd)
    os.unlink(probe)
    return path


@contextlib.contextmanager
def atomic_recording(path: Path, *, blueprint: rrb.Blueprint, recording_id: str | None,
                     live_urls: Sequence[str] = ()) -> Iterator[rr.RecordingStream]:
    """A recording stream that becomes the file `path` when the block ends cleanly.

    Only ``sim_time`` is a timeline: the automatic ``log_time`` and
    ``log_tick`` are switched off.

    Args:
      path: the final ``.rrd`` file.
      blueprint: saved in the file as the default blueprint (and sent to the
        live viewers as theirs).
      recording_id: rerun recording id (None: a fresh random one). Files of
        the same id open as one recording. A given id is also stored as the
        recording property ``ipms_mj`` ``run_id`` (a run passes its run id).
      live_urls: gRPC URLs of viewers (or proxies) that get the stream too.

    Yields:
      The stream to log to.

    Raises:
      LiveStreamError: after the file is complete, if a live viewer did not
        take the data within `LIVE_FLUSH_TIMEOUT_S`.
    """
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    lost = None
    try:
        rec.set_sinks(rr.FileSink(tmp), *(rr.GrpcSink(url) for url in live_urls),
                      default_blueprint=blueprint)
        if recording_id is not None:
            rec.send_property("ipms_mj", rr.AnyValues(run_id=recording_id))
        yield rec
        try:
            rec.flush(timeout_sec=LIVE_FLUSH_TIMEOUT_S if live_urls else 1e38)
        except RuntimeError as err:  # a viewer that went away; the file gets all at disconnect
            if not live_urls:
                raise
            lost = LiveStreamError(f"the live viewer did not get the whole recording: {err}")
        rec.disconnect()
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        publish(tmp, path)
    except BaseException:
        rec.disconnect()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    if lost is not None:
        raise lost
