"""The ``ipms-mj`` command line: argument parsing, progress and printing.

Commands: ``config show``; ``simulate`` (one trial, on the apparatus by
default, with its summary and a Rerun recording); ``batch`` (many trials and
their ``summary.json``; a recording with ``--rrd``); ``analyze`` (the analyses
of docs/analysis.md on a force file); ``export`` (a run's trials as CSV or
.mat) and ``plot`` (a PNG of a run's batch); ``compare``, ``sweep`` and ``reproduce``
(the ideal plant against the apparatus, docs/compare.md); ``predict`` (the
expected summary numbers of an ideal batch and their sampling SDs, from the
model's exact moments, docs/theory.md); ``fit-trial`` (zeta, wn, eta and the
shares of one trial, with the paper's Table I) and ``fit`` (study-level
parameters from the data's moments, docs/fit.md).

Exit status: 0 success; 1 a run stopped by the file system (a full disk: the
chunks of trials.zarr already written are kept, ``batch --resume`` finishes
it); 2 bad input, reported in one line before any long
work (nothing was simulated or analysed); 3 the run finished but some trials
failed (their messages are printed and stored in ``run.json``; the other
trials' results are written); 130 interrupted (Ctrl-C), 143 terminated
(SIGTERM): every file written is complete, none half-written.

The parser is built from light modules (`ipms_mj.cli.parser`); a command's
module, and MuJoCo, numba or SciPy with it, is imported only to run it.
"""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable, Sequence
from typing import Any

from ipms_mj.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_RUN_STOPPED,
    EXIT_TERMINATED,
    EXIT_TRIALS_FAILED,
    RECORDING_NAME,
    SUMMARY_NAME,
    InputError,
    end_made_dirs,
    resolve_config,
)
from ipms_mj.cli.parser import build_parser
from ipms_mj.entry import stopped

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_RUN_STOPPED",
           "EXIT_TERMINATED", "EXIT_TRIALS_FAILED",
           "FAILED_KEY", "RECORDING_NAME", "SUMMARY_NAME", "build_parser", "main"]

_COMMANDS = {"simulate": ("simulate", "simulate"), "batch": ("batch", "batch"),
             "analyze": ("analyze", "analyze"),
             "compare": ("compare_sweep_reproduce", "run_compare"),
             "sweep": ("compare_sweep_reproduce", "run_sweep"),
             "reproduce": ("compare_sweep_reproduce", "run_reproduce"),
             "export": ("export", "export"), "plot": ("plot", "plot"),
             "predict": ("predict", "predict"), "fit-trial": ("fit", "run_fit_trial"),
             "fit": ("fit", "run_fit")}
"""Each command's module in this package and the function that runs it."""


def __getattr__(name: str) -> Any:
    """``FAILED_KEY`` (`ipms_mj.analysis.batch.FAILED_KEY`), imported on first use (PEP 562)."""
    if name == "FAILED_KEY":
        from ipms_mj.analysis.batch import FAILED_KEY  # noqa: PLC0415 (SciPy: on use)

        return FAILED_KEY
    raise AttributeError(f"module 'ipms_mj.cli' has no attribute {name!r}")


def _bad_input() -> tuple[type[Exception], ...]:
    """The exceptions that mean bad input (exit 2), imported once one is being matched."""
    from controllers.shares import SharesError  # noqa: PLC0415 (SciPy: a command ran)
    from ipms_mj import analysis  # noqa: PLC0415
    from ipms_mj import config as config_mod  # noqa: PLC0415
    from ipms_mj.runner import engine  # noqa: PLC0415

    return (InputError, config_mod.ConfigError, analysis.AnalysisError, SharesError,
            engine.ClusterError)


def _config_show(args) -> int:
    """Run ``config show``: print the resolved config as TOML."""
    sys.stdout.write(resolve_config(args).to_toml())
    return 0


def _command(name: str) -> Callable[[Any], int]:
    """The function that runs command `name`, its module imported (MuJoCo, numba, SciPy...)."""
    if name == "config":
        return _config_show
    module, function = _COMMANDS[name]
    return getattr(importlib.import_module(f"ipms_mj.cli.{module}"), function)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ipms-mj`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # for run.json
    command = _command(args.command)  # still start-up (`ipms_mj.entry`): nothing runs yet
    try:
        return command(args)
    except KeyboardInterrupt as err:  # Ctrl-C, or SIGTERM under the console script
        what, code = stopped(err)
        print(f"\nipms-mj {args.command}: {what}; files already written are complete, "
              "none is half-written (a sweep or a batch resumes with --resume)", file=sys.stderr)
        return code
    except BrokenPipeError:  # stdout closed early (e.g. piped into head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except _bad_input() as err:  # matched only after the two above, which need no import
        end_made_dirs(remove=True)
        print(f"ipms-mj {args.command}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        end_made_dirs(remove=False)  # a run's directories are its own once it ran
