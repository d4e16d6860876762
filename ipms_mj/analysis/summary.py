"""All analyses of one batch in one call, as a JSON-ready dict.

The keys of `SCHEMA_KEYS` are an interface (the CLI writes them as
``--json OUT`` and ``ipms-mj batch`` as ``summary.json``); everything else in
the dict (``settings``, ``trials``, ``details``, ``series``) is extra
information beside them. Every number is a plain float, int or list; nothing
is NaN; dVz is ``None`` when dV sits exactly at a bound (dVz = +-inf).

`summarize_chunks` reads the trials a chunk at a time (`accumulate`);
`summarize` is its one-chunk case.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable, Sequence

import numpy as np

from ipms_mj.analysis.accumulate import Accumulator, Totals
from ipms_mj.analysis.deviations import Deviations
from ipms_mj.analysis.errors import AnalysisError, check_force, check_time
from ipms_mj.analysis.estimators import share_covariance
from ipms_mj.analysis.pca import PCAResult, pca_from_covariance
from ipms_mj.analysis.plan import Plan, make_plan
from ipms_mj.analysis.rmse import mean_and_se
from ipms_mj.analysis.settings import AnalysisSettings
from ipms_mj.analysis.ucm import (
    Subspaces,
    UCMResult,
    UCMSeries,
    ucm_from_covariance,
    ucm_from_direction_variances,
)

SCHEMA_KEYS = ("n_trials", "rmse", "pca", "ucm", "step_fit", "estimates")
"""Top-level keys of the summary schema, in order."""

_UCM_KEYS = ("v_ucm", "v_ort", "v_tot", "dv", "dvz")
_PCA_KEYS = ("explained_variance_pct", "angle_deg")


def summarize(t: np.ndarray, force: np.ndarray, settings: AnalysisSettings | None = None, *,
              trial_ids: Sequence[int] | None = None, target_force_n: float,
              jacobian: np.ndarray | None = None, agent_names: Sequence[str] | None = None,
              series: bool = False, **overrides) -> dict:
    """Run every analysis of model.md section 7 on one batch of trials.

    Order: check the input, low-pass filter, flag (and optionally drop)
    outliers, then RMSE, PCA and the three UCM modes on the steady window, the
    step fit on the step window, C_m on the steady and R on the transient
    window. Definitions: docs/analysis.md.

    Args:
      t: (nstep,) uniform sample times, s; the step of the target is at t = 0.
      force: (ntrial, nstep, nagent) finger forces, N. With one trial the
        statistics across trials (across-trials and trial-mean UCM and PCA, the
        RMSE's standard error, the step fit's SDs) are None (null in JSON).
      settings: windows (s), filter, team output, outlier rule, PCA deviations,
        step-fit rate; default `AnalysisSettings()` (THE defaults).
      trial_ids: (ntrial,) trial labels for the report; default 0..ntrial-1.
      target_force_n: per-finger target y_t, N.
      jacobian: (m, nagent) task Jacobian; None for total force.
      agent_names: (nagent,) finger names; None for f0, f1, ...
      series: whether to return the across-trials UCM series (``series`` key).
      **overrides: `AnalysisSettings` fields replacing those of `settings`
        (the keyword form, e.g. ``steady=(16.0, 23.0)``).

    Returns:
      A JSON-serialisable dict with the `SCHEMA_KEYS` and the extras.

    Raises:
      AnalysisError: naming the argument, for bad shapes, NaN, windows outside
        the data, no trial left after dropping outliers, a bad Jacobian or
        filter, or data without variance.
    """
    force = check_force(force)
    check_time(t, force.shape[1])
    ids = list(range(force.shape[0])) if trial_ids is None else trial_ids
    return summarize_chunks(t, [(ids, force)], settings, target_force_n=target_force_n,
                            jacobian=jacobian, agent_names=agent_names, series=series,
                            **overrides)


def summarize_chunks(t: np.ndarray, chunks: Iterable[tuple[Sequence[int], np.ndarray]],
                     settings: AnalysisSettings | None = None, *, target_force_n: float,
                     jacobian: np.ndarray | None = None,
                     agent_names: Sequence[str] | None = None, series: bool = False,
                     extra: Callable[[Totals], dict] | None = None, **overrides) -> dict:
    """`summarize` of the concatenated chunks, in one pass, one chunk in memory at a time.

    Memory: one chunk plus O(steady samples x nagent + ntrial x nagent), not
    O(ntrial x nstep). The result does not depend on how the trials are
    split into chunks (sums are taken trial by trial, in order).

    Args:
      t: (nstep,) uniform sample times, s.
      chunks: (trial_ids (k,), force (k, nstep, nagent) in N) pairs, in trial
        order; k may differ between chunks.
      settings: as `summarize`.
      target_force_n: as `summarize`, N.
      jacobian: as `summarize`.
      agent_names: as `summarize`.
      series: as `summarize`.
      extra: called with the totals; its keys are added to the summary
        (`two_task.two_task_keys`); None: none.
      **overrides: as `summarize`.

    Returns:
      The same dict as `summarize` on the concatenation (plus `extra`'s keys).

    Raises:
      AnalysisError: as `summarize`; bad settings before any chunk is read.
    """
    settings = dataclasses.replace(settings or AnalysisSettings(), **overrides)
    plan = make_plan(t, settings, target_force_n=target_force_n, jacobian=jacobian,
                     agent_names=agent_names, series=series)
    acc, sub = None, None
    for number, chunk in enumerate(chunks):
        ids, force = _checked_chunk(plan, number, *chunk)
        if acc is None:
            sub = plan.subspaces(force.shape[2])
            acc = Accumulator(plan, sub)
        elif force.shape[2] != sub.nagent:
            raise AnalysisError(f"force of chunk {number} must have nagent = {sub.nagent} "
                                f"fingers like chunk 0, got shape {force.shape}")
        acc.add(ids, plan.filtered(force))
    if acc is None:
        raise AnalysisError("summarize needs at least 1 trials (ntrial >= 1), got 0")
    tot = acc.totals("summarize")
    return {**_summary(plan, sub, tot), **(extra(tot) if extra else {})}


def _checked_chunk(plan: Plan, number: int, trial_ids: Sequence[int],
                   force: np.ndarray) -> tuple[list[int], np.ndarray]:
    """A chunk's trial labels as ints and its forces as float64, after checking both."""
    force = check_force(force, name=f"force (chunk {number})" if number else "force")
    check_time(plan.t, force.shape[1])
    ids = [int(i) for i in trial_ids]
    if len(ids) != force.shape[0]:
        raise AnalysisError(f"trial_ids must have {force.shape[0]} entries (one per trial of "
                            f"chunk {number}), got {len(ids)}")
    return ids, force


def _summary(plan: Plan, sub: Subspaces, tot: Totals) -> dict:
    """The summary dict from the totals: schema keys first, then the extras."""
    several = len(tot.ids) >= 2  # statistics across trials need two or more
    main_cov = {Deviations.POOLED: tot.pooled, Deviations.ACROSS_TRIALS: tot.across,
                Deviations.WITHIN_TRIAL: tot.c_m}[plan.pca_deviations]
    if main_cov is None:  # across trials with one trial
        raise AnalysisError("pca_deviations = 'across_trials' needs at least 2 trials "
                            "(ntrial >= 2), got 1")
    pcs = pca_from_covariance(main_cov)
    pcs_means = pca_from_covariance(tot.trial_means) if several else None
    across, series = (ucm_from_direction_variances(tot.across_directions, sub) if several
                      else (None, None))
    ucm = {"across_trials": across, "pooled": ucm_from_covariance(tot.pooled, sub),
           "trial_means": ucm_from_covariance(tot.trial_means, sub) if several else None}
    rmse_mean, rmse_se = (mean_and_se(tot.rmse, what="the RMSE") if several
                          else (float(tot.rmse[0]), None))
    names = plan.names(sub.nagent)
    transient_var_n2 = float(tot.r_per_finger.mean())  # the model's R, estimated
    summary = {
        "n_trials": len(tot.ids),
        "rmse": {"mean": rmse_mean, "se": rmse_se, "per_trial": _floats(tot.rmse)},
        "pca": {**_pca_dict(pcs), "trial_means": _pca_dict(pcs_means)},
        "ucm": {mode: _ucm_dict(result) for mode, result in ucm.items()},
        "step_fit": {"zeta": _mean_sd(tot.fit.zeta), "omega_n": _mean_sd(tot.fit.omega_n)},
        "estimates": {"c_m": _floats(tot.c_m), "transient_var_n2": transient_var_n2,
                      "r": transient_var_n2},  # "r": the old name, an alias for old scripts
        "settings": _settings(plan, sub, names),
        "trials": {
            "n_in": tot.n_in, "ids": tot.ids,
            "outliers": {"threshold_n": plan.outlier_threshold_n,
                         "dropped": plan.drop_outliers, "trial_ids": tot.outlier_ids,
                         "reasons": tot.outlier_reasons},
        },
        "details": _details(tot, sub, pcs, pcs_means),
    }
    if plan.series and series is not None:
        summary["series"] = _series(plan, series)
    return summary


def _settings(plan: Plan, sub: Subspaces, names: list[str]) -> dict:
    return {
        "fs_hz": plan.fs_hz, "nstep": plan.nstep, "nagent": sub.nagent, "agent_names": names,
        "target_force_n": plan.target_force_n, "steady_s": _floats(plan.steady),
        "transient_s": _floats(plan.transient), "step_window_s": _floats(plan.step_window),
        "team_output": plan.team_output.value, "jacobian": _floats(sub.jacobian),
        "pca_deviations": plan.pca_deviations.value, "filter": plan.filter_info(),
    }


def _details(tot: Totals, sub: Subspaces, pcs: PCAResult, pcs_means: PCAResult | None) -> dict:
    fit = tot.fit
    return {
        "ucm": {"n_ucm": sub.n_ucm, "n_ort": sub.n_ort, "dv_bounds": _floats(sub.dv_bounds)},
        "pca": {"variances_n2": _floats(pcs.variances), "components": _floats(pcs.components),
                "trial_means": None if pcs_means is None else {
                    "variances_n2": _floats(pcs_means.variances),
                    "components": _floats(pcs_means.components)}},
        "step_fit": {
            "gain_n": _mean_sd(fit.gain_n), "zeta_per_trial": _floats(fit.zeta),
            "omega_n_per_trial": _floats(fit.omega_n), "r2_per_trial": _floats(fit.r2),
            "rmse_n_per_trial": _floats(fit.rmse_n),
            "not_converged_trial_ids": [i for i, ok in zip(tot.ids, fit.converged, strict=True)
                                        if not ok],
        },
        "estimates": {"r_per_finger": _floats(tot.r_per_finger),
                      "share_cov": (_floats(share_covariance(tot.means))
                                    if len(tot.ids) >= 2 else None)},
    }


def _series(plan: Plan, series: UCMSeries) -> dict:
    return {"t": _floats(plan.t[plan.steady_sl]), "v_ucm": _floats(series.v_ucm),
            "v_ort": _floats(series.v_ort), "v_tot": _floats(series.v_tot),
            "dv": [None if np.isnan(v) else float(v) for v in series.dv]}


def _floats(values) -> list | float:
    """A float or (nested) list of floats from an array; NaN or inf is a bug here."""
    array = np.asarray(values, dtype=np.float64)
    if not np.isfinite(array).all():
        raise AnalysisError(f"non-finite result {array.tolist()}")
    return array.tolist()


def _mean_sd(values: np.ndarray) -> dict[str, float | None]:
    """{"mean", "sd"} across trials, sd with ddof = 1 (None for one trial)."""
    sd = float(np.std(values, ddof=1)) if len(values) >= 2 else None
    return {"mean": float(np.mean(values)), "sd": sd}


def _pca_dict(result: PCAResult | None) -> dict[str, list | None]:
    if result is None:  # trial means, with one trial
        return dict.fromkeys(_PCA_KEYS)
    return {"explained_variance_pct": _floats(result.explained_variance_pct),
            "angle_deg": _floats(result.angle_deg)}


def _ucm_dict(result: UCMResult | None) -> dict[str, float | None]:
    if result is None:  # across trials or trial means, with one trial
        return dict.fromkeys(_UCM_KEYS)
    return {"v_ucm": result.v_ucm, "v_ort": result.v_ort, "v_tot": result.v_tot,
            "dv": result.dv, "dvz": result.dvz if np.isfinite(result.dvz) else None}
