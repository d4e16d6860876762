"""``ipms-mj simulate``: one trial, its files, summary and recording."""

from __future__ import annotations

import argparse
import time

from ipms_mj.analysis.batch import summarize_trials
from ipms_mj.cli import run_output
from ipms_mj.cli.common import default_rrd, resolve_config, write_recording
from ipms_mj.cli.live import live_view, serve_live
from ipms_mj.runner import run


def simulate(args: argparse.Namespace) -> int:
    """Run ``simulate``: one trial, its files, summary and recording."""
    cfg = resolve_config(args)
    cfg.check_analysis()  # summary.json is written after the simulation
    out = run_output.start(args)
    rrd = default_rrd(args, out)
    live = live_view(args, rrd)
    run_output.clear_earlier(args)
    progress = run_output.run_progress(cfg, args, 1)
    start = time.perf_counter()
    trials = run(cfg, ntrial=1, seed=args.seed, plant=args.plant, chunk_size=1,
                 threads=args.threads, progress=progress)
    wall_s = time.perf_counter() - start
    trials.save(out / "trials.npz")
    progress(round(trials.t.size * run_output.WRITE_UNITS_PER_STEP * run_output.SAVE_SHARE))
    run_output.write_run_json(out, cfg, args, n_trials=trials.ntrial, failures=trials.failures,
                              wall_s=wall_s)
    print(f"{trials.ntrial} trial(s) x {trials.t[-1]:g} s in {wall_s:.2f} s -> "
          f"{out / 'trials.npz'}, {out / 'run.json'}")
    run_output.write_summary(out, lambda: summarize_trials(trials, cfg), command="simulate",
                             run_id=args.run_id)
    if rrd is not None:
        write_recording(rrd, trials, cfg, tuple(trials.trial_index.tolist()),
                        run_id=args.run_id, live=live)
    progress.finish()
    serve_live(live, args)
    return run_output.exit_status(trials.failures, trials.ntrial)
