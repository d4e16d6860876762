"""The plain-text report of a summary dict (`summarize`'s, or its JSON read back)."""

from __future__ import annotations

import numpy as np


def _g(value: float | None, spec: str) -> str:
    """`value` formatted by `spec`, or "n/a" for a statistic that needs more trials."""
    return "n/a" if value is None else format(value, spec)


def _pca_lines(pcs: dict) -> list[str]:
    """The table of one PCA: explained variance and angle per PC."""
    if pcs["explained_variance_pct"] is None:
        return ["  (needs 2 or more trials)"]
    return ["  PC   explained %   angle to span{1} (deg)"] + [
        f"  {k + 1:<4d} {pct:11.2f}   {ang:8.2f}" for k, (pct, ang) in
        enumerate(zip(pcs["explained_variance_pct"], pcs["angle_deg"], strict=True))]


def format_report(summary: dict) -> str:
    """A plain-text report of a `summarize` dict (schema keys, plus extras if present).

    The UCM table has a row per mode in ``summary["ucm"]`` (across_trials,
    pooled, trial_means); the PCA a table for the main deviations and one for
    the trial means.

    Args:
      summary: what `summarize` returned (or its JSON read back).

    Returns:
      The report, lines joined by newlines, no trailing newline.
    """
    settings = summary.get("settings", {})
    details = summary.get("details", {})
    trials = summary.get("trials", {})
    names = settings.get("agent_names")
    lines = [f"trials analysed: {summary['n_trials']}"
             + (f" of {trials['n_in']}" if "n_in" in trials else "")
             + (f"; fingers: {', '.join(names)}" if names else "")
             + (f"; {settings['fs_hz']:.6g} Hz" if "fs_hz" in settings else "")]
    if "filter" in settings:
        flt = settings["filter"]
        lines.append("filter: none" if flt is None else
                     f"filter: Butterworth order {flt['order']}, {flt['cutoff_hz']:g} Hz, "
                     "zero-phase; gain at the cut-off "
                     f"{flt['zero_phase_gain_at_cutoff_db']:.2f} dB "
                     f"({flt['cutoff_convention']})")
    if "outliers" in trials:
        out = trials["outliers"]
        verb = "dropped" if out["dropped"] else "kept (not dropped)"
        lines.append(f"outliers (some finger's mean force < {out['threshold_n']:g} N): "
                     f"{len(out['trial_ids'])}, {verb}")
        lines.extend(f"  {reason}" for reason in out["reasons"])
    if "steady_s" in settings:
        lines.append("windows: steady {0:g}-{1:g} s, transient {2:g}-{3:g} s, step fit "
                     "{4:g}-{5:g} s".format(*settings["steady_s"], *settings["transient_s"],
                                            *settings["step_window_s"]))
    rmse = summary["rmse"]
    lines += ["", f"RMSE of the team {settings.get('team_output', 'output')} vs target "
              f"(steady): {rmse['mean']:.4g} +- {_g(rmse['se'], '.2g')} N (mean +- SE)"]
    pcs = summary["pca"]
    lines += ["", f"PCA of the steady-state forces ({settings.get('pca_deviations', '')} "
              "deviations):", *_pca_lines(pcs)]
    if "trial_means" in pcs:  # absent in summaries written before it existed
        lines += ["PCA of the trial means (one point per trial, steady window):",
                  *_pca_lines(pcs["trial_means"])]
    dims = details.get("ucm", {})
    lines += ["", "UCM analysis, steady window"
              + (f" (n_ucm = {dims['n_ucm']}, n_ort = {dims['n_ort']}, dV in "
                 f"[{dims['dv_bounds'][0]:.4g}, {dims['dv_bounds'][1]:.4g}])" if dims else "")
              + ":", "  deviations     V_UCM (N^2)  V_ORT (N^2)  V_TOT (N^2)       dV      dVz"]
    for mode, res in summary["ucm"].items():
        if res["dv"] is None:
            lines.append(f"  {mode:<14s} (needs 2 or more trials)")
            continue
        at_bound = "+inf" if res["dv"] > 0 else "-inf"
        dvz = at_bound if res["dvz"] is None else f"{res['dvz']:.3f}"
        lines.append(f"  {mode:<14s} {res['v_ucm']:11.4g}  {res['v_ort']:11.4g}  "
                     f"{res['v_tot']:11.4g}  {res['dv']:7.3f}  {dvz:>7s}")
    fit = summary["step_fit"]
    lines += ["", f"step fit: zeta {fit['zeta']['mean']:.3f} +- {_g(fit['zeta']['sd'], '.3f')}, "
              f"omega_n {fit['omega_n']['mean']:.3f} +- {_g(fit['omega_n']['sd'], '.3f')} "
              "rad/s (mean +- SD)"]
    if "step_fit" in details:
        r2 = details["step_fit"]["r2_per_trial"]
        bad = details["step_fit"]["not_converged_trial_ids"]
        lines.append(f"  R^2 median {float(np.median(r2)):.4f}, min {min(r2):.4f}; "
                     f"not converged: {bad if bad else 'none'}")
    est = summary["estimates"]
    lines += ["", f"R (variance in the transient window): {est['transient_var_n2']:.4g} N^2",
              "C_m (within-trial covariance, steady window), N^2:"]
    lines += ["  " + "  ".join(f"{v:9.4g}" for v in row) for row in est["c_m"]]
    return "\n".join(lines)
