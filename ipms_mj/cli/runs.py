"""``ipms-mj simulate``, and what it shares with ``batch``: run.json, summary.json, exit status."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

from ipms_mj import analysis, provenance
from ipms_mj import config as config_mod
from ipms_mj.atomic import write_json
from ipms_mj.batch_summary import FAILED_KEY, summarize_trials
from ipms_mj.cli import outdir, runinfo
from ipms_mj.cli.common import (
    EXIT_TRIALS_FAILED,
    RECORDING_NAME,
    SUMMARY_NAME,
    ProgressBar,
    default_rrd,
    recorded_run_args,
    resolve_config,
    run_args,
    write_recording,
)
from ipms_mj.cli.live import live_args, live_view, serve_live
from ipms_mj.runner import Plant, run


def simulate_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``simulate``."""
    sim = sub.add_parser("simulate", help="run one trial (default: on the apparatus)",
                         description="Run one trial, by default on the MuJoCo apparatus, and "
                                     f"write DIR/trials.npz, DIR/run.json, DIR/{SUMMARY_NAME} "
                                     f"and a Rerun recording, DIR/{RECORDING_NAME}.")
    recorded_run_args(sim)
    live_args(sim)
    run_args(sim, default_out="runs/simulate", default_plant=Plant.APPARATUS)
    outdir.add_overwrite(sim)


def write_summary(out: Path, summarize: Callable[[], dict], *, command: str = "batch",
                  run_id: str | None = None) -> None:
    """Write ``summary.json`` (with the run's ``run_id``) and print what it left out and why.

    Args:
      out: the run's directory.
      summarize: makes the summary dict (`batch_summary.summarize_trials` or
        its streaming form); an AnalysisError it raises is printed, not raised.
      command: the command's name, for messages.
      run_id: the run's id.
    """
    path = out / SUMMARY_NAME
    try:
        summary = {"run_id": run_id, **summarize()}
    except analysis.AnalysisError as err:
        path.unlink(missing_ok=True)  # never leave a summary of another run beside the trials
        print(f"ipms-mj {command}: {SUMMARY_NAME} not written: {err}", file=sys.stderr)
        return
    write_json(path, summary)
    print(f"summary of {summary['n_trials']} trial(s) -> {path}")
    outliers = summary["trials"]["outliers"]
    verb = "dropped" if outliers["dropped"] else "kept"
    for reason in outliers["reasons"]:
        print(f"  outlier, {verb}: {reason}")
    if summary[FAILED_KEY]:
        print(f"  left out {len(summary[FAILED_KEY])} failed trial(s): {summary[FAILED_KEY]}")


def write_run_json(out: Path, cfg: config_mod.Config, args: argparse.Namespace, *,
                   n_trials: int, failures: dict[int, str], wall_s: float,
                   extra: dict | None = None) -> None:
    """Write ``run.json``: the run's id, command, plant, seed, trials, failures, provenance."""
    write_json(out / "run.json", {
        "run_id": args.run_id,
        "command": args.command,
        "plant": args.plant.value,
        "preset": runinfo.preset_used(args),
        "seed": args.seed,
        "n_trials": n_trials,
        "wall_time_s": wall_s,
        "failed_trials": {str(k): v for k, v in sorted(failures.items())},
        **(extra or {}),
        "versions": provenance.versions(),
        **runinfo.run_record(args),
        "config": cfg.to_dict(),
    })


def exit_status(failures: dict[int, str], ntrial: int) -> int:
    """Print the failed trials' messages (stderr); EXIT_TRIALS_FAILED if there were any."""
    for message in failures.values():
        print(f"failed: {message}", file=sys.stderr)
    if failures:
        print(f"{len(failures)} of {ntrial} trials failed; the others were written",
              file=sys.stderr)
        return EXIT_TRIALS_FAILED
    return 0


def run_progress(cfg: config_mod.Config, args: argparse.Namespace, ntrial: int) -> ProgressBar:
    """A progress bar over the whole run: simulation, then writing and the summary."""
    steps = ntrial * cfg.trial.nstep
    return ProgressBar(round(steps * (1 + runinfo.WRITE_UNITS_PER_STEP)),
                       f"{args.plant.value} x{ntrial}")


def simulate(args: argparse.Namespace) -> int:
    """Run ``simulate``: one trial, its files, summary and recording."""
    cfg = resolve_config(args)
    cfg.analysis.check_trials(cfg.trial)  # summary.json is written after the simulation
    out = runinfo.start(args)
    rrd = default_rrd(args, out)
    live = live_view(args, rrd)
    progress = run_progress(cfg, args, 1)
    start = time.perf_counter()
    trials = run(cfg, ntrial=1, seed=args.seed, plant=args.plant, chunk_size=1,
                 threads=args.threads, progress=progress)
    wall_s = time.perf_counter() - start
    trials.save(out / "trials.npz")
    progress(round(trials.t.size * runinfo.WRITE_UNITS_PER_STEP * runinfo.SAVE_SHARE))
    write_run_json(out, cfg, args, n_trials=trials.ntrial, failures=trials.failures,
                   wall_s=wall_s)
    print(f"{trials.ntrial} trial(s) x {trials.t[-1]:g} s in {wall_s:.2f} s -> "
          f"{out / 'trials.npz'}, {out / 'run.json'}")
    write_summary(out, lambda: summarize_trials(trials, cfg), command="simulate",
                  run_id=args.run_id)
    if rrd is not None:
        write_recording(rrd, trials, cfg, tuple(trials.trial_index.tolist()),
                        run_id=args.run_id, live=live)
    progress.finish()
    serve_live(live, args)
    return exit_status(trials.failures, trials.ntrial)
