"""A PNG of one batch (``ipms-mj plot``): team average, each finger and UCM/ORT over time.

Drawn through `ipms_mj.figures`' helpers (Agg backend, exact pixel size,
atomic write), so matplotlib stays imported by that one module.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ipms_mj.analysis import subspaces, ucm_across_trials
from ipms_mj.figures import _mosaic, _save
from ipms_mj.trials import Trials

BATCH_SIZE_PX = (1600, 2000)
"""Default size of the batch figure, (width, height) in pixels (8 x 10 in at 200 dpi)."""
MAX_FINGER_COLUMNS = 4
"""Finger panels per row."""
ZOOM_AFTER_S = 2.0
"""The zoomed team panel scales its force axis to the samples after this time, s."""
BAND_ALPHA = 0.2
"""Opacity of the +- SD bands."""
UCM_COLORS = {"ucm": "tab:green", "ort": "tab:red"}
"""Colours of V_UCM and V_ORT."""


def plot_batch(path: str | os.PathLike[str], trials: Trials, *, signal: str = "force",
               steady_window_s: tuple[float, float] | None = None, title: str | None = None,
               size_px: tuple[int, int] = BATCH_SIZE_PX) -> Path:
    """The batch's team average, fingers and across-trial UCM/ORT variance over time.

    Four rows on one time axis, from the trials that did not fail:

    1. the team average (1/N) sum_i F_i: across-trial mean with a band of +-
       one across-trial SD (ddof = 1), the desired response y_d and target y_t;
    2. the same, its force axis zoomed on what follows the rise (t >= `ZOOM_AFTER_S`);
    3. each finger's mean with its +- SD band, one panel per finger;
    4. V_UCM / n_ucm and V_ORT / n_ort of the total-force task (docs/statistics.md
       section 8) at each sample, N^2 per degree of freedom, log scale (with 2
       or more trials).

    Args:
      path: the PNG to write.
      trials: the batch; `signal` is drawn, (ntrial, nstep, nagent) in N.
      signal: which (ntrial, nstep, nagent) array of `trials` to draw.
      steady_window_s: (start, stop) s, shaded in every panel; None for none.
      title: the figure's title; default names the signal and the trials.
      size_px: (width, height) of the PNG, pixels.

    Returns:
      `path`.

    Raises:
      ValueError: if every trial failed.
    """
    rows = np.flatnonzero(~trials.failed)
    if not len(rows):
        raise ValueError(f"all {trials.ntrial} trials failed: nothing to draw")
    force = getattr(trials, signal)[rows]  # (ntrial, nstep, nagent), N
    t, nagent = trials.t, trials.nagent
    ncol = min(nagent, MAX_FINGER_COLUMNS)
    nfrow = -(-nagent // ncol)
    cells = [f"finger{i}" if i < nagent else "." for i in range(nfrow * ncol)]
    mosaic = [["team"] * ncol, ["zoom"] * ncol,
              *(cells[r * ncol:(r + 1) * ncol] for r in range(nfrow)), ["ucm"] * ncol]
    fig, axes = _mosaic(size_px, mosaic, sharex=True,
                        height_ratios=(1.0, 0.8, *[0.8] * nfrow, 0.9))
    ax_team, ax_zoom, ax_ucm = axes["team"], axes["zoom"], axes["ucm"]
    finger_axes = [axes[f"finger{i}"] for i in range(nagent)]

    late = t >= min(ZOOM_AFTER_S, t[len(t) // 2])  # after the rise
    _team_panels(ax_team, ax_zoom, trials, force.mean(axis=2), late)
    _finger_panels(finger_axes, trials, force, ncol)
    _ucm_panel(ax_ucm, t, force, late)
    ax_ucm.set_xlabel("time (s)")

    for k, ax in enumerate((ax_team, ax_zoom, *finger_axes, ax_ucm)):
        if steady_window_s is not None:
            ax.axvspan(*steady_window_s, color="0.9", zorder=0, label=None if k else
                       f"steady window {steady_window_s[0]:g}-{steady_window_s[1]:g} s")
        ax.grid(alpha=0.3)
    ax_team.legend(loc="lower right", fontsize="small")
    if ax_ucm.get_legend_handles_labels()[0]:
        ax_ucm.legend(loc="center right", fontsize="small")  # between the two curves
    ax_team.set_xlim(t[0], t[-1])
    fig.suptitle(title or f"'{signal}' of {len(rows)} trials"
                 + (f" ({trials.ntrial - len(rows)} failed, left out)"
                    if len(rows) < trials.ntrial else ""))
    return _save(fig, path)


def _team_panels(ax_team, ax_zoom, trials: Trials, team: np.ndarray, late: np.ndarray) -> None:
    """The team average `team` (ntrial, nstep), N, in full and zoomed on the samples `late`."""
    for ax in (ax_team, ax_zoom):
        _mean_band(ax, trials.t, team, "tab:blue", "team average (mean +- SD)")
        ax.plot(trials.t, trials.desired, "k--", linewidth=1.0, label="desired response $y_d$")
        ax.axhline(trials.target_force_n, color="0.4", linestyle=":", linewidth=1.0,
                   label=f"target $y_t$ = {trials.target_force_n:g} N")
        ax.set_ylabel("force (N)")
    ax_team.set_title("Team average force (mean of the fingers)")
    _zoom(ax_zoom, team[:, late], trials.target_force_n)
    ax_zoom.set_title(f"Team average, force axis zoomed (after {trials.t[late][0]:g} s)")


def _finger_panels(axes: list, trials: Trials, force: np.ndarray, ncol: int) -> None:
    """One panel (of `axes`) per finger of `force` (ntrial, nstep, nagent), N, on one scale."""
    for i, ax in enumerate(axes):
        _mean_band(ax, trials.t, force[:, :, i], f"C{i}", "mean +- SD")
        ax.axhline(trials.target_force_n, color="0.4", linestyle=":", linewidth=1.0)
        ax.set_title(trials.agent_names[i])
    low = min(ax.get_ylim()[0] for ax in axes)
    high = max(ax.get_ylim()[1] for ax in axes)
    for i, ax in enumerate(axes):
        ax.set_ylim(low, high)
        if i % ncol:
            ax.tick_params(labelleft=False)
        else:
            ax.set_ylabel("force (N)")


def _ucm_panel(ax, t: np.ndarray, force: np.ndarray, late: np.ndarray) -> None:
    """Across-trial V_UCM and V_ORT per DoF at each sample of `force` (ntrial, nstep, N), N."""
    ax.set(ylabel="variance / DoF (N$^2$)",
           title="Across-trial variance of the finger forces at each sample")
    if force.shape[0] < 2:
        ax.text(0.5, 0.5, "UCM/ORT across trials: needs 2 or more trials",
                transform=ax.transAxes, ha="center", va="center")
        return
    sub = subspaces(force.shape[2])
    _, series = ucm_across_trials(force, sub)
    ucm, ort = series.v_ucm / sub.n_ucm, series.v_ort / sub.n_ort
    ax.plot(t, ucm, color=UCM_COLORS["ucm"], linewidth=1.2,
            label=f"$V_{{UCM}}$ / {sub.n_ucm}: along the UCM (total force unchanged)")
    ax.plot(t, ort, color=UCM_COLORS["ort"], linewidth=1.2,
            label=f"$V_{{ORT}}$ / {sub.n_ort}: orthogonal to it (total force changes)")
    ax.set_yscale("log")
    settled = np.concatenate([ucm[late], ort[late]])
    if (settled > 0).all():  # the first samples, all trials alike, would squash the rest
        ax.set_ylim(bottom=settled.min() / 3)


def _zoom(ax, team: np.ndarray, target_n: float) -> None:
    """Limit the force axis of `ax` to the mean +- SD of `team` (ntrial, nsample), with margins."""
    mean = team.mean(axis=0)
    sd = team.std(axis=0, ddof=1) if team.shape[0] >= 2 else np.zeros_like(mean)
    low, high = min((mean - sd).min(), target_n), max((mean + sd).max(), target_n)
    pad = 0.15 * (high - low) or 0.05 * max(abs(target_n), 1.0)
    ax.set_ylim(low - pad, high + pad)


def _mean_band(ax, t: np.ndarray, x: np.ndarray, color: str, label: str) -> None:
    """Plot the across-trial mean of `x` (ntrial, nstep) and a +- SD band (none for 1 trial)."""
    mean = x.mean(axis=0)
    if x.shape[0] >= 2:
        sd = x.std(axis=0, ddof=1)
        ax.fill_between(t, mean - sd, mean + sd, color=color, alpha=BAND_ALPHA, linewidth=0)
    ax.plot(t, mean, color=color, linewidth=1.2, label=label)
