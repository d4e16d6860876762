"""PNG figures of a plant comparison and of a sweep: the only module that imports matplotlib.

`ipms_mj.figures.batch` (``ipms-mj plot``) draws through its `_mosaic` and
`_save` helpers, so it needs no matplotlib import of its own.

Headless: the Agg backend is selected on import. Every function draws one
figure of `size_px` pixels (default `SIZE_PX` = 1600 x 1000 at `DPI` = 200),
writes it atomically and returns its path. Inputs are `Trials` batches and
plain dicts (the ``summary.json`` schema), so any two batches of the same
time base can be drawn; trials that failed in either batch are left out.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402 (the backend must be chosen first)
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402

from ipms_mj.atomic import atomic_open  # noqa: E402
from ipms_mj.trials import Trials  # noqa: E402

SIZE_PX = (1600, 1000)
"""Default figure size, (width, height) in pixels."""
DPI = 200
"""Resolution of every PNG, dots per inch (1600 x 1000 px = 8 x 5 in)."""
PLANT_COLORS = {"ideal": "tab:blue", "apparatus": "tab:orange"}
"""Colour of each plant's lines and bars."""
LINE_WIDTHS = {"ideal": 3.0, "apparatus": 1.0}
"""Line widths, pt: the ideal plant's wide line stays visible under the apparatus's."""
LOG_RATIO = 10.0
"""A swept axis spanning at least this max/min ratio (all values > 0) is drawn in log scale."""


def _figure(size_px: tuple[int, int], nrows: int = 1, ncols: int = 1, **kwargs) -> tuple:
    """A figure of exactly `size_px` pixels at `DPI` and its axes (constrained layout)."""
    width, height = size_px
    if width < 100 or height < 100:
        raise ValueError(f"size_px must be at least (100, 100) pixels, got {size_px}")
    return plt.subplots(nrows, ncols, figsize=(width / DPI, height / DPI), dpi=DPI,
                        layout="constrained", squeeze=False, **kwargs)


def _mosaic(size_px: tuple[int, int], mosaic: list[list[str]], **kwargs) -> tuple:
    """A figure of exactly `size_px` pixels and its axes laid out by `mosaic` (see `_figure`).

    Returns:
      The figure and a dict of its axes by mosaic label ("." leaves a cell empty).
    """
    fig, axes = _figure(size_px)
    axes[0, 0].remove()
    return fig, fig.subplot_mosaic(mosaic, empty_sentinel=".", **kwargs)


def _save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Write `fig` as a PNG at `DPI` (no tight bounding box: the size stays exact) and close it."""
    path = Path(path)
    try:
        with atomic_open(path, "wb") as handle:
            fig.savefig(handle, format="png", dpi=DPI)
    finally:
        plt.close(fig)
    return path


def _common_rows(ideal: Trials, apparatus: Trials) -> np.ndarray:
    """Positions of the trials that failed in neither batch.

    Raises:
      ValueError: if the batches differ in trials or time base, or every trial failed.
    """
    if (ideal.force.shape != apparatus.force.shape
            or not np.array_equal(ideal.trial_index, apparatus.trial_index)
            or not np.array_equal(ideal.t, apparatus.t)):
        raise ValueError("the two batches must hold the same trials on the same time base, got "
                         f"forces {ideal.force.shape} and {apparatus.force.shape}")
    rows = np.flatnonzero(~(ideal.failed | apparatus.failed))
    if not len(rows):
        raise ValueError("every trial failed in one of the plants: nothing to draw")
    return rows


def plot_team_average(path: str | os.PathLike[str], ideal: Trials, apparatus: Trials, *,
                      size_px: tuple[int, int] = SIZE_PX) -> Path:
    """Team average force of both plants against the desired response and the target.

    Draws, per plant, the across-trial mean of (1/N) sum_i F_i(t) with a band of
    +- one across-trial SD, and the desired response y_d(t) and target y_t.

    Args:
      path: the PNG to write.
      ideal: the ideal plant's batch, forces (ntrial, nstep, nagent) in N.
      apparatus: the apparatus's batch of the same trials.
      size_px: (width, height) of the PNG, pixels.

    Returns:
      `path`.
    """
    rows = _common_rows(ideal, apparatus)
    fig, axes = _figure(size_px)
    ax = axes[0, 0]
    for name, trials in (("ideal", ideal), ("apparatus", apparatus)):
        team = trials.force[rows].mean(axis=2)  # (ntrial, nstep), N
        mean, sd = team.mean(axis=0), team.std(axis=0)
        ax.fill_between(trials.t, mean - sd, mean + sd, color=PLANT_COLORS[name], alpha=0.2,
                        linewidth=0)
        ax.plot(trials.t, mean, color=PLANT_COLORS[name], linewidth=LINE_WIDTHS[name],
                label=f"{name} (mean +- SD of {len(rows)} trials)")
    ax.plot(ideal.t, ideal.desired, "k--", linewidth=1.0, label="desired response $y_d$")
    ax.axhline(ideal.target_force_n, color="0.4", linestyle=":", linewidth=1.0,
               label=f"target $y_t$ = {ideal.target_force_n:g} N")
    ax.set(xlabel="time (s)", ylabel="team average force (N)",
           title="Team average force, ideal vs apparatus")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_fingers(path: str | os.PathLike[str], ideal: Trials, apparatus: Trials, *,
                 size_px: tuple[int, int] = SIZE_PX) -> Path:
    """Each finger's across-trial mean force for both plants, a 2-column grid (2x2 for 4).

    Args:
      path: the PNG to write.
      ideal: the ideal plant's batch, forces (ntrial, nstep, nagent) in N.
      apparatus: the apparatus's batch of the same trials.
      size_px: (width, height) of the PNG, pixels.

    Returns:
      `path`.
    """
    rows = _common_rows(ideal, apparatus)
    nagent = ideal.nagent
    fig, axes = _figure(size_px, (nagent + 1) // 2, 2, sharex=True, sharey=True)
    for i, ax in enumerate(axes.flat):
        if i >= nagent:
            ax.set_visible(False)
            continue
        for name, trials in (("ideal", ideal), ("apparatus", apparatus)):
            ax.plot(trials.t, trials.force[rows, :, i].mean(axis=0), color=PLANT_COLORS[name],
                    linewidth=LINE_WIDTHS[name], label=name)
        ax.axhline(ideal.target_force_n, color="0.4", linestyle=":", linewidth=1.0,
                   label="target $y_t$")
        ax.set_title(ideal.agent_names[i])
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("force (N)")
    axes[0, 0].legend(loc="lower right", fontsize="small")
    fig.suptitle(f"Finger forces, mean of {len(rows)} trials")
    return _save(fig, path)


SMOOTH_S = 0.05
"""Width of the moving window of the between-plant error curves, s."""


def _moving_rms(diff: np.ndarray, width: int) -> np.ndarray:
    """RMS over trials and a centred moving window of `width` samples.

    Args:
      diff: (ntrial, nstep) differences, N.
      width: window length, samples (>= 1; shrinks at the ends of the record).

    Returns:
      (nstep,) sqrt(mean over trials and the window of diff^2), N.
    """
    power = np.mean(diff ** 2, axis=0)
    kernel = np.ones(width)
    counts = np.convolve(np.ones_like(power), kernel, mode="same")
    return np.sqrt(np.convolve(power, kernel, mode="same") / counts)


def plot_between_plants(path: str | os.PathLike[str], ideal: Trials, apparatus: Trials, *,
                        windows_s: Mapping[str, tuple[float, float]] | None = None,
                        size_px: tuple[int, int] = SIZE_PX) -> Path:
    """The between-plant error over time: RMS of apparatus minus ideal force.

    Per finger i: e_i(t) = sqrt(mean over trials k and the `SMOOTH_S` window
    around t of (F_app,k,i - F_ideal,k,i)^2), and the same for the team
    average (1/N) sum_i F_i.

    Args:
      path: the PNG to write.
      ideal: the ideal plant's batch, forces (ntrial, nstep, nagent) in N.
      apparatus: the apparatus's batch of the same trials.
      windows_s: analysis windows to shade, name -> (start, stop) in s.
      size_px: (width, height) of the PNG, pixels.

    Returns:
      `path`.
    """
    rows = _common_rows(ideal, apparatus)
    diff = apparatus.force[rows] - ideal.force[rows]  # (ntrial, nstep, nagent), N
    width = max(1, round(SMOOTH_S / (ideal.t[1] - ideal.t[0])))
    fig, axes = _figure(size_px)
    ax = axes[0, 0]
    for i, name in enumerate(ideal.agent_names):
        ax.plot(ideal.t, _moving_rms(diff[:, :, i], width), linewidth=1.0, label=name)
    ax.plot(ideal.t, _moving_rms(diff.mean(axis=2), width), color="k", linewidth=1.6,
            label="team average")
    for (name, (start, stop)), color in zip((windows_s or {}).items(),
                                            itertools.cycle(("0.88", "0.94")), strict=False):
        ax.axvspan(start, stop, color=color, zorder=0, label=f"{name} window")
    ax.set_ylim(bottom=0)
    ax.set(xlabel="time (s)",
           ylabel=f"RMS of apparatus - ideal force (N), {SMOOTH_S * 1e3:g} ms window",
           title=f"Between-plant error, {len(rows)} trials")
    ax.legend(loc="lower right", fontsize="small", ncols=3)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def plot_synergy(path: str | os.PathLike[str], summaries: Mapping[str, Mapping[str, Any]], *,
                 size_px: tuple[int, int] = SIZE_PX) -> Path:
    """UCM and PCA of each plant side by side, from their ``summary.json`` dicts.

    Left: V_UCM and V_ORT (across-trials deviations, totals over each
    subspace, N^2) per plant, labelled with dV. Right: explained variance per
    principal component per plant, %.

    Args:
      path: the PNG to write.
      summaries: plant name -> its summary (the `ipms_mj.analysis.summarize` schema).
      size_px: (width, height) of the PNG, pixels.

    Returns:
      `path`.
    """
    fig, axes = _figure(size_px, 1, 2)
    ucm_ax, pca_ax = axes[0]
    names = list(summaries)
    width = 0.8 / len(names)
    for j, name in enumerate(names):
        color = PLANT_COLORS.get(name)
        ucm = summaries[name]["ucm"]["across_trials"]
        x = np.arange(2) + (j - (len(names) - 1) / 2) * width
        if ucm["dv"] is not None:  # None with one trial left: no across-trials statistics
            bars = ucm_ax.bar(x, [ucm["v_ucm"], ucm["v_ort"]], width, color=color, label=name)
            ucm_ax.bar_label(bars, labels=[f"dV = {ucm['dv']:.2f}", ""], fontsize="small")
        pct = summaries[name]["pca"]["explained_variance_pct"]
        x = np.arange(len(pct)) + (j - (len(names) - 1) / 2) * width
        pca_ax.bar(x, pct, width, color=color, label=name)
    ucm_ax.set_xticks([0, 1], ["$V_{UCM}$", "$V_{ORT}$"])
    ucm_ax.set(ylabel="variance, steady window (N$^2$)",
               title="UCM (total force), across-trials deviations")
    npc = len(summaries[names[0]]["pca"]["explained_variance_pct"])
    pca_ax.set_xticks(range(npc), [f"PC{k + 1}" for k in range(npc)])
    pca_ax.set(ylabel="explained variance (%)", title="PCA of the steady-state forces")
    for ax in (ucm_ax, pca_ax):
        ax.legend()
        ax.grid(alpha=0.3, axis="y")
    return _save(fig, path)


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _log_axis(key: str, values: Sequence[Any]) -> bool:
    """Log scale for a stiffness, or any positive axis spanning `LOG_RATIO`."""
    if not _numeric(values) or min(values) <= 0:
        return False
    return "stiffness" in key or max(values) / min(values) >= LOG_RATIO


def _label(value: Any) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _sweep_panel(ax, keys: Sequence[str], assignments: Sequence[Mapping[str, Any]],
                 deviation: Sequence[float | None]) -> None:
    """One grid axis (`keys` varied together) against its first key.

    One line per combination of the other axes' values.
    """
    key = keys[0]
    others = [k for k in assignments[0] if k not in keys]
    xs = list(dict.fromkeys(json.dumps(a[key]) for a in assignments))
    values = [json.loads(x) for x in xs]
    numeric = _numeric(values)
    groups: dict[str, list[tuple[Any, float]]] = {}
    for point, dev in zip(assignments, deviation, strict=True):
        if dev is not None:
            label = ", ".join(f"{k.split('.')[-1]} = {_label(point[k])}" for k in others)
            x = point[key] if numeric else xs.index(json.dumps(point[key]))
            groups.setdefault(label, []).append((x, dev))
    for label, pairs in groups.items():
        pairs.sort(key=lambda pair: pair[0])
        ax.plot(*zip(*pairs, strict=True), "o-", label=label or None)
    if not numeric:
        ax.set_xticks(range(len(xs)), [str(v) for v in values])
        ax.set_xlim(-0.5, len(xs) - 0.5)
    elif _log_axis(key, values):
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
    together = "".join(f"\n(with {k})" for k in keys[1:])
    ax.set_xlabel(key + together)
    if others:
        ax.legend(fontsize="x-small")
    ax.grid(alpha=0.3, which="both")


def plot_sweep(path: str | os.PathLike[str], assignments: Sequence[Mapping[str, Any]],
               deviation: Sequence[float | None], *,
               axes: Sequence[Sequence[str]] | None = None,
               ylabel: str = "between-plant RMSE, all fingers (N)",
               size_px: tuple[int, int] = SIZE_PX) -> Path:
    """A sweep's deviation against each swept value, one panel per grid axis.

    Log x-axis for stiffnesses (and any positive axis spanning `LOG_RATIO`);
    non-numeric values (e.g. the condition) are categories. Points whose
    deviation is None (failed points) are left out.

    Args:
      path: the PNG to write.
      assignments: one mapping dotted key -> value per grid point, the same keys in each.
      deviation: the deviation of each point, in the unit `ylabel` states.
      axes: the grid's axes, each the keys varied together (a panel plots
        against the first); None: each key its own axis.
      ylabel: the y-axis label, with its unit.
      size_px: (width, height) of the PNG, pixels.

    Returns:
      `path`.

    Raises:
      ValueError: if there are no points, or the lengths differ.
    """
    if not assignments or len(assignments) != len(deviation):
        raise ValueError(f"need one deviation per grid point, got {len(assignments)} points "
                         f"and {len(deviation)} deviations")
    axes = [(key,) for key in assignments[0]] if axes is None else [tuple(a) for a in axes]
    fig, panels = _figure(size_px, 1, len(axes), sharey=True)
    for ax, keys in zip(panels[0], axes, strict=True):
        _sweep_panel(ax, keys, assignments, deviation)
    panels[0, 0].set_ylabel(ylabel)
    fig.suptitle(f"Apparatus vs ideal plant, {len(assignments)} grid points")
    return _save(fig, path)
