"""Benchmarks of ipms-mj, measured in one run; ratios are what to compare across machines.

    python scripts/bench.py [--quick] [--json OUT]

Each figure is the best of `--repeat` runs after one warm-up run (the first
touch of a fresh GB of memory costs about a second on a virtual machine, and
the allocator reuses it afterwards). JSON keys are stable:

- ideal_batch_s: an ideal batch, 182 trials x 23 s at 1 kHz (with the
  per-config Kalman gain recursion, cache cleared), s.
- analysis_s: `ipms_mj.analysis.summarize` of that batch's true forces
  (182 x 23 001 x 4) with the config's analysis defaults, as ``ipms-mj batch``
  runs it for summary.json: steady 16-23 s, transient 2-16 s, 15 Hz filter,
  outliers flagged but kept (as by default), step fit 0-2 s, s.
- analysis_over_ideal_batch: their ratio (the analysis must stay well below
  the simulation).
- noise_draw_s: merely drawing the same unit normals with the same per-trial
  generators, block by block, with numpy's `Generator.standard_normal`, s
  (the batch draws the same numbers in compiled code, `_native.noise.step_noise`).
- ideal_over_noise: ideal_batch_s / noise_draw_s (target <= 3).
- batch_cli_s, batch_cli_rrd_s: ``ipms-mj batch`` of that batch run
  in-process through `ipms_mj.cli.main` (simulation, trials.npz, run.json and
  summary.json written to a temporary directory), without and with
  ``--rrd`` (recording the first trial), s. `ipms_mj.record` is imported
  before timing: the first import of rerun costs about 0.5 s more once per
  process, which these figures do not count.
- rrd_overhead_ratio: batch_cli_rrd_s / batch_cli_s (target <= 1.10).
- apparatus_closed_steps_per_s: physics steps per second, all trials, of the
  closed-loop apparatus batch (`runner.run(..., plant=APPARATUS)`: controller,
  noise and recording included), 182 trials x 3 s.
- apparatus_open_steps_per_s: the same model, trials and call pattern
  (one `Batch.step` per block of `plants.base.BLOCK_STEPS` control periods)
  with constant controls (target plus preload) and no control callback.
  Like the closed loop, it runs with MuJoCo's profiling timers off
  (`ipms_mj._native.mjlib.timers_off`), so that both measure the same physics.
- apparatus_closed_over_open: their ratio, at --threads: the median over
  paired runs (open, then closed), with _min and _max beside it, because this
  shared virtual machine's speed drifts by +-20 % between runs. Not a target:
  with constant controls the open loop comes to rest and its solver idles.
- apparatus_replay_over_open: a diagnostic of the same pairs: the open loop
  over the physics alone driven by the closed loop's own actuator commands
  (replayed by `ipms_mj._native.replay.replay`, same call pattern). It bounds
  what the ratio above can reach: the solver works harder when the forces move.
- apparatus_closed_over_replay: the apparatus's target (>= 0.85): the closed
  loop over that replay (median over the same pairs), the same physics with
  and without the controller, noise and recording, so what they alone cost.
- apparatus_closed_over_rollout: for users who would reach for MuJoCo's own
  `mujoco.rollout`: that rollout stepping the same model from the closed
  loop's start with the closed loop's own controls (one per physics step),
  with as many MjData (threads) as --threads, over the closed loop (median
  over the same pairs); above 1 the closed loop, controller included, is ahead.
- apparatus_timers_slowdown: the open loop with the profiling timers that
  the MuJoCo Python bindings install by default, over the same without
  (median over the same pairs): what `timers_off` saves.
- apparatus_closed_over_open_1thread, apparatus_closed_over_replay_1thread:
  the same ratios on one thread.
- apparatus_batch_s: one closed-loop apparatus batch of the full size
  (182 trials x 23 s), s, for the absolute figure.
- reproduce_ideal_s, reproduce_apparatus_s: ``ipms-mj reproduce`` at the
  full size (182 trials x 23 s, paper preset), each plant's simulation and
  analyses, s (one run: it is the longest figure).
- predict_s: `ipms_mj.theory.predict` of that batch's config (K = 182), s,
  with the law's cached gain recursion already run (it is shared with the
  simulation, and counted in ideal_batch_s); predict_cold_s: the same with
  every cache cleared (the gain recursion, the config's setup and the share
  sampler's sample).
- central_over_consensus_batch: ideal batch seconds of ``law.kind = central``
  over ``consensus`` (the default), same trials and seed, runs alternating,
  each after a warm-up (target <= 2).
- predict_over_ideal_batch: predict_s / ideal_batch_s (target <= 0.05).
- sweep_point_s: one point of ``ipms-mj sweep`` (a `compare` of 5 trials of
  the full duration, both plants and their analyses), s.

- fit_s: ``ipms-mj fit``'s work (`ipms_mj.fit.study.setup` and `fit_study`, both
  weighting stages) on an ideal batch of that size (182 trials x 23 s at 1 kHz,
  default config) with the default parameters (zeta, wn, eta, q, R), the
  analyses' windows and 15 Hz filter, s (target <= 30 s); one run: it is long.
  fit_nfev: its model evaluations.
- fit_bootstrap_s: one parametric-bootstrap study of that fit (simulate 182
  trials at the fit, refit from it), s; ``--bootstrap N`` costs N times this.
  ``--only fit`` runs just these.
- store_bytes_per_trial, store_compression_ratio, store_write_mb_per_s,
  batch_peak_rss_mb, dask_2w_over_1w, dask_overhead, ...: the store, memory
  and Dask figures, defined in scripts/bench_store.py (``--only store``,
  ``--only memory``, ``--only dask`` run one group alone). batch_peak_rss_mb
  is for 20,000 ideal trials x 23 s (force only, float32: ~7.4 GB of disk).

- cli_help_s: the slowest help: for ``ipms-mj --help``, each ``ipms-mj CMD
  --help`` and ``ipms-mj config show --help``, the median wall time of
  ``--repeat`` (at least 5) runs of the console script in a fresh process, s;
  the largest of these medians (target <= 0.5). ``--only help`` runs it alone.

``batch_cli_s`` runs ``batch`` as it is: since issue 12 it writes
``trials.zarr`` (compressed) instead of ``trials.npz``.

``--quick`` runs 20 trials x 5 s (analysis windows steady 3-5 s, transient
1-3 s; batch_peak_rss_mb: 2,000 trials x 5 s) in a few minutes.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import mujoco.batch
import numpy as np
from bench_store import bench_dask, bench_memory, bench_store  # scripts/, beside this file
from mujoco import rollout

from ipms_mj import analysis, cli, runner, theory
from ipms_mj import compare as compare_mod
from ipms_mj import config as config_mod
from ipms_mj._native.mjlib import timers_off
from ipms_mj._native.replay import replay, step_blocks
from ipms_mj.plants import apparatus, mjcf
from ipms_mj.plants.base import BLOCK_STEPS
from ipms_mj.plants.streams import trial_generators
from ipms_mj.theory import setup, share_moments

PEAK_RSS_TRIALS = 20_000
"""Trials of batch_peak_rss_mb (the issue's target: <= 2000 MB for 20,000 x 23 s)."""


def _best(fn, repeat: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def _best_interleaved(fns: dict[str, Callable[[], None]], repeat: int) -> dict[str, float]:
    """Best time of each function, s, after one warm-up of each; runs alternate (for ratios)."""
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: min(values) for name, values in times.items()}


def bench_ideal(cfg: config_mod.Config, ntrial: int, repeat: int) -> dict[str, float]:
    """Ideal batch time over the time of drawing its noise."""
    nstep, nagent = cfg.trial.nstep, cfg.nagent

    def batch():
        config_mod.law_params.cache_clear()
        runner.run(cfg, ntrial=ntrial, seed=1)

    def draw():
        gens = [trial_generators(1, k)[1] for k in range(ntrial)]
        buf = np.empty((ntrial, BLOCK_STEPS, 3, nagent))
        for start in range(0, nstep, BLOCK_STEPS):
            m = min(BLOCK_STEPS, nstep - start)
            for row, gen in enumerate(gens):
                gen.standard_normal(out=buf[row, :m])

    batch_s, noise_s = _best(batch, repeat), _best(draw, repeat)
    return {"ideal_batch_s": batch_s, "noise_draw_s": noise_s,
            "ideal_over_noise": batch_s / noise_s}


def bench_laws(cfg: config_mod.Config, ntrial: int, repeat: int) -> dict[str, float]:
    """Ideal batch time of the central law over the paper's, same trials."""
    central = config_mod.from_dict({"law": {"kind": "central"}}, cfg)
    best = _best_interleaved({kind: lambda c=c: runner.run(c, ntrial=ntrial, seed=1)
                              for kind, c in (("consensus", cfg), ("central", central))}, repeat)
    return {"central_over_consensus_batch": best["central"] / best["consensus"]}


def bench_analysis(cfg: config_mod.Config, ntrial: int, repeat: int) -> dict[str, float]:
    """Time of `summarize` on an ideal batch, with the config's analysis section."""
    trials = runner.run(cfg, ntrial=ntrial, seed=1)
    return {"analysis_s": _best(lambda: analysis.summarize_trials(trials, cfg), repeat)}


def bench_predict(cfg: config_mod.Config, ntrial: int, repeat: int) -> dict[str, float]:
    """Time of `theory.predict` for the batch's config: warm caches, and all caches cleared."""
    def cold():
        config_mod.law_params.cache_clear()
        setup.loop_setup.cache_clear()
        share_moments._sampled.cache_clear()  # noqa: SLF001 (the bench measures the cache)
        theory.predict(cfg, ntrial=ntrial)

    return {"predict_s": _best(lambda: theory.predict(cfg, ntrial=ntrial), repeat),
            "predict_cold_s": _best(cold, repeat)}


def _cli(argv: list[str]) -> None:
    """`cli.main(argv)` with its output swallowed (so no progress bar is drawn either)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    if code != 0:
        raise RuntimeError(f"ipms-mj {' '.join(argv)} exited {code}: {err.getvalue()}")


def bench_cli_help(repeat: int) -> dict[str, float]:
    """The slowest help's median wall time, s, each run in a fresh process (cli_help_s)."""
    script = Path(sys.executable).with_name("ipms-mj")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "ipms_mj.cli"]
    sub = next(a for a in cli.build_parser()._actions if a.dest == "command")  # noqa: SLF001
    medians = []
    for argv in [[], *([name] for name in sub.choices), ["config", "show"]]:
        times = []
        for _ in range(repeat):
            start = time.perf_counter()
            subprocess.run([*command, *argv, "--help"], check=True, stdout=subprocess.DEVNULL)
            times.append(time.perf_counter() - start)
        medians.append(statistics.median(times))
    return {"cli_help_s": max(medians)}


def bench_rrd(assignments: list[str], ntrial: int, repeat: int) -> dict[str, float]:
    """``ipms-mj batch`` with ``--rrd`` of the first trial over the same batch without it."""
    import ipms_mj.record  # noqa: F401, PLC0415 (rerun's one-off import is not counted)

    with tempfile.TemporaryDirectory(prefix="ipms-bench-") as tmp:
        argv = ["batch", "--trials", str(ntrial), "--seed", "1", "--out", tmp, "--overwrite",
                "--set", *assignments]
        best = _best_interleaved({
            "batch_cli_s": lambda: _cli(argv),
            "batch_cli_rrd_s": lambda: _cli([*argv, "--rrd", str(Path(tmp) / "r.rrd")]),
        }, repeat)
    best["rrd_overhead_ratio"] = best["batch_cli_rrd_s"] / best["batch_cli_s"]
    return best


def bench_apparatus(cfg: config_mod.Config, ntrial: int, repeat: int, threads: int, *,
                    full_size: bool = True) -> dict[str, float]:
    """Closed-loop apparatus throughput over open-loop Batch.step with constant controls."""
    short = config_mod.from_dict({"trial": {"duration_s": min(3.0, cfg.trial.duration_s)}}, cfg)
    model = mjcf.build_model(short.apparatus)
    nsub = apparatus.substeps(short.trial.dt_s, short.apparatus.timestep_s)
    nstep = short.trial.nstep
    physics_steps = ntrial * nsub * (nstep - 1)

    def fresh_batch() -> mujoco.batch.Batch:
        batch = mujoco.batch.Batch(model, nsim=ntrial, nthread=threads)
        batch.bind("sensordata")
        batch.reset(keyframe=model.key("home").id)
        return batch

    def open_loop(timers: bool = False):
        batch = fresh_batch()
        batch.bind("ctrl")[:] = short.task.target_force_n + short.apparatus.preload_n
        with contextlib.nullcontext() if timers else timers_off():
            step_blocks(batch, nstep, nsub, BLOCK_STEPS)

    def closed_loop():
        return runner.run(short, ntrial=ntrial, seed=1, plant=runner.Plant.APPARATUS,
                          threads=threads)

    closed = closed_loop()
    commands = closed.actuator_force + short.apparatus.preload_n  # (ntrial, nstep, 4) ctrl

    def replayed():
        batch = fresh_batch()
        qpos = batch.bind("qpos")
        qpos[:, :] = closed.qpos[:, 0]  # the closed loop's start (fingers at the preload)
        replay(batch, commands, nsub, BLOCK_STEPS)
        return qpos

    rollout_control = np.repeat(commands[:, 1:], nsub, axis=1)  # period k: sample k + 1's
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    start_data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, start_data, model.key("home").id)
    start_state = np.empty((ntrial, mujoco.mj_stateSize(model, spec)))
    for row in range(ntrial):
        start_data.qpos[:] = closed.qpos[row, 0]
        mujoco.mj_getState(model, start_data, start_state[row], spec)
    datas = [mujoco.MjData(model) for _ in range(threads or os.cpu_count() or 1)]

    def rolled():
        return rollout.rollout(model, datas, start_state, rollout_control)

    def timed(fn: Callable[[], object]) -> float:
        start = time.perf_counter()
        fn()
        return time.perf_counter() - start

    # Paired runs, open then closed (then the replay and the open loop with
    # timers), so that each pair sees the same state of this shared machine;
    # the figures are medians over pairs.
    open_loop()
    if not np.array_equal(replayed(), closed.qpos[:, -1]):
        raise RuntimeError("the replayed commands did not reproduce the closed loop")
    rolled()
    times = np.array([[timed(open_loop), timed(closed_loop), timed(replayed),
                       timed(lambda: open_loop(timers=True)), timed(rolled)]
                      for _ in range(max(repeat, 5))])
    open_s, closed_s = np.median(times[:, :2], axis=0)
    ratios = times[:, 0] / times[:, 1]
    out = {"apparatus_closed_steps_per_s": physics_steps / closed_s,
           "apparatus_open_steps_per_s": physics_steps / open_s,
           "apparatus_closed_over_open": float(np.median(ratios)),
           "apparatus_closed_over_open_min": float(ratios.min()),
           "apparatus_closed_over_open_max": float(ratios.max()),
           "apparatus_replay_over_open": float(np.median(times[:, 0] / times[:, 2])),
           "apparatus_closed_over_replay": float(np.median(times[:, 2] / times[:, 1])),
           "apparatus_closed_over_rollout": float(np.median(times[:, 4] / times[:, 1])),
           "apparatus_timers_slowdown": float(np.median(times[:, 3] / times[:, 0]))}
    if full_size:
        start = time.perf_counter()
        runner.run(cfg, ntrial=ntrial, seed=1, plant=runner.Plant.APPARATUS, threads=threads)
        out["apparatus_batch_s"] = time.perf_counter() - start
    return out


def bench_study(cfg: config_mod.Config, ntrial: int, threads: int) -> dict[str, float]:
    """Wall time of reproduce per plant, and of one sweep point."""
    result = compare_mod.reproduce(cfg, ntrial=ntrial, seed=0, threads=threads)
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        compare_mod.sweep(cfg, {"apparatus.contact_stiffness_n_per_m": [5000.0]}, ntrial=5,
                          seed=0, out_dir=Path(out), threads=threads)
        sweep_s = time.perf_counter() - start
    return {"reproduce_ideal_s": result["wall_s"]["ideal"],
            "reproduce_apparatus_s": result["wall_s"]["apparatus"], "sweep_point_s": sweep_s}


def bench_fit(cfg: config_mod.Config, ntrial: int) -> dict[str, float]:
    """Wall time of a study fit with the default parameters, and of one bootstrap refit."""
    from ipms_mj.fit import params, study  # noqa: PLC0415 (only for this group)

    trials = runner.run(cfg, ntrial=ntrial, seed=0)
    settings = cfg.analysis
    start = time.perf_counter()
    problem, x0 = study.setup(trials.t, trials.force, cfg, params.parse(None, cfg.nagent),
                              target_force_n=cfg.task.target_force_n, step_s=(0.0, 2.0),
                              steady_s=settings.steady_s, filter_hz=settings.filter_hz)
    fit = study.fit_study(problem, x0)
    fit_s = time.perf_counter() - start
    start = time.perf_counter()
    study.bootstrap(fit, 1, seed=1)
    return {"fit_s": fit_s, "fit_bootstrap_s": time.perf_counter() - start,
            "fit_nfev": fit.nfev}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="20 trials x 5 s instead of 182 x 23 s (a smoke run)")
    parser.add_argument("--repeat", type=int, default=2, help="timed runs per figure")
    parser.add_argument("--json", metavar="OUT", help="write the figures as JSON")
    parser.add_argument("--threads", type=int, default=0,
                        help="MuJoCo batch threads (0: all cores)")
    parser.add_argument("--only",
                        choices=("predict", "store", "memory", "dask", "fit", "help", "laws"),
                        help="run only this group of figures: predict (with ideal_batch_s), "
                             "or store, memory, dask (scripts/bench_store.py), fit, help "
                             "(cli_help_s) or laws (central_over_consensus_batch)")
    args = parser.parse_args()
    ntrial, duration = (20, 5.0) if args.quick else (182, 23.0)
    assignments = [f"trial.duration_s={duration}", "trial.control_rate_hz=1000.0"]
    if args.quick:
        assignments += ["analysis.steady_s=[3.0,5.0]", "analysis.transient_s=[1.0,3.0]"]
    cfg = config_mod.from_dict(config_mod.parse_set(assignments))
    results: dict[str, object] = {"n_trials": ntrial, "duration_s": duration,
                                  "control_rate_hz": 1000.0, "machine": platform.machine()}
    groups = {"store": lambda: bench_store(cfg, ntrial),
              "memory": lambda: bench_memory(assignments, 2000 if args.quick else
                                             PEAK_RSS_TRIALS, duration),
              "dask": lambda: bench_dask(cfg, ntrial), "fit": lambda: bench_fit(cfg, ntrial),
              "help": lambda: bench_cli_help(max(args.repeat, 5)),
              "laws": lambda: bench_laws(cfg, ntrial, args.repeat)}
    if args.only in groups:
        results.update(groups[args.only]())
        _report(results, args.json)
        return
    ideal = bench_ideal(cfg, ntrial, args.repeat)
    results["ideal_batch_s"] = ideal.pop("ideal_batch_s")
    results.update(ideal)
    results.update(bench_predict(cfg, ntrial, args.repeat))
    results["predict_over_ideal_batch"] = results["predict_s"] / results["ideal_batch_s"]
    if args.only != "predict":
        _rest(results, cfg, assignments, ntrial, args)
        for group in groups.values():
            results.update(group())
    _report(results, args.json)


def _report(results: dict[str, object], json_out: str | None) -> None:
    for key, value in results.items():
        print(f"{key:28s} {value:.4g}" if isinstance(value, float) else f"{key:28s} {value}")
    if json_out:
        with open(json_out, "w") as handle:
            json.dump(results, handle, indent=2)
            handle.write("\n")


def _rest(results: dict, cfg: config_mod.Config, assignments: list[str], ntrial: int,
          args: argparse.Namespace) -> None:
    """Every figure after the ideal batch's and predict's."""
    results.update(bench_analysis(cfg, ntrial, args.repeat))
    results["analysis_over_ideal_batch"] = results["analysis_s"] / results["ideal_batch_s"]
    results.update(bench_rrd(assignments, ntrial, args.repeat))
    results.update(bench_apparatus(cfg, ntrial, args.repeat, args.threads))
    one = bench_apparatus(cfg, ntrial, args.repeat, 1, full_size=False)
    results["apparatus_closed_over_open_1thread"] = one["apparatus_closed_over_open"]
    results["apparatus_closed_over_replay_1thread"] = one["apparatus_closed_over_replay"]
    results.update(bench_study(cfg, ntrial, args.threads))

if __name__ == "__main__":
    main()
