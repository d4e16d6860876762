"""``ipms-mj predict``: the expected summary.json numbers of an ideal batch, and their SDs."""

from __future__ import annotations

import argparse

from ipms_mj import theory
from ipms_mj.atomic import write_json
from ipms_mj.cli.analyze import _check_json_out  # noqa: PLC2701 (the same --json check)
from ipms_mj.cli.common import InputError, resolve_config


def predict(args: argparse.Namespace) -> int:
    """Run ``predict``: check, compute, print the table, write the JSON."""
    if args.trials < 2:
        raise InputError(f"--trials: must be an integer >= 2, got {args.trials}")
    _check_json_out(args.json)
    cfg = resolve_config(args)
    cfg.check_analysis()
    result = theory.predict(cfg, ntrial=args.trials)
    print(format_table(result))
    if args.json is not None:
        write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0


def _rows(value, sd, name: str):
    """(name, value, sd) rows of a nested prediction and its SD tree."""
    if isinstance(value, dict):
        for key, sub in value.items():
            if key in sd:
                yield from _rows(sub, sd[key], f"{name}.{key}" if name else key)
    elif isinstance(value, list) and value and isinstance(value[0], list):
        for i, row in enumerate(value):
            yield from _rows(row, sd[i], f"{name}[{i}]")
    elif isinstance(value, list):
        for i, (v, s) in enumerate(zip(value, sd, strict=True)):
            yield f"{name}[{i}]", v, s
    else:
        yield name, value, sd


def format_table(result: dict) -> str:
    """The prediction as a table: one row per number, its expected value and SD over K trials."""
    sd = result["sampling_sd"]
    lines = [f"expected summary numbers of an ideal batch of K = {result['n_trials']} trials "
             "(exact or plug-in: docs/theory.md)",
             f"{'number':44s} {'expected':>12s} {'sampling SD':>12s}"]
    tree = {k: result[k] for k in ("rmse", "ucm", "pca", "estimates")}
    for name, value, spread in _rows(tree, sd, ""):
        text = "n/a" if value is None else f"{value:12.6g}"
        spread_text = "n/a" if spread is None else f"{spread:12.4g}"
        lines.append(f"{name:44s} {text:>12s} {spread_text:>12s}")
    return "\n".join(lines)
