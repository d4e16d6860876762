"""The seesaw's two tasks in the summary: force + moment UCM and the covariance between persons."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_config
from numpy.testing import assert_allclose
from scipy.linalg import hadamard

from ipms_mj.analysis import step_response, summarize, summarize_chunks
from ipms_mj.analysis.batch import summarize_trial_chunks
from ipms_mj.analysis.two_task import persons, two_task_keys

FS_HZ = 200.0
ARM_M = 0.25
ARMS = (-ARM_M, -ARM_M, ARM_M, ARM_M)
NAMES = ("a_index", "a_middle", "b_index", "b_middle")
WINDOWS = {"steady": (3.0, 5.0), "transient": (1.0, 3.0), "step_window": (0.0, 1.5)}
# Orthonormal directions: total force (ORT of 1^T), moment (ORT of l^T), two that change neither.
FORCE = np.array([1.0, 1.0, 1.0, 1.0]) / 2
MOMENT = np.array([-1.0, -1.0, 1.0, 1.0]) / 2
WITHIN_A = np.array([1.0, -1.0, 0.0, 0.0]) / np.sqrt(2)
WITHIN_B = np.array([0.0, 0.0, 1.0, -1.0]) / np.sqrt(2)
PLANTED_N2 = {"force": 0.5, "moment": 1.5, "within_a": 3.0, "within_b": 1.0}
"""Variance across trials along each direction, N^2."""


def _planted(ntrial=8, nstep=1001):
    """Trials whose steady forces differ by offsets with exactly the planted covariance.

    Each trial is a common rise to 5 N per finger plus a constant offset
    sum_d c_d[k] dir_d; the c_d are scaled rows of a Hadamard matrix (mean 0,
    mutually orthogonal), so their sample covariance across the trials is
    exactly diag(PLANTED_N2) in the basis of the four directions.
    """
    t = np.arange(nstep) / FS_HZ
    rows = hadamard(ntrial)[1:5].astype(float)  # mean 0, orthogonal, sum of squares ntrial
    offsets = np.zeros((ntrial, 4))
    for row, direction, var in zip(rows, (FORCE, MOMENT, WITHIN_A, WITHIN_B),
                                   PLANTED_N2.values(), strict=True):
        offsets += np.sqrt(var * (ntrial - 1) / ntrial) * row[:, None] * direction
    force = 5.0 * step_response(t, 0.72, 9.0)[None, :, None] + offsets[:, None, :]
    return t, force


def _extra(tot):
    return two_task_keys(tot, ARMS, NAMES, force_moment=True, persons_block=True)


def _run(force, t, size=None, **kw):
    ids = np.arange(len(force))
    size = size or len(force)
    chunks = ((ids[i:i + size], force[i:i + size]) for i in range(0, len(force), size))
    return summarize_chunks(t, chunks, target_force_n=5.0, filter_hz=None, agent_names=NAMES,
                            extra=_extra, **WINDOWS, **kw)


# Tolerance: the planted covariance is exact; sums of a few thousand O(1) terms lose at
# most ~1e-13 relative in float64.
RTOL = 1e-10


def test_planted_covariance_gives_the_known_indices():
    t, force = _planted()
    got = _run(force, t)
    fm = got["ucm_force_moment"]
    for mode in ("across_trials", "trial_means"):
        # V_UCM = 3 + 1, V_ORT = 0.5 + 1.5; dV = (4/2 - 2/2) / (6/4) = 2/3.
        assert_allclose([fm[mode]["v_ucm"], fm[mode]["v_ort"], fm[mode]["dv"]],
                        [4.0, 2.0, 2 / 3], rtol=RTOL)
        between = got["between_persons"][mode]
        # A = F0 + F1 and B = F2 + F3 move together along FORCE, oppositely along MOMENT,
        # not at all along WITHIN_A/B: var 0.5 + 1.5 each, cov 0.5 - 1.5.
        assert_allclose([between["var_a_n2"], between["var_b_n2"], between["cov_ab_n2"],
                         between["corr_ab"]], [2.0, 2.0, -1.0, -0.5], rtol=RTOL)
        dv = got["between_persons"]["dv"]
        # force: V_ORT 0.5 of 6, dV = (5.5/3 - 0.5)/1.5 = 8/9; moment: V_ORT 1.5, dV = 0.
        assert_allclose([dv["force"][mode], dv["force_moment"][mode]], [8 / 9, 2 / 3],
                        rtol=RTOL)
        assert abs(dv["moment"][mode]) < 1e-12
    # Pooled: no within-trial scatter, so T (K - 1) / (K T - 1) of the across-trials covariance.
    nsteady, ntrial = 401, 8
    scale = nsteady * (ntrial - 1) / (ntrial * nsteady - 1)
    assert_allclose(got["between_persons"]["pooled"]["cov_ab_n2"], -scale, rtol=RTOL)
    assert got["between_persons"]["persons"] == {"a": list(NAMES[:2]), "b": list(NAMES[2:])}
    assert got["between_persons"]["dv_bounds"]["force_moment"] == [-2.0, 2.0]
    # The force row is the summary's own total-force UCM.
    assert_allclose(got["ucm"]["across_trials"]["dv"], 8 / 9, rtol=RTOL)


def test_force_moment_ucm_equals_summarize_with_that_jacobian_and_any_chunking():
    t, force = _planted()
    rng = np.random.default_rng(5)
    force = force + rng.normal(0.0, 0.05, force.shape)  # within-trial noise too
    whole = _run(force, t)
    direct = summarize(t, force, target_force_n=5.0, filter_hz=None, **WINDOWS,
                       jacobian=[[1, 1, 1, 1], list(ARMS)])
    for mode, ucm in whole["ucm_force_moment"].items():
        for key, value in ucm.items():
            assert_allclose(value, direct["ucm"][mode][key], rtol=RTOL, err_msg=f"{mode}.{key}")
    chunked = _run(force, t, size=3)
    for key in ("ucm_force_moment", "between_persons"):
        assert chunked[key].keys() == whole[key].keys()
    assert_allclose(chunked["between_persons"]["across_trials"]["cov_ab_n2"],
                    whole["between_persons"]["across_trials"]["cov_ab_n2"], rtol=RTOL)


def test_one_trial_leaves_the_across_trial_modes_null():
    t, force = _planted()
    got = _run(force[:1], t)
    assert got["ucm_force_moment"]["trial_means"]["dv"] is None
    assert got["between_persons"]["across_trials"] is None
    assert abs(got["between_persons"]["pooled"]["var_a_n2"]) < 1e-12  # constant: no scatter


def test_persons_need_both_sides():
    with pytest.raises(ValueError, match="lever_arms_m must put each finger"):
        persons([0.1, 0.2, 0.3, 0.4])


@pytest.mark.parametrize(("settings", "keys"), [
    ((), set()),
    (("apparatus.condition='moving'",), {"ucm_force_moment", "between_persons"}),
    (("task.jacobian='force_moment'",), {"ucm_force_moment", "between_persons"}),
])
def test_batch_summary_adds_the_keys_only_where_the_moment_is_a_task(settings, keys):
    cfg = make_config("trial.duration_s=5", "trial.control_rate_hz=200",
                      "analysis.steady_s=[3, 5]", "analysis.transient_s=[1, 3]", *settings)
    t, force = _planted()
    chunk = [(np.arange(8), force, np.zeros(8, dtype=bool))]
    got = summarize_trial_chunks(t, chunk, cfg, agent_names=NAMES)
    plain = summarize_trial_chunks(t, chunk, make_config(
        "trial.duration_s=5", "trial.control_rate_hz=200", "analysis.steady_s=[3, 5]",
        "analysis.transient_s=[1, 3]"), agent_names=NAMES)
    assert set(got) - set(plain) == keys
    asked = summarize_trial_chunks(t, chunk, cfg, agent_names=NAMES, between_persons=True)
    assert "between_persons" in asked


def test_compare_rows_and_reproduce_tables_carry_the_between_person_block():
    from ipms_mj.compare import study_tables  # noqa: PLC0415
    from ipms_mj.compare.moving import between_persons_markdown, two_task_rows  # noqa: PLC0415

    cfg = make_config("trial.duration_s=5", "trial.control_rate_hz=200",
                      "analysis.steady_s=[3, 5]", "analysis.transient_s=[1, 3]",
                      "analysis.filter_hz=0")
    t, force = _planted()
    summary = summarize_trial_chunks(t, [(np.arange(8), force, np.zeros(8, dtype=bool))], cfg,
                                     agent_names=NAMES, between_persons=True)
    rows = {name: value for name, _, value in two_task_rows(summary)}
    assert_allclose(rows["persons trial_means cov(F_A, F_B)"], -1.0, rtol=RTOL)
    assert_allclose(rows["dV force_moment across_trials"], 2 / 3, rtol=RTOL)
    tables = study_tables(summary)
    assert "ucm_force_moment" not in tables  # FIXED, total law: the moment is no task
    lines = between_persons_markdown({"ideal": tables, "apparatus": tables})
    assert "| ideal | trial_means | -1 | -0.500 | 0.889 | 0.000 | 0.667 |" in lines
    assert two_task_rows({}) == [] and between_persons_markdown({"ideal": {}}) == []


def test_jackknife_downdates_equal_recomputing_without_each_trial():
    from ipms_mj.analysis.jackknife import (  # noqa: PLC0415
        jackknife,
        leave_one_out,
        two_task_statistic,
    )

    rng = np.random.default_rng(9)
    steady = rng.normal(size=(6, 50, 4)) + rng.normal(size=(6, 1, 4))
    loo = leave_one_out(steady)
    for k in range(6):
        rest = np.delete(steady, k, axis=0)
        dev = rest - rest.mean(axis=0)
        across = np.einsum("kji,kjl->il", dev, dev) / (50 * 4)
        # Downdate vs recomputation: the same sums in another order, ~1e-15 relative.
        assert_allclose(loo["across_trials"][1][k], across, rtol=1e-10, atol=1e-12)
        assert_allclose(loo["trial_means"][1][k], np.cov(rest.mean(axis=1).T), rtol=1e-10,
                        atol=1e-12)
    got = jackknife(steady, two_task_statistic(ARMS))
    stat = two_task_statistic(ARMS)
    thetas = np.array([stat(np.cov(np.delete(steady, k, 0).mean(axis=1).T))["cov_ab_n2"]
                       for k in range(6)])
    assert_allclose(got["trial_means"]["cov_ab_n2"]["sd"],
                    np.sqrt(5 / 6 * np.sum((thetas - thetas.mean()) ** 2)), rtol=1e-9)
    assert got["trial_means"]["cov_ab_n2"]["value"] == stat(loo["trial_means"][0])["cov_ab_n2"]


def test_compare_in_moving_with_the_two_task_law_puts_both_plants_side_by_side(tmp_path):
    import json  # noqa: PLC0415

    from ipms_mj import cli  # noqa: PLC0415

    out = tmp_path / "cmp"
    assert cli.main(["compare", "--trials", "3", "--no-rrd", "--out", str(out),
                     "--set", "trial.duration_s=1", "trial.control_rate_hz=200",
                     "analysis.steady_s=[0.5,1]", "analysis.transient_s=[0.2,0.5]",
                     "--set", "apparatus.condition=moving",
                     "--set", "task.jacobian=force_moment"]) == 0
    got = json.loads((out / "compare.json").read_text())
    for plant in ("ideal", "apparatus"):
        assert got[plant]["ucm_force_moment"]["across_trials"]["dv"] is not None
        assert got[plant]["between_persons"]["persons"]["a"] == ["a_index", "a_middle"]
    assert "| persons trial_means cov(F_A, F_B) | N^2 |" in (out / "compare.md").read_text()
