"""The moment about the fulcrum against its target, the series of the seesaw's second task.

Logged where the trials carry ``moment`` (`ipms_mj.task_signals`: l^T y of
the true force, N m, both plants): ``task/moment/moment`` at every sample
and ``task/moment/target`` (0 N m, the level beam) as two samples, which the
viewer draws as a flat line. The beam's tilt, its consequence on a free beam,
is ``apparatus/beam_angle`` (`series.log_series`), shown in the tab beside it.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from ipms_mj.record.paths import MOMENT_KINDS, TrialPaths
from ipms_mj.trials import Trials

MOMENT_TARGET_N_M = 0.0
"""Target of the moment about the fulcrum, N m: the beam level."""

_STYLE = {"moment": ((148, 103, 189), 1.5), "target": ((214, 39, 40), 1.0)}


def log_moment(rec: rr.RecordingStream, paths: TrialPaths, trials: Trials, row: int, *,
               time: rr.TimeColumn, ends: rr.TimeColumn) -> None:
    """Send the trial's moment (N m) and its target, if the trials carry ``moment``.

    Args:
      rec: the open recording.
      paths: the trial's entity paths.
      trials: the batch.
      row: position of the trial in `trials`.
      time: ``sim_time`` column of `trials.t` (nstep rows).
      ends: ``sim_time`` column of the first and last time (2 rows).
    """
    if "moment" not in trials.extra:
        return
    values = {"moment": trials.extra["moment"][row],
              "target": np.full(2, MOMENT_TARGET_N_M)}
    for kind in MOMENT_KINDS:
        color, width = _STYLE[kind]
        path = paths.moment(kind)
        rec.log(path, rr.SeriesLines(names=f"moment {kind}" if kind == "target" else "moment",
                                     colors=color, widths=width), static=True)
        rec.send_columns(path, indexes=[ends if kind == "target" else time],
                         columns=rr.Scalars.columns(scalars=values[kind]))
