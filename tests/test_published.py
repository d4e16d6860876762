"""The published numbers: the loader, and a consistency check of the paper's Table III."""

from __future__ import annotations

import pytest

from ipms_mj.analysis import SCHEMA_KEYS
from ipms_mj.compare.published import published


def test_loader_gives_the_printed_values_in_the_summary_schema():
    data = published()
    assert "Inter-Personal Motor Synergy and Consensus" in data["citation"]["model"]
    assert data["citation"]["experiment"] == "J Neurophysiol 126(5):1698, 2021"
    sim, exp = data["simulation"], data["experiment"]
    assert set(sim) <= set(SCHEMA_KEYS) and set(exp) <= set(SCHEMA_KEYS)
    assert sim["rmse"] == {"mean": 0.217, "se": 0.088}
    assert exp["rmse"] == {"mean": 0.246, "se": 0.094}
    assert sim["pca"]["trial_means"]["explained_variance_pct"] == [40.17, 33.23, 26.51, 0.09]
    assert exp["pca"]["trial_means"]["angle_deg"] == [87.68, 90.1, 87.4, 3.48]
    assert sim["ucm"]["trial_means"] == {"v_ucm": 2.6945, "v_ort": 0.0026, "dv": 1.3282}
    assert exp["ucm"]["trial_means"]["v_ucm"] == 2.2075
    table1 = data["table1"]
    assert (table1["zeta"], table1["omega_n_rad_s"], table1["eta"]) == (0.80, 7.86, 6)
    assert table1["team"] == {"mean": 0.43, "se": 0.02}
    assert [f["se"] for f in table1["fingers"]] == [0.01, 0.04, 0.01, 0.03]
    data["simulation"]["rmse"]["mean"] = 0.0  # a caller's change does not leak
    assert published()["simulation"]["rmse"]["mean"] == 0.217


@pytest.mark.parametrize("row", ["simulation", "experiment"])
def test_printed_dv_follows_from_printed_v_ucm_and_v_ort(row):
    # dV = (V_UCM/3 - V_ORT) / (V_TOT/4) with V_TOT = V_UCM + V_ORT (N = 4, n_ucm = 3,
    # n_ort = 1, variances as totals): recomputed from the printed V's, rounded to the
    # printed 4 decimals, it must give the printed dV. The printed V_ORT carries +-5e-5,
    # which moves dV by ~ +-1e-4 (d dV / d V_ORT ~ -2 N^-2), so a match to the last digit
    # also says the printed numbers are one consistent set, not rounded independently far.
    ucm = published()[row]["ucm"]["trial_means"]
    v_tot = ucm["v_ucm"] + ucm["v_ort"]
    dv = (ucm["v_ucm"] / 3 - ucm["v_ort"]) / (v_tot / 4)
    assert round(dv, 4) == ucm["dv"]
