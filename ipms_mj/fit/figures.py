"""PNG of a fitted trial: the trial, the fit and the band of simulations (matplotlib, Agg)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ipms_mj.figures import SIZE_PX, _figure, _save
from ipms_mj.fit.replicate import TrialFit

BAND_PCT = (5.0, 95.0)
"""Percentiles across the simulations drawn as the band, %."""


def plot_trial_fit(path: str | os.PathLike[str], fit: TrialFit, *, names: tuple[str, ...],
                   title: str, size_px: tuple[int, int] = (SIZE_PX[0], 1400)) -> Path:
    """Team average and each finger: trial, fitted mean and the simulations' band.

    Args:
      path: the PNG to write.
      fit: the fitted trial (its window's times, data, mean and simulations).
      names: the N finger names.
      title: the figure's title.
      size_px: (width, height) of the PNG, pixels.

    Returns:
      `path`.
    """
    n = len(names)
    fig, axes = _figure(size_px, (n + 2) // 2, 2, sharex=True)
    series = [("team average", fit.data.mean(axis=1), fit.mean.mean(axis=1),
               fit.sims.mean(axis=2))]
    series += [(names[i], fit.data[:, i], fit.mean[:, i], fit.sims[:, :, i]) for i in range(n)]
    for ax, (label, data, mean, sims) in zip(axes.flat, series, strict=False):
        low, high = np.percentile(sims, BAND_PCT, axis=0)
        ax.fill_between(fit.t, low, high, color="tab:blue", alpha=0.25, linewidth=0,
                        label=f"simulations at the fit, {BAND_PCT[0]:g}-{BAND_PCT[1]:g} % "
                              f"({len(sims)})")
        ax.plot(fit.t, data, color="k", linewidth=0.6, label="trial")
        ax.plot(fit.t, mean, color="tab:red", linewidth=1.5, label="fit (conditional mean)")
        ax.set_title(label, fontsize="medium")
        ax.grid(alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("force (N)")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].legend(loc="lower right", fontsize="x-small")
    spare = axes.flat[len(series)] if axes.size > len(series) else None
    if spare is not None:
        spare.axis("off")
        axes.flat[len(series) - 2].tick_params(labelbottom=True)  # above the spare panel
        lines = [f"{k} = {v:.4g} " + ("(at bound)" if np.isnan(s) else f"+- {s:.2g}")
                 for k, v, s in zip(fit.names, fit.values, fit.se, strict=True)]
        spare.text(0.02, 0.98, "\n".join(lines), va="top", family="monospace",
                   fontsize="small", transform=spare.transAxes)
    fig.suptitle(title)
    return _save(fig, path)
