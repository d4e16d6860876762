"""``ipms-mj compare``, ``sweep`` and ``reproduce``: the ideal plant against the apparatus."""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ipms_mj import compare as compare_mod
from ipms_mj import config as config_mod
from ipms_mj import store
from ipms_mj.atomic import write_json, write_text
from ipms_mj.cli import run_output
from ipms_mj.cli.common import (
    EXIT_TRIALS_FAILED,
    REPRODUCE_JSON,
    REPRODUCE_MD,
    InputError,
    ProgressBar,
    default_rrd,
    live_warning,
    resolve_config,
)
from ipms_mj.cli.live import live_view, serve_live
from ipms_mj.plants import mjcf
from ipms_mj.runner import engine

if TYPE_CHECKING:  # ipms_mj.record imports rerun (slow): only when recording
    from ipms_mj.record import LiveView

def _split_top_level(text: str, sep: str) -> list[str]:
    """Split `text` at `sep` outside brackets and quotes."""
    parts, depth, quote, start = [], 0, None, 0
    for i, char in enumerate(text):
        if quote:
            quote = None if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char in "[(":
            depth += 1
        elif char in "])":
            depth -= 1
        elif char == sep and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def _toml_value(raw: str, where: str) -> Any:
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        if raw and all(c.isalnum() or c in "_-" for c in raw):
            return raw  # a bare word: a string such as moving
        raise InputError(f"{where}: {raw!r} is not a TOML value") from None


def parse_grid(items: list[str]) -> dict[Any, list[Any]]:
    """``KEY=V1,V2`` and ``K1,K2=A1:B1,A2:B2`` arguments as a `compare.sweep` grid.

    Raises:
      InputError: naming the argument, for a missing ``=`` or a value that is not TOML.
    """
    grid: dict[Any, list[Any]] = {}
    for item in items:
        keys_text, sep, values_text = item.partition("=")
        if not sep or not values_text.strip():
            raise InputError(f"sweep {item!r}: expected KEY=V1,V2,... "
                             "(e.g. apparatus.contact_stiffness_n_per_m=500,5000)")
        keys = tuple(k.strip() for k in keys_text.split(","))
        values = []
        for raw in _split_top_level(values_text, ","):
            if len(keys) == 1:
                values.append(_toml_value(raw, f"sweep {keys[0]}"))
            else:
                fields = _split_top_level(raw, ":")
                values.append([_toml_value(f, f"sweep {keys_text}") for f in fields])
        grid[keys[0] if len(keys) == 1 else keys] = values
    return grid


def _record_both(path: Path, cmp: compare_mod.Comparison, cfg: config_mod.Config,
                 live: LiveView | None) -> None:
    from ipms_mj import record  # noqa: PLC0415 (rerun's import is slow: only when recording)

    ids = (int(cmp.ideal.trial_index[0]),)
    parts = [record.PlantPart(prefix="ideal/", trials=cmp.ideal, trial_ids=ids),
             record.PlantPart(prefix="apparatus/", trials=cmp.apparatus, trial_ids=ids,
                              model=mjcf.build_model(cfg.apparatus),
                              qpos=cmp.apparatus.extra["qpos"])]
    with live_warning():
        record.record_plants(path, parts, display_rate_hz=cfg.recording.display_rate_hz,
                             steady_window_s=cfg.analysis.steady_s, live=live)
    print(f"recording of trial {ids[0]}, both plants -> {path}")


def run_compare(args: argparse.Namespace) -> int:
    """Run ``compare``."""
    cfg = resolve_config(args)
    compare_mod.check_config(cfg, ntrial=args.trials)
    out = run_output.claim(args)
    _check_memory(cfg, args.trials, out)
    rrd = default_rrd(args, out)
    live = live_view(args, rrd)
    run_output.clear_earlier(args)
    progress = ProgressBar(compare_mod.compare_units(cfg, ntrial=args.trials),
                           f"compare x{args.trials}")
    with engine.dask_client(args.workers, args.scheduler) as client:
        cmp = compare_mod.compare(cfg, ntrial=args.trials, seed=args.seed,
                                  threads=args.threads, progress=progress, client=client)
    paths = cmp.write(out)
    print(cmp.to_markdown())
    print("-> " + ", ".join(str(p) for p in paths.values()))
    if rrd is not None:
        _record_both(rrd, cmp, cfg, live)
    serve_live(live, args)
    return _failed_status({plant: getattr(cmp, plant).failures
                           for plant in ("ideal", "apparatus")})


def _check_memory(cfg: config_mod.Config, ntrial: int, out: Path) -> None:
    """Refuse, in one line, a study whose batches (both plants, in memory) cannot fit."""
    specs = [store.plant_signals(cfg, plant) for plant in compare_mod.PLANTS]
    needs = store.in_memory_needs(specs, nstep=cfg.trial.nstep, nagent=cfg.nagent,
                                  ntrial=ntrial)
    try:
        store.check_fits(needs, out, what=f"--trials {ntrial}",
                         memory_hint="run fewer trials (both plants' batches stay in memory)")
    except ValueError as err:
        raise InputError(str(err)) from None


def _failed_status(failures: dict[str, dict[int, str]]) -> int:
    """Print each plant's failed trials (stderr); EXIT_TRIALS_FAILED if there were any."""
    for plant, messages in failures.items():
        for message in messages.values():
            print(f"failed ({plant}): {message}", file=sys.stderr)
    if any(failures.values()):
        print("some trials failed: they are left out of the analyses "
              f"({compare_mod.FAILED_KEY})", file=sys.stderr)
        return EXIT_TRIALS_FAILED
    return 0


def run_sweep(args: argparse.Namespace) -> int:
    """Run ``sweep``."""
    cfg = resolve_config(args)
    grid = parse_grid(args.grid)
    points = compare_mod.sweep_points(cfg, grid, ntrial=args.trials)  # every point checked
    out = run_output.claim(args)
    _check_memory(max(points, key=lambda p: p.config.trial.nstep).config, args.trials, out)
    run_output.clear_earlier(args)
    progress = ProgressBar(compare_mod.sweep_units(cfg, grid, ntrial=args.trials), "sweep")
    try:
        with engine.dask_client(args.workers, args.scheduler) as client:
            result = compare_mod.sweep(cfg, grid, ntrial=args.trials, seed=args.seed,
                                       out_dir=out, resume=args.resume, threads=args.threads,
                                       progress=progress, client=client)
    except ValueError as err:  # --resume on another sweep's or a damaged sweep.json
        if isinstance(err, (config_mod.ConfigError, InputError)):
            raise
        raise InputError(f"--resume: {err}") from None
    print(f"{len(result.points)} grid point(s): {len(result.ran)} run, {len(result.kept)} kept "
          "from an earlier sweep")
    print("-> " + ", ".join(str(p) for p in result.paths.values()))
    return 0


def run_reproduce(args: argparse.Namespace) -> int:
    """Run ``reproduce``."""
    cfg = resolve_config(args)
    compare_mod.check_config(cfg, ntrial=args.trials)
    out = run_output.claim(args)
    _check_memory(cfg, args.trials, out)
    run_output.clear_earlier(args)
    progress = ProgressBar(compare_mod.reproduce_units(cfg, ntrial=args.trials),
                           f"reproduce x{args.trials}")
    with engine.dask_client(args.workers, args.scheduler) as client:
        result = compare_mod.reproduce(cfg, ntrial=args.trials, seed=args.seed,
                                       threads=args.threads, progress=progress, client=client)
    write_json(out / REPRODUCE_JSON, result)
    text = compare_mod.reproduce_markdown(result)
    write_text(out / REPRODUCE_MD, text)
    print(text)
    print(f"-> {out / REPRODUCE_JSON}, {out / REPRODUCE_MD}")
    failed = {plant: tables[compare_mod.FAILED_KEY] for plant, tables in result["plants"].items()}
    for plant, ids in failed.items():
        if ids:
            print(f"failed ({plant}): trials {ids}", file=sys.stderr)
    return EXIT_TRIALS_FAILED if any(failed.values()) else 0
