"""``ipms-mj batch``: many trials, chunk by chunk into DIR/trials.zarr (or trials.npz)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from ipms_mj import config as config_mod
from ipms_mj import store
from ipms_mj.analysis.batch import summarize_trial_chunks, summarize_trials
from ipms_mj.cli import run_output
from ipms_mj.cli.common import (
    EXIT_RUN_STOPPED,
    InputError,
    ProgressBar,
    checked_rrd,
    resolve_config,
    write_recording,
)
from ipms_mj.cli.live import live_view, serve_live
from ipms_mj.cli.run_output import exit_status, run_progress, write_run_json, write_summary
from ipms_mj.runner import engine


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


def _open_or_plan(args: argparse.Namespace, cfg: config_mod.Config, out: Path,
                  specs: dict[str, store.SignalSpec], signals: tuple[str, ...]
                  ) -> tuple[store.TrialStore | None, int]:
    """The store to resume (None: a new run) and the number of trials still to run."""
    if not args.resume:
        return None, args.trials
    try:
        old = store.open_store(out)
    except ValueError as err:
        raise InputError(f"--resume: {err}") from None
    try:
        old.check_same_run(store.run_attrs(cfg, seed=args.seed, plant=args.plant,
                                           ntrial=args.trials, chunk_size=args.chunk,
                                           signals=signals, dtype=args.dtype))
    except store.StoreMismatch as err:
        raise InputError(str(err)) from None
    missing = np.flatnonzero(~old.done())
    return old, sum(b - a for a, b in map(old.bounds, missing))


def _check_args(args: argparse.Namespace) -> None:
    if args.format == "npz":
        for flag, given in (("--resume", args.resume), ("--signals", args.signals is not None),
                            ("--dtype", args.dtype != "float64")):
            if given:
                raise InputError(f"{flag}: only with --format zarr (trials.npz holds every "
                                 "signal in float64)")


def batch(args: argparse.Namespace) -> int:
    """Run ``batch``: many trials, their files, summary and optional recording."""
    _check_args(args)
    cfg = resolve_config(args)
    cfg.check_analysis()  # summary.json is written after the simulation
    rrd_ids = _rrd_trial_ids(args)
    out = run_output.start(args)  # first: --rrd may point into it
    rrd = None if args.rrd is None else checked_rrd(args.rrd)
    live = live_view(args, rrd)
    specs = store.plant_signals(cfg, args.plant)  # as declared: also checks the plant
    try:
        signals = store.choose_signals(specs, args.signals)
    except ValueError as err:
        raise InputError(str(err)) from None
    resumed, todo = _open_or_plan(args, cfg, out, specs, signals)
    if resumed is not None:  # the run goes on: its files keep the id it started with
        args.run_id = resumed.attrs.get("run_id") or args.run_id
    needs = store.estimate(specs, signals, nstep=cfg.trial.nstep, nagent=cfg.nagent,
                           ntrial=todo, chunk_size=args.chunk, dtype=args.dtype,
                           npz=args.format == "npz", local_workers=args.workers or 0,
                           summary_in_memory=args.format == "npz")
    try:
        store.check_fits(needs, out, what=f"--trials {args.trials}")
    except ValueError as err:
        raise InputError(str(err)) from None
    run_output.clear_earlier(args)
    progress = run_progress(cfg, args, args.trials)
    spec = engine.RunSpec(cfg, args.seed, args.plant, args.threads,
                          None if args.signals is None else signals)
    start = time.perf_counter()
    try:
        with engine.dask_client(args.workers, args.scheduler) as client:
            if args.format == "npz":
                trials = engine.run_trials(cfg, ntrial=args.trials, seed=args.seed,
                                           plant=args.plant, chunk_size=args.chunk,
                                           threads=args.threads, client=client,
                                           progress=progress)
                trials.save(out / store.NPZ_NAME)
                failures, path = trials.failures, out / store.NPZ_NAME
                summarize = lambda: summarize_trials(trials, cfg)  # noqa: E731
            else:
                zarr_store = resumed or store.TrialStore.create(
                    out / store.ZARR_NAME, config=cfg, seed=args.seed, plant=args.plant,
                    ntrial=args.trials, chunk_size=args.chunk, specs=specs, signals=signals,
                    dtype=args.dtype, run_id=args.run_id)
                engine.run_to_store(zarr_store, spec, client=client, progress=progress)
                failures, path = zarr_store.failures(), zarr_store.path
                summarize = lambda: _streamed_summary(zarr_store, cfg, progress)  # noqa: E731
    except (engine.DiskFull, OSError) as err:
        print(f"ipms-mj batch: stopped: {_stopped(err)}", file=sys.stderr)
        return EXIT_RUN_STOPPED
    wall_s = time.perf_counter() - start
    write_run_json(out, cfg, args, n_trials=args.trials, failures=failures, wall_s=wall_s,
                   extra={"trials_file": path.name, "signals": list(signals),
                          "dtype": args.dtype, "chunk": args.chunk})
    print(f"{args.trials} trial(s) x {cfg.trial.duration_s:g} s in {wall_s:.2f} s -> "
          f"{path}, {out / 'run.json'}")
    write_summary(out, summarize, run_id=args.run_id)
    if rrd is not None:
        write_recording(rrd, engine.concat([spec.simulate(k, k + 1) for k in rrd_ids]), cfg,
                        rrd_ids, run_id=args.run_id, live=live)
    progress.finish()
    serve_live(live, args)
    return exit_status(failures, args.trials)


def _stopped(err: Exception) -> str:
    """One line for a run stopped by the file system."""
    if isinstance(err, engine.DiskFull):
        return str(err)
    return f"{getattr(err, 'filename', None) or 'writing the trials'}: {err.strerror or err}"


SUMMARY_PIECE = 32
"""Trials the summary pass casts to float64 and analyses at a time (its result does not
depend on it): a 256-trial chunk of 23 s at 1 kHz in float64 is 188 MB, 32 trials 24 MB."""


def _streamed_summary(zarr_store: store.TrialStore, cfg: config_mod.Config,
                      progress: ProgressBar) -> dict:
    """summary.json of the store's trials, read one chunk at a time (memory: one chunk).

    The bar's units after the simulation (`run_output.WRITE_UNITS_PER_STEP`) go
    to this pass, chunk by chunk: the store's writes ran beside the simulation.
    """
    per_trial = cfg.trial.nstep * run_output.WRITE_UNITS_PER_STEP

    def counted():
        seen = 0
        for chunk in zarr_store.iter_marked("force", piece=SUMMARY_PIECE):
            yield chunk
            before, seen = seen, seen + len(chunk[0])
            progress(round(seen * per_trial) - round(before * per_trial))

    return summarize_trial_chunks(
        zarr_store.read("t"), counted(), cfg,
        agent_names=tuple(str(n) for n in zarr_store.read("agent_names")))
