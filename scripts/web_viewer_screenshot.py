#!/usr/bin/env python
"""Screenshot a page (Rerun's web viewer) in headless Chromium: a manual check, not a CI test.

    .venv/bin/python scripts/web_viewer_screenshot.py URL OUT.png [--wait 25]
        [--width 1280 --height 720]

Needs Debian's chromium (``apt-get install -y chromium``); CI does not. The
wasm viewer takes seconds to load, which Chromium's own ``--screenshot`` does
not wait for (it shoots at the load event, and ``--virtual-time-budget`` does
not wait for the wasm either), so the page is driven over the DevTools
protocol on a pipe (``--remote-debugging-pipe``: file descriptors 3 and 4,
messages ending in NUL; no extra package): open the page, wait `--wait`
seconds, capture. Chromium runs with a new empty profile and without GPU;
it renders WebGL with its software rasteriser. It is stopped whatever happens.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

try:
    from ipms_mj.atomic import atomic_open
except ModuleNotFoundError as err:  # run by the shebang's Python, not the venv's
    if err.name != "ipms_mj":
        raise
    print(f"{sys.argv[0]}: ipms-mj is not installed in {sys.executable}; run it with the "
          f"Python it is installed in: .venv/bin/python scripts/web_viewer_screenshot.py ... "
          "(scripts/setup.sh makes .venv)", file=sys.stderr)
    sys.exit(2)

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--remote-debugging-pipe"]


class DevTools:
    """Commands to Chromium over its debugging pipe, one at a time."""

    def __init__(self, commands: int, replies: int):
        self._out, self._in, self._id, self._buffer = commands, replies, 0, b""

    def call(self, method: str, session: str | None = None, **params) -> dict:
        self._id += 1
        message = {"id": self._id, "method": method, "params": params}
        if session is not None:
            message["sessionId"] = session
        os.write(self._out, json.dumps(message).encode() + b"\0")
        while True:
            while b"\0" not in self._buffer:
                chunk = os.read(self._in, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed its debugging pipe")
                self._buffer += chunk
            raw, self._buffer = self._buffer.split(b"\0", 1)
            reply = json.loads(raw)
            if reply.get("id") == self._id:  # events (no id) are skipped
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("url")
    parser.add_argument("out")
    parser.add_argument("--wait", type=float, default=25.0, help="seconds before the shot")
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=720)
    args = parser.parse_args()
    chromium = shutil.which("chromium")
    if chromium is None:
        print("no chromium on PATH (Debian: apt-get install -y chromium)", file=sys.stderr)
        return 2
    commands_r, commands_w = os.pipe()
    replies_r, replies_w = os.pipe()

    with tempfile.TemporaryDirectory(prefix="chromium_profile_") as profile:
        command = [chromium, *FLAGS, f"--user-data-dir={profile}",
                   f"--window-size={args.width},{args.height}"]
        # chromium reads commands on fd 3 and writes replies on fd 4: the shell puts them there
        proc = subprocess.Popen(
            ["/bin/sh", "-c", f'exec "$@" 3<&{commands_r} 4>&{replies_w}', "sh", *command],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            pass_fds=(commands_r, replies_w), start_new_session=True)
        os.close(commands_r)
        os.close(replies_w)
        try:
            tools = DevTools(commands_w, replies_r)
            target = tools.call("Target.createTarget", url="about:blank")["targetId"]
            session = tools.call("Target.attachToTarget", targetId=target,
                                 flatten=True)["sessionId"]
            tools.call("Emulation.setDeviceMetricsOverride", session, width=args.width,
                       height=args.height, deviceScaleFactor=1, mobile=False)
            tools.call("Page.navigate", session, url=args.url)
            time.sleep(args.wait)
            png = base64.b64decode(tools.call("Page.captureScreenshot", session,
                                              format="png")["data"])
        finally:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    with atomic_open(args.out, "wb") as handle:
        handle.write(png)
    print(f"{len(png)} bytes -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
