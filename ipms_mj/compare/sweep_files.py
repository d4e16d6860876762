"""What a sweep writes and reads back: point records, ``sweep.json``/``sweep.csv``, resuming."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ipms_mj.analysis.batch import FAILED_KEY
from ipms_mj.atomic import write_json, write_text
from ipms_mj.compare.between import WINDOWS
from ipms_mj.compare.comparison import PLANTS, Comparison
from ipms_mj.compare.grid import SweepPoint
from ipms_mj.config import Config

SWEEP_JSON, SWEEP_CSV, SWEEP_PNG = "sweep.json", "sweep.csv", "sweep.png"
"""File names a sweep writes in its output directory."""
DEVIATION_KEY = "rmse_fingers_n"
"""The sweep's headline deviation: whole-trial between-plant RMSE of all fingers, N."""


def _base(config: Config, swept: Sequence[str]) -> dict[str, dict[str, Any]]:
    """`config` as a plain dict without the swept keys (what a resumed sweep must match)."""
    plain = config.to_dict()
    for key in swept:
        section, name = key.split(".")
        del plain[section][name]
    return json.loads(json.dumps(plain))  # tuples -> lists, as read back from sweep.json


def _dict_diff(stored: Mapping[str, Any], current: Mapping[str, Any]) -> list[str]:
    """``section.key: stored X, now Y`` for each differing key of two nested config dicts."""
    out = []
    for section in sorted(set(stored) | set(current)):
        old, new = stored.get(section, {}), current.get(section, {})
        for name in sorted(set(old) | set(new)):
            was, now = old.get(name, "<swept>"), new.get(name, "<swept>")
            if was != now:
                out.append(f"{section}.{name}: stored {was!r}, now {now!r}")
    return out


def _resumed(path: Path, header: Mapping[str, Any]) -> dict[str, dict]:
    """The finished points of ``sweep.json`` at `path`, if it was made with `header`.

    Raises:
      ValueError: if the file is unreadable or its config, seed, trials or
        swept keys differ from `header`'s (naming what differs).
    """
    if not path.is_file():
        return {}
    try:
        stored = json.loads(path.read_text())
        points = stored["points"]
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ValueError(f"{path}: cannot resume, not a sweep.json ({err})") from None
    diffs = _dict_diff(stored.get("config", {}), header["config"])
    diffs += [f"{name}: stored {stored.get(name)!r}, now {header[name]!r}"
              for name in ("axes", "n_trials", "seed") if stored.get(name) != header[name]]
    if diffs:
        raise ValueError(f"{path}: cannot resume a sweep of another configuration ("
                         + "; ".join(diffs) + "); use another output directory or resume=False")
    return dict(points)


def _headline(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A plant's headline numbers in a sweep: RMSE (N) and dV of both UCM modes."""
    return {"n_trials": summary["n_trials"], "rmse_mean_n": summary["rmse"]["mean"],
            "rmse_se_n": summary["rmse"]["se"],
            "dv_across_trials": summary["ucm"]["across_trials"]["dv"],
            "dv_pooled": summary["ucm"]["pooled"]["dv"], FAILED_KEY: summary[FAILED_KEY]}


def _point_record(point: SweepPoint, cmp: Comparison, wall_s: float) -> dict[str, Any]:
    return {"assignments": dict(point.assignments), "between_plants": cmp.between.to_dict(),
            **{name: _headline(summary) for name, summary in cmp.summaries.items()},
            "wall_s": wall_s}


def _csv_row(record: Mapping[str, Any], names: Sequence[str]) -> dict[str, Any]:
    """One flat ``sweep.csv`` row of a point record (failed point: metrics empty)."""
    row: dict[str, Any] = {k: v if isinstance(v, (int, float, str)) else json.dumps(v)
                           for k, v in record["assignments"].items()}
    row["error"] = record.get("error", "")
    between = record.get("between_plants")
    for window in WINDOWS:
        diff = between[window] if between else {}
        prefix = "" if window == "whole" else f"{window}_"
        for metric in ("rmse_fingers_n", "rmse_team_n", "max_abs_n", "max_abs_team_n"):
            row[prefix + metric] = diff.get(metric, "")
        for i, name in enumerate(names):
            row[f"{prefix}rmse_{name}_n"] = diff["rmse_per_finger_n"][i] if diff else ""
    for plant in PLANTS:
        for metric in ("rmse_mean_n", "rmse_se_n", "dv_across_trials", "dv_pooled"):
            row[f"{plant.value}_{metric}"] = record.get(plant.value, {}).get(metric, "")
        failed = record.get(plant.value, {}).get(FAILED_KEY)
        row[f"{plant.value}_n_failed"] = "" if failed is None else len(failed)
    row["wall_s"] = record.get("wall_s", "")
    return row


def _csv_text(records: Sequence[Mapping[str, Any]], names: Sequence[str]) -> str:
    rows = [_csv_row(record, names) for record in records]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def _write_sweep(out: Path, header: Mapping[str, Any], records: Mapping[str, dict],
                 names: Sequence[str]) -> None:
    """``sweep.json`` then ``sweep.csv``, each atomically (the JSON is what resumes)."""
    write_json(out / SWEEP_JSON, {**header, "points": records})
    write_text(out / SWEEP_CSV, _csv_text(list(records.values()), names))


def _deviation(record: Mapping[str, Any]) -> float | None:
    """A point record's `DEVIATION_KEY` (None for a failed point)."""
    between = record.get("between_plants")
    return None if between is None else between["whole"][DEVIATION_KEY]
