"""reproduce side by side with the paper: reproduce.json's keys, the rows against their sources."""

from __future__ import annotations

import json

import pytest
from conftest import make_config

from ipms_mj import cli
from ipms_mj import compare as cmp_mod
from ipms_mj.analysis import SCHEMA_KEYS
from ipms_mj.compare.published import published
from ipms_mj.theory import predict

SHORT = ("trial.duration_s=3", "analysis.steady_s=[2,3]", "analysis.transient_s=[0.5,2]")
NTRIAL = 20
INTERFACE = {"n_trials", "seed", "config", "plants", "wall_s"}  # today's keys, kept
SIDE_BY_SIDE = {"published", "predicted", "ideal", "apparatus", "side_by_side"}


@pytest.fixture(scope="module")
def result() -> dict:
    return cmp_mod.reproduce(make_config(*SHORT), ntrial=NTRIAL, seed=3)


def test_reproduce_json_has_todays_keys_and_the_four_sources(result):
    data = json.loads(json.dumps(result, allow_nan=False))
    assert INTERFACE | SIDE_BY_SIDE == set(data)
    assert data["published"] == published()
    for plant in ("ideal", "apparatus"):
        assert set(SCHEMA_KEYS) <= set(data[plant])
        assert data[plant]["ucm"] == data["plants"][plant]["ucm"]
    assert {"sampling_sd", *SCHEMA_KEYS} - {"step_fit"} <= set(data["predicted"])


def test_rows_hold_the_predicted_and_simulated_numbers(result):
    expected = predict(make_config(*SHORT), ntrial=NTRIAL)
    rows = {row["key"]: row for row in result["side_by_side"]}
    row = rows["ucm.trial_means.v_ort"]
    assert row["predicted"] == expected["ucm"]["trial_means"]["v_ort"]
    assert row["predicted_sd"] == expected["sampling_sd"]["ucm"]["trial_means"]["v_ort"]
    assert row["ideal"] == result["ideal"]["ucm"]["trial_means"]["v_ort"]
    assert row["z"]["ideal"] == pytest.approx(
        (row["ideal"] - row["predicted"]) / row["predicted_sd"], rel=1e-12)
    assert row["ratio"]["apparatus"] == pytest.approx(row["apparatus"] / 0.0026, rel=1e-12)
    rmse = rows["rmse.sum.mean"]  # the run's team output is the average: the sum is N x
    assert rmse["ideal"] == pytest.approx(4 * result["ideal"]["rmse"]["mean"], rel=1e-12)
    assert rmse["predicted"] == pytest.approx(4 * expected["rmse"]["mean"], rel=1e-12)
    # Monte Carlo against the exact moments: z is about N(0, 1) for a correct prediction
    # (the delta-method SDs are first order in 1/K); 4 SD fails a right prediction with
    # probability 6e-5 per number, and the run is seeded.
    for key in ("rmse.average.mean", "ucm.across_trials.v_ucm", "ucm.pooled.v_ort",
                "ucm.trial_means.v_ucm", "pca.explained_variance_pct.3"):
        assert abs(rows[key]["z"]["ideal"]) < 4, key


def test_reproduce_md_has_the_table_and_one_verdict_per_row(tmp_path):
    out = tmp_path / "rep"
    argv = ["reproduce", "--trials", str(NTRIAL), "--seed", "3", "--out", str(out)]
    assert cli.main([*argv, "--set", *SHORT]) == 0
    data = json.loads((out / "reproduce.json").read_text())
    text = (out / "reproduce.md").read_text()
    assert "## The paper side by side" in text and text.count("## Table") == 3
    verdicts = [line for line in text.splitlines() if line.startswith("- ")]
    assert len(verdicts) == len(data["side_by_side"])
    rows = {row["key"]: row for row in data["side_by_side"]}
    # The per-sample V_ORT is an order of magnitude above the printed trial-mean value.
    assert rows["ucm.pooled.v_ort"]["verdict"].startswith("differs")
    assert f"- V_ORT, per sample (pooled): {rows['ucm.pooled.v_ort']['verdict']}" in verdicts
