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
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from controllers.shares import SharesError
from ipms_mj import analysis
from ipms_mj import config as config_mod
from ipms_mj.analysis.batch import FAILED_KEY
from ipms_mj.cli import analyze, batch, compare_sweep_reproduce, export, fit, plot, simulate
from ipms_mj.cli import predict as predict_cmd
from ipms_mj.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    EXIT_RUN_STOPPED,
    EXIT_TERMINATED,
    EXIT_TRIALS_FAILED,
    RECORDING_NAME,
    SUMMARY_NAME,
    InputError,
    config_args,
    end_made_dirs,
    resolve_config,
)
from ipms_mj.entry import stopped
from ipms_mj.runner import engine
from ipms_mj.store import provenance

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "EXIT_RUN_STOPPED",
           "EXIT_TERMINATED", "EXIT_TRIALS_FAILED",
           "FAILED_KEY", "RECORDING_NAME", "SUMMARY_NAME", "build_parser", "main"]


class _Version(argparse.Action):
    """``--version``: asks git for the commit only when given (not on every parse)."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(provenance.version_string())
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="ipms-mj",
        description="Inter-personal motor synergy: the collaboration control model on ideal "
                    "double integrators and on a MuJoCo seesaw apparatus.")
    parser.add_argument("--version", action=_Version, nargs=0,
                        help="print the package version (and git commit) and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    cfg = sub.add_parser("config", help="show the resolved configuration",
                         description="Configuration tools.")
    cfg_sub = cfg.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    show = cfg_sub.add_parser("show", help="print the fully resolved config as TOML",
                              description="Print the fully resolved config as TOML; the output "
                                          "loads back with --config.")
    config_args(show)
    simulate.simulate_parser(sub)
    batch.batch_parser(sub)
    analyze.add_parser(sub)
    export.add_parser(sub)
    plot.add_parser(sub)
    compare_sweep_reproduce.add_parsers(sub)
    predict_cmd.add_parser(sub)
    fit.add_parsers(sub)
    return parser


_COMMANDS = {"simulate": simulate.simulate, "batch": batch.batch, "analyze": analyze.analyze,
             "compare": compare_sweep_reproduce.run_compare,
             "sweep": compare_sweep_reproduce.run_sweep,
             "reproduce": compare_sweep_reproduce.run_reproduce,
             "export": export.export, "plot": plot.plot,
             "predict": predict_cmd.predict, "fit-trial": fit.run_fit_trial,
             "fit": fit.run_fit}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ipms-mj`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # for run.json
    try:
        if args.command == "config":
            sys.stdout.write(resolve_config(args).to_toml())
            return 0
        return _COMMANDS[args.command](args)
    except (InputError, config_mod.ConfigError, analysis.AnalysisError, SharesError,
            engine.ClusterError) as err:
        end_made_dirs(remove=True)
        print(f"ipms-mj {args.command}: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # stdout closed early (e.g. piped into head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except KeyboardInterrupt as err:  # Ctrl-C, or SIGTERM under the console script
        what, code = stopped(err)
        print(f"\nipms-mj {args.command}: {what}; files already written are complete, "
              "none is half-written (a sweep or a batch resumes with --resume)", file=sys.stderr)
        return code
    finally:
        end_made_dirs(remove=False)  # a run's directories are its own once it ran
