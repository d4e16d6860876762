#!/usr/bin/env python
"""Screenshot of a Rerun recording at a given sim time, by the bundled viewer run headless.

Usage: .venv/bin/python scripts/screenshot.py RECORDING --time T --out PNG [--width W --height H]

Needs a Vulkan driver (on a machine without a GPU, Mesa's lavapipe: run
scripts/ci_system_deps.sh); no X server. See docs/recording.md.
"""

from __future__ import annotations

import argparse
import sys

try:
    from ipms_mj.record.viewer import screenshot
except ModuleNotFoundError as err:  # run by the shebang's Python, not the venv's
    if err.name != "ipms_mj":
        raise
    print(f"{sys.argv[0]}: ipms-mj is not installed in {sys.executable}; run it with the "
          f"Python it is installed in: .venv/bin/python scripts/screenshot.py ... "
          "(scripts/setup.sh makes .venv)", file=sys.stderr)
    sys.exit(2)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording", help="the .rrd file")
    parser.add_argument("--time", type=float, required=True, help="sim_time of the cursor, s")
    parser.add_argument("--out", required=True, help="the PNG to write")
    parser.add_argument("--width", type=int, default=1280, help="px (default 1280)")
    parser.add_argument("--height", type=int, default=720, help="px (default 720)")
    parser.add_argument("--timeout", type=float, default=120.0, help="give up after, s")
    args = parser.parse_args(argv)
    if args.width <= 0 or args.height <= 0:
        parser.error(f"--width and --height must be > 0, got {args.width}x{args.height}")
    try:
        out = screenshot(args.recording, args.out, time_s=args.time, width=args.width,
                         height=args.height, timeout_s=args.timeout)
    except (ValueError, RuntimeError) as err:
        print(f"screenshot: {err}", file=sys.stderr)
        return 1
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
