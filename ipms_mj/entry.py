"""The ``ipms-mj`` console script: signals and start-up, before any heavy import.

Parsing a command line is quick, but a command's modules pull in MuJoCo,
numba and SciPy (about a second) before it runs; a Ctrl-C in that second,
or a SIGTERM at any time (what a cluster's time limit sends), must end the
program with one line and its exit code, never a traceback. This module
imports only the standard library.
"""

from __future__ import annotations

import signal
import sys

EXIT_INTERRUPTED = 130
"""Exit status after Ctrl-C (128 + SIGINT)."""
EXIT_TERMINATED = 143
"""Exit status after SIGTERM (128 + SIGTERM)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised as a KeyboardInterrupt so that Ctrl-C's clean-up runs for it too.

    Every atomic write (`ipms_mj.atomic`, the recording's sink) removes its
    temporary file on any exception, so a terminated run leaves complete
    files only.
    """


def _on_sigterm(signum, frame) -> None:  # noqa: ARG001 (the signal module's signature)
    raise Terminated


def stopped(err: KeyboardInterrupt) -> tuple[str, int]:
    """What stopped the program and its exit status: Ctrl-C (130) or SIGTERM (143)."""
    if isinstance(err, Terminated):
        return "terminated (SIGTERM)", EXIT_TERMINATED
    return "interrupted", EXIT_INTERRUPTED


def handle_sigterm() -> signal.Handlers | None:
    """Make SIGTERM raise `Terminated` from now on; returns the handler it replaces."""
    return signal.signal(signal.SIGTERM, _on_sigterm)


def main() -> int:
    """Entry point of the ``ipms-mj`` console script: `ipms_mj.cli.main` with signals handled."""
    handle_sigterm()
    try:
        from ipms_mj.cli import main as cli_main  # noqa: PLC0415 (heavy: after the handler)

        return cli_main()
    except KeyboardInterrupt as err:  # before the command's own handler (start-up)
        what, code = stopped(err)
        print(f"\nipms-mj: {what} during start-up; nothing was written", file=sys.stderr)
        return code


if __name__ == "__main__":
    sys.exit(main())
