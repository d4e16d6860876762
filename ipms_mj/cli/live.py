"""Live views on the command line: --spawn, --connect, --serve-web, --serve-for.

The flags are checked and the view is started before the run (`live_view`),
the recording streams to it (`common.write_recording(live=)`), and a served
web viewer stays up afterwards (`serve_live`); docs/recording.md, live views.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ipms_mj.cli.common import InputError, nonnegative_float

if TYPE_CHECKING:  # ipms_mj.record imports rerun (slow): only when recording
    from ipms_mj.record import LiveView


def port(text: str) -> int:
    """Argument type: a TCP port for a server and the next one, 1 .. 65534."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a port 1 .. 65534, got {text!r}") from None
    if not 1 <= value <= 65534:
        raise argparse.ArgumentTypeError(f"must be a port 1 .. 65534 (PORT + 1 serves the "
                                         f"data), got {value}")
    return value


def live_args(parser: argparse.ArgumentParser) -> None:
    """Add --spawn, --connect, --serve-web and --serve-for (docs/recording.md, live views)."""
    group = parser.add_argument_group("live view of the recording, besides its file")
    live = group.add_mutually_exclusive_group()
    live.add_argument("--spawn", action="store_true",
                      help="stream it to a Rerun viewer started on this machine (needs a display)")
    live.add_argument("--connect", metavar="URL",
                      help="stream it to a Rerun viewer already running at URL, e.g. "
                           "rerun+http://127.0.0.1:9876/proxy (through an ssh tunnel, say)")
    live.add_argument("--serve-web", type=port, metavar="PORT",
                      help="serve Rerun's web viewer on PORT and the data on 127.0.0.1:PORT+1, "
                           "and keep serving after the run until Ctrl-C (or --serve-for)")
    group.add_argument("--serve-for", type=nonnegative_float, metavar="SECONDS",
                       help="with --serve-web: stop serving SECONDS after the recording is "
                            "written (default: at Ctrl-C)")


def live_view(args: argparse.Namespace, rrd: Path | None) -> LiveView | None:
    """Check and start the live view asked for, before the run; None without one.

    Raises:
      InputError: naming the flag, if the view cannot be started, or the run
        writes no recording (`rrd` None) to show.
    """
    flag = ("--spawn" if args.spawn else "--connect" if args.connect is not None
            else "--serve-web" if args.serve_web is not None else None)
    if flag is None:
        if args.serve_for is not None:
            raise InputError("--serve-for: give --serve-web PORT too")
        return None
    if rrd is None:
        raise InputError(f"{flag}: a live view shows the run's recording, and this run writes "
                         "none (drop --no-rrd; batch: give --rrd PATH)")
    if args.serve_for is not None and args.serve_web is None:
        raise InputError(f"--serve-for: only with --serve-web, not {flag}")
    from ipms_mj import record  # noqa: PLC0415 (rerun's import is slow: only when recording)

    try:
        view = record.open_live(spawn=args.spawn, connect=args.connect,
                                serve_web=args.serve_web,
                                recording_id=getattr(args, "run_id", None))
    except ValueError as err:
        raise InputError(str(err)) from None
    if view.web is not None:
        print(f"web viewer (the recording appears when the run is done): {view.web.page_url}",
              flush=True)
    else:
        print(f"live view: the recording is also streamed to {view.urls[0]}", flush=True)
    return view


def serve_live(view: LiveView | None, args: argparse.Namespace) -> None:
    """After the recording: keep a served web viewer up for --serve-for s or until Ctrl-C."""
    if view is None or view.web is None:
        return
    until = "Ctrl-C" if args.serve_for is None else f"{args.serve_for:g} s have passed"
    print(f"serving the recording at {view.web.page_url} until {until}", flush=True)
    view.web.serve(args.serve_for)
    view.web.close()
    print("stopped serving", flush=True)
