"""``ipms-mj simulate`` and ``ipms-mj batch``: runs, their files and summaries."""

from __future__ import annotations

import argparse
import sys
import time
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
    InputError,
    Progress,
    checked_rrd,
    nonnegative_int,
    positive_int,
    resolve_config,
    run_args,
    write_recording,
)
from ipms_mj.cli.live import live_args, live_view, serve_live
from ipms_mj.compare.checks import check_analysis_settings
from ipms_mj.runner import Plant, run
from ipms_mj.trials import Trials


def simulate_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``simulate``."""
    sim = sub.add_parser("simulate", help="run one trial (default: on the apparatus)",
                         description="Run one trial, by default on the MuJoCo apparatus, and "
                                     f"write DIR/trials.npz, DIR/run.json, DIR/{SUMMARY_NAME} "
                                     f"and a Rerun recording, DIR/{RECORDING_NAME}.")
    rrd = sim.add_mutually_exclusive_group()
    rrd.add_argument("--rrd", type=Path, metavar="PATH",
                     help=f"write the recording to PATH instead (default: DIR/{RECORDING_NAME})")
    rrd.add_argument("--no-rrd", action="store_true", help="write no recording")
    live_args(sim)
    run_args(sim, default_out="runs/simulate", default_plant=Plant.APPARATUS)
    outdir.add_overwrite(sim)


def batch_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``batch``."""
    batch = sub.add_parser("batch", help="run many trials",
                           description="Run a batch of trials and write DIR/trials.npz, "
                                       f"DIR/run.json and DIR/{SUMMARY_NAME} (the analyses, "
                                       "with the config's analysis section).")
    batch.add_argument("--trials", type=positive_int, default=182,
                       help="number of trials (default: %(default)s, the study's kept trials)")
    batch.add_argument("--chunk", type=positive_int, default=256,
                       help="trials simulated together (memory vs. speed; results do not "
                            "depend on it; default: %(default)s)")
    batch.add_argument("--rrd", type=Path, metavar="PATH",
                       help="also write a Rerun recording of some trials to PATH")
    batch.add_argument("--rrd-trials", type=nonnegative_int, nargs="+", metavar="K",
                       help="trials to record, indices 0 .. TRIALS-1 (default: 0; needs --rrd)")
    live_args(batch)
    run_args(batch, default_out="runs/batch")
    outdir.add_overwrite(batch)


def write_summary(out: Path, trials: Trials, cfg: config_mod.Config, *,
                   command: str = "batch", run_id: str | None = None) -> None:
    """Write ``summary.json`` (with the run's ``run_id``) and print what it left out and why."""
    path = out / SUMMARY_NAME
    try:
        summary = {"run_id": run_id, **summarize_trials(trials, cfg)}
    except analysis.AnalysisError as err:
        path.unlink(missing_ok=True)  # never leave a summary of another run beside trials.npz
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


def _rrd_trial_ids(args: argparse.Namespace) -> tuple[int, ...]:
    """The batch's trial indices to record (``--rrd-trials``, default the first)."""
    if args.rrd is None:
        if args.rrd_trials is not None:
            raise InputError("--rrd-trials: give --rrd PATH too (a batch records only with it)")
        return ()
    ids = tuple(args.rrd_trials or (0,))
    outside = [k for k in ids if k >= args.trials]
    if outside:
        raise InputError(f"--rrd-trials: {outside} are not trials of this batch, whose indices "
                         f"are 0 .. {args.trials - 1}")
    if len(set(ids)) != len(ids):
        raise InputError(f"--rrd-trials: each trial at most once, got {list(ids)}")
    return ids


def _run(cfg: config_mod.Config, args: argparse.Namespace, ntrial: int,
         chunk: int) -> tuple[Trials, float, Progress]:
    """Simulate, with a progress bar over the whole run; the trials, wall time (s) and bar."""
    steps = ntrial * cfg.trial.nstep
    progress = Progress(round(steps * (1 + runinfo.WRITE_UNITS_PER_STEP)),
                        f"{args.plant.value} x{ntrial}")
    start = time.perf_counter()
    trials = run(cfg, ntrial=ntrial, seed=args.seed, plant=args.plant, chunk_size=chunk,
                 threads=args.threads, progress=progress)
    return trials, time.perf_counter() - start, progress


def _write_run(out: Path, trials: Trials, cfg: config_mod.Config, args: argparse.Namespace,
               wall_s: float, *, progress: Progress) -> None:
    trials.save(out / "trials.npz")
    progress(round(trials.ntrial * trials.t.size * runinfo.WRITE_UNITS_PER_STEP
                   * runinfo.SAVE_SHARE))
    write_json(out / "run.json", {
        "run_id": args.run_id,
        "command": args.command,
        "plant": args.plant.value,
        "preset": runinfo.preset_used(args),
        "seed": args.seed,
        "n_trials": trials.ntrial,
        "wall_time_s": wall_s,
        "failed_trials": {str(k): v for k, v in sorted(trials.failures.items())},
        "versions": provenance.versions(),
        **runinfo.run_record(args),
        "config": cfg.to_dict(),
    })
    print(f"{trials.ntrial} trial(s) x {trials.t[-1]:g} s in {wall_s:.2f} s -> "
          f"{out / 'trials.npz'}, {out / 'run.json'}")


def _exit_status(trials: Trials) -> int:
    for message in trials.failures.values():
        print(f"failed: {message}", file=sys.stderr)
    if trials.failures:
        print(f"{len(trials.failures)} of {trials.ntrial} trials failed; the others were "
              "written", file=sys.stderr)
        return EXIT_TRIALS_FAILED
    return 0


def simulate(args: argparse.Namespace) -> int:
    """Run ``simulate``: one trial, its files, summary and recording."""
    cfg = resolve_config(args)
    check_analysis_settings(cfg)  # summary.json is written after the simulation
    out = runinfo.start(args)
    rrd = None if args.no_rrd else checked_rrd(args.rrd or out / RECORDING_NAME)
    live = live_view(args, rrd)
    trials, wall_s, progress = _run(cfg, args, 1, 1)
    _write_run(out, trials, cfg, args, wall_s, progress=progress)
    write_summary(out, trials, cfg, command="simulate", run_id=args.run_id)
    if rrd is not None:
        write_recording(rrd, trials, cfg, tuple(trials.trial_index.tolist()),
                        run_id=args.run_id, live=live)
    progress.finish()
    serve_live(live, args)
    return _exit_status(trials)


def batch(args: argparse.Namespace) -> int:
    """Run ``batch``: many trials, their files, summary and optional recording."""
    cfg = resolve_config(args)
    check_analysis_settings(cfg)  # summary.json is written after the simulation
    rrd_ids = _rrd_trial_ids(args)
    out = runinfo.start(args)  # first: --rrd may point into it
    rrd = None if args.rrd is None else checked_rrd(args.rrd)
    live = live_view(args, rrd)
    trials, wall_s, progress = _run(cfg, args, args.trials, args.chunk)
    _write_run(out, trials, cfg, args, wall_s, progress=progress)
    write_summary(out, trials, cfg, run_id=args.run_id)
    if rrd is not None:
        write_recording(rrd, trials, cfg, rrd_ids, run_id=args.run_id, live=live)
    progress.finish()
    serve_live(live, args)
    return _exit_status(trials)
