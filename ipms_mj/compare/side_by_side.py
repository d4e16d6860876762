"""The paper side by side: published, predicted and simulated numbers, one row per statistic.

Every source is a dict in the summary.json schema (docs/analysis.md section
11): the published numbers (`ipms_mj.compare.published.published`), the
exact prediction (`ipms_mj.theory.predict`, with its ``sampling_sd`` tree)
and each plant's summary. A row compares one number of the schema across
them: the ratio of each to the published simulation value, and z-scores under
the predicted sampling SD. The published simulation value's z-score decides
the row's verdict. Definitions: docs/compare.md, "reproduce"; the reasons for
each difference: docs/reproduction.md.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

PUBLISHED_TRIALS = 182
"""Trials behind the paper's simulation row: as many as the experiment kept (model.md section 1)."""

Z_MATCH = 2.0
"""|z| up to which a published number "matches within 2 SD" of the prediction."""

DOC = "docs/reproduction.md"
"""Where every difference a verdict names is explained (one anchor per kind of row)."""

Path = tuple[str | int, ...]


@dataclasses.dataclass(frozen=True)
class Row:
    """One statistic of the table.

    Attributes:
      key: dotted name, e.g. ``ucm.trial_means.v_ort`` or ``pca.explained_variance_pct.3``.
      label: the row's name in reproduce.md.
      unit: its unit ("N", "N^2", "%", "deg" or "").
      path: where it sits in a summary-schema dict (after `team_views`).
      published: where the published number it is compared with sits.
      anchor: the section of `DOC` that explains a difference.
      angle: True for a PC's angle: the paper prints signed eigenvectors'
        angles in [0, 180] deg, compared as min(a, 180 - a) (docs/statistics.md section 7).
    """

    key: str
    label: str
    unit: str
    path: Path
    published: Path
    anchor: str
    angle: bool = False


def _rows(nagent: int) -> tuple[Row, ...]:
    rows = [Row(f"rmse.{team}.{stat}", f"RMSE {stat}, team {team}", "N",
                ("rmse", team, stat), ("rmse", stat), "rmse")
            for team in ("average", "sum") for stat in ("mean", "se")]
    pca_modes = ((), "per sample (pooled)", "per-sample-statistics"), \
        (("trial_means",), "trial means", "trial-means")
    for prefix, mode, anchor in pca_modes:
        for name, what, unit, angle in (("explained_variance_pct", "explained", "%", False),
                                        ("angle_deg", "angle to span{1}", "deg", True)):
            rows += [Row(".".join(("pca", *prefix, name, str(m))),
                         f"PC{m + 1} {what}, {mode}", unit, ("pca", *prefix, name, m),
                         ("pca", "trial_means", name, m),
                         "pca-angles" if angle else anchor, angle)
                     for m in range(nagent)]
    for mode, text in (("across_trials", "per sample (across trials)"),
                       ("pooled", "per sample (pooled)"), ("trial_means", "trial means")):
        anchor = "trial-means" if mode == "trial_means" else "per-sample-statistics"
        rows += [Row(f"ucm.{mode}.{name}", f"{label}, {text}", unit, ("ucm", mode, name),
                     ("ucm", "trial_means", name), anchor)
                 for name, label, unit in (("v_ucm", "V_UCM", "N^2"), ("v_ort", "V_ORT", "N^2"),
                                           ("dv", "dV", ""))]
    return tuple(rows)


def _get(tree: Any, path: Path) -> Any:
    """The value at `path` in nested dicts and lists, or None where it is missing."""
    for part in path:
        if isinstance(part, int):
            if not isinstance(tree, Sequence) or part >= len(tree):
                return None
            tree = tree[part]
        elif isinstance(tree, Mapping) and part in tree:
            tree = tree[part]
        else:
            return None
    return tree


def team_views(rmse: Mapping[str, Any], team_output: str, nagent: int) -> dict[str, dict]:
    """The RMSE numbers for both team outputs from those of one.

    The sum's per-trial RMSE is exactly N times the average's (docs/analysis.md
    section 6), so its mean, SE and their sampling SDs are N times as large.

    Args:
      rmse: ``{"mean", "se"}`` (N) for `team_output`, values or None.
      team_output: "average" or "sum", the team output `rmse` belongs to.
      nagent: N.

    Returns:
      ``{"average": {"mean", "se"}, "sum": {"mean", "se"}}``, N (None stays None).
    """
    to_average = 1.0 if team_output == "average" else 1.0 / nagent
    scales = {"average": to_average, "sum": to_average * nagent}

    def scaled(value: float | None, scale: float) -> float | None:
        return None if value is None else value * scale

    return {team: {stat: scaled(rmse.get(stat), scale) for stat in ("mean", "se")}
            for team, scale in scales.items()}


def with_team_views(summary: Mapping[str, Any], team_output: str, nagent: int) -> dict:
    """`summary` (or a ``sampling_sd`` tree) with ``rmse`` as `team_views`."""
    return {**summary, "rmse": team_views(summary["rmse"], team_output, nagent)}


def _fold(angle: float | None) -> float | None:
    return None if angle is None else min(angle, 180.0 - angle)


def _ratio(value: float | None, reference: float | None) -> float | None:
    return None if value is None or not reference else value / reference


def _z(value: float | None, center: float | None, sd: float | None) -> float | None:
    return None if value is None or center is None or not sd else (value - center) / sd


def verdict(z: float | None, anchor: str, *, angle: bool = False) -> str:
    """The verdict on a published number from its z-score under the prediction.

    Args:
      z: (published - predicted) / predicted sampling SD for the paper's
        trials; None without a published number or a prediction.
      anchor: the section of `DOC` that explains a difference.
      angle: a PC's angle, which is not scored (`side_by_side`).

    Returns:
      "matches within 2 SD (z = ...)" for abs(z) <= `Z_MATCH`, else "differs:
      z = ..., explained in docs/reproduction.md#anchor"; for an angle, "not
      scored: ..."; "no published number or prediction to compare" for None.
    """
    if angle:
        return ("not scored: the predicted PCs lie exactly along or orthogonal to span{1}, "
                f"where the angle has no delta-method SD; see {DOC}#{anchor}")
    if z is None:
        return "no published number or prediction to compare"
    if abs(z) <= Z_MATCH:
        return f"matches within {Z_MATCH:g} SD (z = {z:+.2f})"
    return f"differs: z = {z:+.3g}, explained in {DOC}#{anchor}"


def side_by_side(published: Mapping[str, Any], plants: Mapping[str, Mapping[str, Any]], *,
                 predicted: Mapping[str, Any] | None, sd_at: Mapping[str, Mapping[str, Any]],
                 nagent: int) -> list[dict]:
    """The rows of the side-by-side table.

    Args:
      published: `published()`: ``simulation`` and ``experiment`` trees.
      plants: plant name -> summary-schema dict with ``rmse`` as `team_views`.
      predicted: the prediction for the run's trials, ``rmse`` as
        `team_views`, or None without one (the columns that need it are None).
      sd_at: ``"published"`` and each plant name -> the predicted
        ``sampling_sd`` tree (``rmse`` as `team_views`) for that many trials:
        the paper's `PUBLISHED_TRIALS` and each plant's analysed trials.
      nagent: N, the number of PCs.

    Returns:
      One JSON-ready dict per `Row`: ``key``, ``label``, ``unit``,
      ``published_simulation``, ``published_experiment`` (as printed),
      ``predicted``, ``predicted_sd`` (for the run's trials), one value per
      plant, ``ratio`` {``predicted`` and each plant: value / published
      simulation}, ``z`` {each plant: (value - predicted) / SD for its trials;
      ``published``: (published simulation - predicted) / SD for 182 trials}
      and ``verdict``. Angles get no z-scores: the expected covariance has
      span{1} as an eigenvector (exactly 0 and 90 deg), where the angle's
      sampling distribution is one-sided and its delta-method SD vanishes.
    """
    rows = []
    for row in _rows(nagent):
        sim = _get(published["simulation"], row.published)
        exp = _get(published["experiment"], row.published)
        reference = _fold(sim) if row.angle else sim
        mean = None if predicted is None else _get(predicted, row.path)
        scored = predicted is not None and not row.angle
        z_pub = _z(reference, mean, _get(sd_at.get("published"), row.path)) if scored else None
        entry: dict[str, Any] = {
            "key": row.key, "label": row.label, "unit": row.unit,
            "published_simulation": sim, "published_experiment": exp, "predicted": mean,
            "predicted_sd": None if predicted is None else
            _get(predicted.get("sampling_sd"), row.path),
            "ratio": {"predicted": _ratio(mean, reference)}, "z": {}}
        for name, summary in plants.items():
            value = _get(summary, row.path)
            entry[name] = value
            entry["ratio"][name] = _ratio(value, reference)
            entry["z"][name] = _z(value, mean, _get(sd_at.get(name), row.path)) if scored \
                else None
        entry["z"]["published"] = z_pub
        entry["verdict"] = verdict(z_pub, row.anchor, angle=row.angle)
        rows.append(entry)
    return rows


def _cell(value: float | None, spec: str = ".5g") -> str:
    return "n/a" if value is None else format(value, spec)


def side_by_side_markdown(rows: Sequence[Mapping[str, Any]], plants: Sequence[str], *,
                          n_trials: int) -> str:
    """The side-by-side table of `side_by_side` rows and one verdict line per row, markdown.

    Args:
      rows: `side_by_side`'s rows.
      plants: the plant columns, in order.
      n_trials: the run's trials per plant (the predicted SD's K).

    Returns:
      A ``##`` section: the table, then the verdicts.
    """
    head = ["quantity", "unit", "published sim.", "published exp.",
            f"predicted +- SD (K = {n_trials})", "predicted / pub."]
    for name in plants:
        head += [name, f"{name} / pub.", f"z {name}"]
    head.append(f"z pub. (K = {PUBLISHED_TRIALS})")
    lines = ["## The paper side by side", "",
             "Published simulation and experiment (as printed; angles signed), the exact "
             "prediction of the ideal plant, and both plants' Monte Carlo runs. Ratios are to "
             "the published simulation value (angles folded to [0, 90] deg); z of a plant: "
             "(plant - predicted) / predicted SD for its trials; z pub.: (published - "
             f"predicted) / predicted SD for {PUBLISHED_TRIALS} trials. The paper's Tables II "
             "and III are trial means; the per-sample rows are compared with them too, to "
             f"show the difference ({DOC}).", "",
             "| " + " | ".join(head) + " |", "|---|---|" + "---:|" * (len(head) - 2)]
    for row in rows:
        predicted = _cell(row["predicted"])
        if row["predicted"] is not None and row["predicted_sd"] is not None:
            predicted += f" +- {_cell(row['predicted_sd'], '.2g')}"
        cells = [row["label"], row["unit"] or "-", _cell(row["published_simulation"], "g"),
                 _cell(row["published_experiment"], "g"), predicted,
                 _cell(row["ratio"]["predicted"], ".3g")]
        for name in plants:
            cells += [_cell(row[name]), _cell(row["ratio"][name], ".3g"),
                      _cell(row["z"][name], "+.2f")]
        cells.append(_cell(row["z"]["published"], "+.3g"))
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "### Verdicts", ""]
    lines += [f"- {row['label']}: {row['verdict']}" for row in rows]
    return "\n".join(lines) + "\n"

