"""The side-by-side table of reproduce: rows, ratios, z-scores and verdicts on known dicts."""

from __future__ import annotations

import copy
import re

import pytest

from ipms_mj.compare import side_by_side as sbs
from ipms_mj.compare.published import published

N = 4
UCM = {"v_ucm": 2.0, "v_ort": 0.004, "v_tot": 2.004, "dv": 1.32, "dvz": 1.9}
PCA = {"explained_variance_pct": [40.0, 33.0, 26.0, 1.0], "angle_deg": [89.0, 88.0, 89.5, 1.0]}


def summary(scale: float = 1.0, *, team_output: str = "average") -> dict:
    """A summary-schema dict whose every number is `scale` times a fixed one."""
    rmse = {"mean": 0.1 * scale, "se": 0.01 * scale}
    if team_output == "sum":
        rmse = {k: N * v for k, v in rmse.items()}
    ucm = {k: v * scale for k, v in UCM.items()}
    pca = {k: [x * scale for x in v] for k, v in PCA.items()}
    return {"n_trials": 10, "rmse": rmse,
            "pca": {**pca, "trial_means": copy.deepcopy(pca)},
            "ucm": {"across_trials": ucm, "pooled": dict(ucm), "trial_means": dict(ucm)}}


def views(tree: dict, team_output: str = "average") -> dict:
    return sbs.with_team_views(tree, team_output, N)


@pytest.fixture
def rows() -> list[dict]:
    pred = views(summary())
    sd = views(summary(0.1))  # every SD is 10 % of the predicted value
    pred["sampling_sd"] = sd
    plants = {"ideal": views(summary(1.2)), "apparatus": views(summary(0.5, team_output="sum"),
                                                              "sum")}
    return sbs.side_by_side(published(), plants, predicted=pred,
                            sd_at={"published": views(summary(0.5)), "ideal": sd,
                                   "apparatus": sd}, nagent=N)


def by_key(rows: list[dict]) -> dict[str, dict]:
    return {row["key"]: row for row in rows}


def test_sum_rmse_is_n_times_the_average_from_either_team_output():
    avg = sbs.team_views({"mean": 0.1, "se": 0.02}, "average", N)
    from_sum = sbs.team_views({"mean": 0.4, "se": 0.08}, "sum", N)
    for team in ("average", "sum"):
        assert avg[team] == pytest.approx(from_sum[team])
    assert avg["sum"] == pytest.approx({"mean": 0.4, "se": 0.08})
    assert sbs.team_views({"mean": 0.1, "se": None}, "average", N)["sum"]["se"] is None


def test_rows_cover_rmse_pca_and_ucm_per_sample_and_trial_means(rows):
    keys = [row["key"] for row in rows]
    assert len(keys) == len(set(keys)) == 4 + 2 * 2 * N + 3 * 3
    for key in ("rmse.sum.se", "pca.angle_deg.3", "pca.trial_means.explained_variance_pct.0",
                "ucm.across_trials.dv", "ucm.pooled.v_ucm", "ucm.trial_means.v_ort"):
        assert key in keys


def test_ratios_and_z_scores_are_the_known_ones(rows):
    row = by_key(rows)["ucm.trial_means.v_ucm"]
    assert row["published_simulation"] == 2.6945 and row["published_experiment"] == 2.2075
    assert row["predicted"] == 2.0 and row["predicted_sd"] == pytest.approx(0.2)
    assert row["ideal"] == pytest.approx(2.4)
    assert row["ratio"]["ideal"] == pytest.approx(2.4 / 2.6945)
    assert row["ratio"]["predicted"] == pytest.approx(2.0 / 2.6945)
    assert row["z"]["ideal"] == pytest.approx((2.4 - 2.0) / 0.2)  # 2
    assert row["z"]["apparatus"] == pytest.approx((1.0 - 2.0) / 0.2)  # -5
    # published z uses the SD for the paper's trials (here 1.0 = 0.5 x 2.0)
    assert row["z"]["published"] == pytest.approx((2.6945 - 2.0) / 1.0)
    assert row["verdict"] == "matches within 2 SD (z = +0.69)"
    rmse = by_key(rows)["rmse.sum.mean"]  # the apparatus summary was given as the sum
    assert rmse["apparatus"] == pytest.approx(N * 0.05) and rmse["predicted"] == pytest.approx(0.4)
    assert rmse["published_simulation"] == 0.217  # the printed RMSE, whichever team output
    assert rmse["z"]["published"] == pytest.approx((0.217 - 0.4) / (0.5 * 0.4))


def test_angles_are_folded_before_comparing_and_not_scored(rows):
    row = by_key(rows)["pca.trial_means.angle_deg.0"]
    assert row["published_simulation"] == 90.74  # as printed
    assert row["ratio"]["predicted"] == pytest.approx(89.0 / (180 - 90.74))
    assert row["ratio"]["ideal"] == pytest.approx(1.2 * 89.0 / (180 - 90.74))
    assert row["z"] == {"ideal": None, "apparatus": None, "published": None}
    assert row["verdict"].startswith("not scored") and row["verdict"].endswith("#pca-angles")


def test_verdicts_name_the_z_score_and_the_section():
    assert sbs.verdict(1.99, "rmse") == "matches within 2 SD (z = +1.99)"
    assert sbs.verdict(-2.0, "rmse") == "matches within 2 SD (z = -2.00)"
    text = sbs.verdict(-14.2, "per-sample-statistics")
    assert text == "differs: z = -14.2, explained in docs/reproduction.md#per-sample-statistics"
    assert sbs.verdict(None, "rmse") == "no published number or prediction to compare"


def test_without_a_prediction_only_ratios_are_given():
    plants = {"ideal": views(summary())}
    rows = sbs.side_by_side(published(), plants, predicted=None, sd_at={}, nagent=N)
    row = by_key(rows)["ucm.pooled.v_ort"]
    assert row["predicted"] is None and row["z"] == {"ideal": None, "published": None}
    assert row["ratio"]["ideal"] == pytest.approx(0.004 / 0.0026)
    assert row["verdict"].startswith("no published number")


def test_markdown_has_one_table_line_and_one_verdict_per_row(rows):
    text = sbs.side_by_side_markdown(rows, ["ideal", "apparatus"], n_trials=10)
    table = [line for line in text.splitlines() if line.startswith("| ")]
    assert len(table) == 1 + len(rows)  # the header, then one line per row
    assert all(line.count("|") == table[0].count("|") for line in table)
    verdicts = re.findall(r"^- .*: (matches|differs|not scored)", text, flags=re.MULTILINE)
    assert len(verdicts) == len(rows)
    assert "| V_ORT, trial means | N^2 | 0.0026 | 0.002 | 0.004 +- 0.0004 |" in text
