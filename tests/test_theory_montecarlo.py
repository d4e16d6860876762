"""`predict` against Monte Carlo batches of the ideal plant, analysed as `batch` does.

Each case runs K = 1000 trials of 2 s (steady window 1-2 s, where the slow
disagreement modes are far from stationary: the prediction is time-varying)
and compares every predicted number with the batch's, |MC - predicted| <
4 SD, the SD being predict's own sampling SD for K trials. For a statistic
near normal, P(|z| > 4) = 6e-5, so the ~40 comparisons of a case fail by
chance with probability ~0.3 % (seeded: the outcome is fixed); the 4 also
absorbs the SD's own approximation (delta method, grid: a few %), and the SDs
themselves are checked against the spread in the sample (`test_sampling_sd`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ipms_mj import config as config_mod
from ipms_mj import runner
from ipms_mj.analysis import lowpass, trial_means, window_slice
from ipms_mj.analysis.pca import pca_from_covariance
from ipms_mj.analysis.ucm import subspaces, ucm_from_covariance
from ipms_mj.batch_summary import summarize_trials
from ipms_mj.theory import predict
from ipms_mj.trials import AGENT_SIGNALS

NTRIAL = 1000
Z_MAX = 4.0
SHORT = ["trial.duration_s=2.0", "analysis.steady_s=[1.0,2.0]", "analysis.transient_s=[0.5,1.0]"]
CASES = {
    "complete4_sampled": [],
    "complete4_sampled_unfiltered_sum": ["analysis.filter_hz=0", "analysis.team_output=sum"],
    "ring4_fixed": ["consensus.graph=ring", "shares.fixed=[0.4,0.3,0.2,0.1]"],
    # the two-task law: the moment held twice as fast, shares sampled onto l^T s = 0
    "complete4_force_moment_sampled": ["task.jacobian=force_moment",
                                       "task.moment_bandwidth_ratio=2"],
    "complete3_sampled": ['agents.names=["a","b","c"]',
                          "shares.covariance=[[0.010,0.002,-0.003],[0.002,0.012,-0.004],"
                          "[-0.003,-0.004,0.015]]"],
}


@dataclasses.dataclass
class Case:
    config: config_mod.Config
    summary: dict
    steady: np.ndarray  # (K, W, N) filtered steady-window forces
    pred: dict


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request) -> Case:
    cfg = config_mod.from_dict(config_mod.parse_set(SHORT + CASES[request.param]))
    parts, last = [], None
    for first in range(0, NTRIAL, 250):  # chunks: only the forces are kept
        last = runner.run(cfg, ntrial=250, seed=11, first_trial=first)
        parts.append(np.array(last.force))
    force = np.concatenate(parts)
    trials = dataclasses.replace(
        last, signals=dict.fromkeys(AGENT_SIGNALS, force), shares=np.zeros((NTRIAL, cfg.nagent)),
        trial_index=np.arange(NTRIAL), failed=np.zeros(NTRIAL, dtype=bool), failures={},
        extra={})
    summary = summarize_trials(trials, cfg)
    filtered = (lowpass(force, cfg.trial.control_rate_hz, cutoff_hz=cfg.analysis.filter_hz)
                if cfg.analysis.filter_hz else force)
    steady = filtered[:, window_slice(last.t, cfg.analysis.steady_s, name="steady")]
    return Case(cfg, summary, steady, predict(cfg, ntrial=NTRIAL))


def _check(name: str, measured, predicted, sd) -> None:
    measured, predicted, sd = (np.asarray(v, dtype=float) for v in (measured, predicted, sd))
    z = (measured - predicted) / sd
    assert np.all(np.abs(z) < Z_MAX), f"{name}: MC {measured}, predicted {predicted}, z {z}"


def _pca_separated(pcs: dict, sd: dict) -> bool:
    """PCA percentages are order statistics: compare only eigenvalues apart by 4 SD."""
    var, spread = np.array(pcs["variances_n2"]), np.array(sd["variances_n2"])
    return bool(np.all(-np.diff(var) > Z_MAX * (spread[:-1] + spread[1:])))


def test_summary_numbers(case: Case):
    s, p, sd = case.summary, case.pred, case.pred["sampling_sd"]
    _check("rmse.mean", s["rmse"]["mean"], p["rmse"]["mean"], sd["rmse"]["mean"])
    _check("rmse.se", s["rmse"]["se"], p["rmse"]["se"], sd["rmse"]["se"])
    for mode in ("across_trials", "pooled"):
        for key in ("v_ucm", "v_ort", "v_tot", "dv", "dvz"):
            _check(f"ucm.{mode}.{key}", s["ucm"][mode][key], p["ucm"][mode][key],
                   sd["ucm"][mode][key])
    _check("c_m", s["estimates"]["c_m"], p["estimates"]["c_m"], sd["estimates"]["c_m"])
    if _pca_separated(p["pca"], sd["pca"]):
        _check("pca", s["pca"]["explained_variance_pct"], p["pca"]["explained_variance_pct"],
               sd["pca"]["explained_variance_pct"])


def test_trial_means(case: Case):
    """Trial means as the analysis computes them: filtered force's window mean, K-1 dof."""
    cov = np.cov(trial_means(case.steady), rowvar=False, ddof=1)
    res = ucm_from_covariance(cov, subspaces(case.config.nagent))
    p, sd = case.pred["ucm"]["trial_means"], case.pred["sampling_sd"]["ucm"]["trial_means"]
    for key in ("v_ucm", "v_ort", "v_tot", "dv", "dvz"):
        _check(f"ucm.trial_means.{key}", getattr(res, key), p[key], sd[key])
    pcs, pcs_sd = case.pred["pca"]["trial_means"], case.pred["sampling_sd"]["pca"]["trial_means"]
    if _pca_separated(pcs, pcs_sd):
        _check("pca.trial_means", pca_from_covariance(cov).explained_variance_pct,
               pcs["explained_variance_pct"], pcs_sd["explained_variance_pct"])


def test_sampling_sd(case: Case):
    """The predicted SDs against the spread of the trials' own contributions.

    V = sum_k q_k / (K - 1) with q_k trial k's squared deviations (ORT or UCM
    projection), so SD(V) ~ sd_k(q_k) sqrt(K) / (K - 1). That estimate has a
    relative SE of sqrt((kurtosis(q) - 1) / (4K)) < 5 % here; 15 % leaves room
    for the SD's own approximations (docs/theory.md: a few %).
    """
    sub = subspaces(case.config.nagent)
    k = NTRIAL
    across = case.steady - case.steady.mean(axis=0)
    means = trial_means(case.steady)
    means = means - means.mean(axis=0)
    for basis, key in ((sub.ucm, "v_ucm"), (sub.ort, "v_ort")):
        q_across = np.einsum("kjb,kjb->k", across @ basis, across @ basis) / across.shape[1]
        q_means = np.sum((means @ basis) ** 2, axis=1)
        for q, mode in ((q_across, "across_trials"), (q_means, "trial_means")):
            estimate = np.std(q, ddof=1) * np.sqrt(k) / (k - 1)
            predicted = case.pred["sampling_sd"]["ucm"][mode][key]
            assert predicted == pytest.approx(estimate, rel=0.15), (mode, key)
    # and the mean of the per-trial RMSE: its SD is the SE the batch reports
    assert case.pred["sampling_sd"]["rmse"]["mean"] == pytest.approx(
        case.summary["rmse"]["se"], rel=0.15)
