"""summarize: the JSON schema, the choices it applies, its report, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ipms_mj.analysis import SCHEMA_KEYS, AnalysisError, format_report, step_response, summarize

FS_HZ = 200.0
WINDOWS = {"steady": (3.0, 5.0), "transient": (1.0, 3.0), "step_window": (0.0, 1.5)}
N = 4


def _batch(ntrial=8, seed=0, nstep=1001):
    """Model-like forces: a 2nd-order rise to 5 N per finger, UCM-heavy variability."""
    rng = np.random.default_rng(seed)
    t = np.arange(nstep) / FS_HZ
    rise = step_response(t, 0.72, 9.0)
    shares = 0.25 + rng.normal(0.0, 0.02, (ntrial, N))
    shares /= shares.sum(axis=1, keepdims=True)
    force = 4 * 5.0 * rise[None, :, None] * shares[:, None, :]
    force += rng.normal(0.0, 0.05, force.shape)
    return t, force


def _schema(summary):
    return {k: summary[k] for k in SCHEMA_KEYS}


def test_schema_keys_and_json():
    t, force = _batch()
    summary = summarize(t, force, target_force_n=5.0, **WINDOWS)
    assert list(summary)[:len(SCHEMA_KEYS)] == list(SCHEMA_KEYS)
    assert set(summary["rmse"]) == {"mean", "se", "per_trial"}
    assert set(summary["pca"]) == {"explained_variance_pct", "angle_deg", "trial_means"}
    assert set(summary["pca"]["trial_means"]) == {"explained_variance_pct", "angle_deg"}
    assert set(summary["ucm"]) == {"across_trials", "pooled", "trial_means"}
    for mode in summary["ucm"].values():
        assert set(mode) == {"v_ucm", "v_ort", "v_tot", "dv", "dvz"}
    assert set(summary["step_fit"]) == {"zeta", "omega_n"}
    for param in summary["step_fit"].values():
        assert set(param) == {"mean", "sd"}
    assert set(summary["estimates"]) == {"c_m", "transient_var_n2", "r"}
    assert summary["n_trials"] == 8 and len(summary["rmse"]["per_trial"]) == 8
    assert np.shape(summary["estimates"]["c_m"]) == (N, N)
    text = json.dumps(summary, allow_nan=False)  # no NaN or inf
    assert json.loads(text) == summary
    _assert_plain(summary)


def _assert_plain(value):
    """Only built-in types (no numpy scalars, which merely subclass float)."""
    if isinstance(value, dict):
        for key, item in value.items():
            assert type(key) is str
            _assert_plain(item)
    elif isinstance(value, list):
        for item in value:
            _assert_plain(item)
    else:
        assert value is None or type(value) in (bool, int, float, str), (value, type(value))


def test_numbers_follow_from_the_planted_data():
    t, force = _batch(ntrial=30)
    s = summarize(t, force, target_force_n=5.0, **WINDOWS)
    # Shares sum to 1, so across trials the variability is in the UCM: a strong synergy.
    assert s["ucm"]["across_trials"]["dv"] > 1.0
    assert s["pca"]["angle_deg"][-1] < 10.0  # the least-variance PC is near span{1}
    assert_allclose(sum(s["pca"]["explained_variance_pct"]), 100.0)
    assert_allclose(s["step_fit"]["zeta"]["mean"], 0.72, atol=0.03)
    assert_allclose(s["step_fit"]["omega_n"]["mean"], 9.0, atol=0.3)
    per_trial = np.array(s["rmse"]["per_trial"])
    assert s["rmse"]["se"] == pytest.approx(per_trial.std(ddof=1) / np.sqrt(30))


def test_team_output_sum_scales_rmse_by_n():
    t, force = _batch()
    avg = summarize(t, force, target_force_n=5.0, **WINDOWS)
    total = summarize(t, force, target_force_n=5.0, team_output="sum", **WINDOWS)
    assert_allclose(total["rmse"]["per_trial"], np.multiply(avg["rmse"]["per_trial"], N))
    assert total["settings"]["team_output"] == "sum"


def test_filter_choice_is_applied_and_reported():
    t, force = _batch()
    raw = summarize(t, force, target_force_n=5.0, filter_hz=None, **WINDOWS)
    filtered = summarize(t, force, target_force_n=5.0, **WINDOWS)
    assert raw["settings"]["filter"] is None
    assert filtered["settings"]["filter"]["zero_phase_gain_at_cutoff_db"] == pytest.approx(
        -6.02, abs=0.005)
    # White noise of 0.05 N per finger over 0-100 Hz; a 15 Hz filter keeps ~15 % of it.
    assert filtered["estimates"]["transient_var_n2"] < 0.5 * raw["estimates"]["transient_var_n2"]
    zero_phase = summarize(t, force, target_force_n=5.0, cutoff_convention="zero_phase",
                           **WINDOWS)
    assert zero_phase["settings"]["filter"]["zero_phase_gain_at_cutoff_db"] == pytest.approx(
        -3.01, abs=0.005)


def test_outliers_are_reported_and_dropped_only_on_request():
    t, force = _batch()
    force[3, :, 1] = 0.4
    kept = summarize(t, force, target_force_n=5.0, **WINDOWS)
    assert kept["n_trials"] == 8
    assert kept["trials"]["outliers"]["trial_ids"] == [3]
    assert kept["trials"]["outliers"]["reasons"][0].startswith("trial 3: mean force below 1 N")
    dropped = summarize(t, force, target_force_n=5.0, drop_outliers=True,
                        trial_ids=range(10, 18), **WINDOWS)
    assert dropped["n_trials"] == 7 and dropped["trials"]["n_in"] == 8
    outliers = dropped["trials"]["outliers"]
    assert {k: outliers[k] for k in ("threshold_n", "dropped", "trial_ids")} == {
        "threshold_n": 1.0, "dropped": True, "trial_ids": [13]}
    assert len(outliers["reasons"]) == 1
    assert outliers["reasons"][0].startswith("trial 13: mean force below 1 N")
    assert 13 not in dropped["trials"]["ids"]
    clean = summarize(t, np.delete(force, 3, axis=0), target_force_n=5.0, **WINDOWS)
    assert _schema(dropped) == _schema(clean)


def test_two_row_jacobian_and_series():
    t, force = _batch()
    jac = [[1, 1, 1, 1], [-1, -1, 1, 1]]
    s = summarize(t, force, target_force_n=5.0, jacobian=jac, series=True, **WINDOWS)
    assert s["details"]["ucm"] == {"n_ucm": 2, "n_ort": 2, "dv_bounds": [-2.0, 2.0]}
    assert len(s["series"]["v_ucm"]) == 401  # 3-5 s at 200 Hz, both ends included
    assert_allclose(np.mean(s["series"]["v_ucm"]), s["ucm"]["across_trials"]["v_ucm"])
    json.dumps(s, allow_nan=False)


def test_dvz_is_null_at_a_bound():
    t, force = _batch()
    force[:] = force.mean(axis=2, keepdims=True)  # every finger equal: variance only in ORT
    s = summarize(t, force, target_force_n=5.0, filter_hz=None, **WINDOWS)
    assert s["ucm"]["pooled"]["dv"] == pytest.approx(-N)
    assert s["ucm"]["pooled"]["dvz"] is None
    assert "-inf" in format_report(s)


def test_report_shows_the_numbers():
    t, force = _batch()
    s = summarize(t, force, target_force_n=5.0, **WINDOWS)
    report = format_report(s)
    assert f"{s['ucm']['across_trials']['dv']:.3f}" in report
    assert f"{s['rmse']['mean']:.4g}" in report
    assert "zeta" in report and "C_m" in report and "-6.02 dB" in report
    assert format_report(_schema(s))  # the schema alone (JSON from elsewhere) also formats


@pytest.mark.parametrize(("change", "match"), [
    ({"steady": (3.0, 6.0)}, r"steady must lie within the data, \[0, 5\] s, got \[3, 6\] s"),
    ({"transient": (-2.0, 1.0)}, r"transient must lie within the data"),
    ({"step_window": (4.0, 2.0)}, r"step_window must be \(start, stop\) with start < stop"),
    ({"jacobian": np.ones((1, 3))}, r"jacobian .* nagent = 4 .* got shape \(1, 3\)"),
    ({"filter_hz": 150.0}, r"cut-off must lie in \(0, fs/2\) = \(0, 100\) Hz, got 150 Hz"),
    ({"team_output": "mean"}, r"team_output must be one of \['average', 'sum'\], got 'mean'"),
    ({"pca_deviations": "x"}, r"pca_deviations must be one of \['across_trials', 'pooled', "),
    ({"cutoff_convention": "x"}, r"cutoff_convention must be one of \['single_pass', "),
    ({"target_force_n": float("nan")}, r"target_force_n must be a finite number, got nan"),
    ({"step_fit_rate_hz": 0.0}, r"step_fit_rate_hz must be a finite number > 0, got 0.0"),
    ({"filter_order": 1.5}, r"filter order must be an integer >= 1, got 1.5"),
])
def test_bad_arguments_error(change, match):
    t, force = _batch()
    kwargs = {"target_force_n": 5.0, **WINDOWS, **change}
    with pytest.raises(AnalysisError, match=match):
        summarize(t, force, **kwargs)


def test_bad_arrays_error():
    t, force = _batch()
    bad = force.copy()
    bad[2, 50, 3] = np.nan
    with pytest.raises(AnalysisError, match=r"force must be finite; 1 samples are not, the "
                                            r"first at trial 2, sample 50, finger 3: nan"):
        summarize(t, bad, target_force_n=5.0, **WINDOWS)
    with pytest.raises(AnalysisError, match=r"t must have shape \(1001,\)"):
        summarize(t[:-1], force, target_force_n=5.0, **WINDOWS)
    t_bad = t.copy()
    t_bad[500:] += 0.002
    with pytest.raises(AnalysisError, match=r"t must be increasing and uniform .* step 499"):
        summarize(t_bad, force, target_force_n=5.0, **WINDOWS)
    with pytest.raises(AnalysisError, match=r"shape \(ntrial, nstep, nagent\), got shape"):
        summarize(t, force[0], target_force_n=5.0, **WINDOWS)
    low = force.copy()
    low[:, :, 0] = 0.5
    with pytest.raises(AnalysisError, match=r"after dropping 8 outlier trials of 8 .* got 0"):
        summarize(t, low, target_force_n=5.0, drop_outliers=True, **WINDOWS)


def test_one_trial_has_no_statistics_across_trials():
    t, force = _batch()
    one = summarize(t, force[:1], target_force_n=5.0, **WINDOWS)
    assert set(one["ucm"]["across_trials"].values()) == {None}
    assert one["rmse"]["se"] is None and one["step_fit"]["zeta"]["sd"] is None
    both = summarize(t, force[:2], target_force_n=5.0, **WINDOWS)
    assert one["rmse"]["per_trial"] == both["rmse"]["per_trial"][:1]
    json.dumps(one, allow_nan=False)
    assert "needs 2 or more trials" in format_report(one)


def test_transient_variance_is_named_apart_from_the_ucm_ratio():
    # estimates.r (the noise variance R) reads as the UCM ratio r: its name is
    # transient_var_n2, "r" an alias kept for old scripts; the readers use the name.
    from ipms_mj.compare.comparison import _analysis_rows  # noqa: PLC0415 (a reader)

    t, force = _batch()
    summary = summarize(t, force, target_force_n=5.0, **WINDOWS)
    est = summary["estimates"]
    assert est["transient_var_n2"] == np.mean(summary["details"]["estimates"]["r_per_finger"])
    assert est["r"] == est["transient_var_n2"]
    del est["r"]
    assert f"{est['transient_var_n2']:.4g} N^2" in format_report(summary)
    assert ("R (transient variance)", "N^2", est["transient_var_n2"]) in _analysis_rows(summary)
