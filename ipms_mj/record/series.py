"""Time series of one trial: forces, commands, shares, team, synergy, beam angle, moment.

Every series is one `rr.send_columns` call of `rr.Scalars` on ``sim_time``,
with its line style (name, colour, width) logged once as static
`rr.SeriesLines`. Signals sampled at every step use the full time base;
constants (the shares and the target) are two samples, at the first and the
last time, which the viewer draws as a flat line.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from ipms_mj.record.paths import COMMAND_KINDS, MOMENT_KINDS, SYNERGY_KINDS, TrialPaths
from ipms_mj.trials import Trials

_PALETTE = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40),
    (148, 103, 189), (140, 86, 75), (227, 119, 194), (188, 189, 34),
)
"""Finger colours (the first eight of matplotlib's tab10), cycled over the agents."""

_FORCE_STYLE = {  # trials signal, colour (None: the finger's), width (ui points)
    "true": ("force", None, 2.0),
    "measured": ("measured", (170, 170, 170), 0.75),
    "estimate": ("estimate", (255, 215, 0), 1.25),
}
_TEAM_STYLE = {"average": ((240, 240, 240), 2.0), "desired": ((255, 127, 14), 1.5),
               "target": ((214, 39, 40), 1.0)}
_SYNERGY_STYLE = {"ucm": ((44, 160, 44), 1.0), "ort": ((214, 39, 40), 1.0)}
_BEAM_STYLE = ((23, 190, 207), 1.5)
_MOMENT_STYLE = {"moment": ((148, 103, 189), 1.5), "target": ((214, 39, 40), 1.0)}
MOMENT_TARGET_N_M = 0.0
"""Target of the moment about the fulcrum drawn without beam feedback, N m: the beam level
(the default ``task.targets``; with beam feedback the trials' ``moment_target`` is drawn)."""


def finger_color(index: int) -> tuple[int, int, int]:
    """RGB colour of the finger at position `index` of the agent axis."""
    return _PALETTE[index % len(_PALETTE)]


def _style(rec: rr.RecordingStream, path: str, name: str, color, width: float) -> None:
    rec.log(path, rr.SeriesLines(names=name, colors=color, widths=width), static=True)


def _send(rec: rr.RecordingStream, path: str, time: rr.TimeColumn, values: np.ndarray) -> None:
    rec.send_columns(path, indexes=[time], columns=rr.Scalars.columns(scalars=values))


def log_series(
    rec: rr.RecordingStream,
    paths: TrialPaths,
    trials: Trials,
    row: int,
    *,
    time: rr.TimeColumn,
    ends: rr.TimeColumn,
    synergy: dict[str, np.ndarray],
) -> None:
    """Send every scalar series of the trial at position `row`.

    Args:
      rec: the open recording.
      paths: the trial's entity paths.
      trials: the batch.
      row: position of the trial in `trials`.
      time: ``sim_time`` column of `trials.t` (nstep rows).
      ends: ``sim_time`` column of the first and last time (2 rows).
      synergy: ``{"ucm": (nstep,) N^2, "ort": (nstep,) N}`` of this trial.
    """
    # (nagent, nstep) copies: a finger's series is then contiguous, where in a batch it is
    # strided by ntrial * nagent (one cache line per sample).
    agent_major = {signal: np.ascontiguousarray(trials.signals[signal][row].T)
                   for signal in ("force", "measured", "estimate", *COMMAND_KINDS)}
    for i, name in enumerate(paths.agent_names):
        color = finger_color(i)
        for kind, (signal, kind_color, width) in _FORCE_STYLE.items():
            path = paths.finger_force(name, kind)
            _style(rec, path, f"{name} {kind}", kind_color or color, width)
            _send(rec, path, time, agent_major[signal][i])
        for kind in COMMAND_KINDS:
            path = paths.command(name, kind)
            _style(rec, path, f"{name} {kind}", color, 1.0)
            _send(rec, path, time, agent_major[kind][i])
        _style(rec, paths.share(name), name, color, 2.0)
        _send(rec, paths.share(name), ends, np.full(2, trials.shares[row, i]))
    team = {
        "average": agent_major["force"].mean(axis=0),
        "desired": trials.desired,
        "target": np.full(2, trials.target_force_n, dtype=np.float64),
    }
    for kind, (color, width) in _TEAM_STYLE.items():
        _style(rec, paths.team(kind), kind, color, width)
        _send(rec, paths.team(kind), ends if kind == "target" else time, team[kind])
    for kind in SYNERGY_KINDS:
        color, width = _SYNERGY_STYLE[kind]
        _style(rec, paths.synergy(kind), kind, color, width)
        _send(rec, paths.synergy(kind), time, synergy[kind])
    if "beam_angle" in trials.extra:
        _style(rec, paths.beam_angle, "beam angle", *_BEAM_STYLE)
        _send(rec, paths.beam_angle, time, trials.extra["beam_angle"][row])
    if "moment" in trials.extra:  # l^T y (N m, `ipms_mj.runner.task_signals`) against its target
        fed = "moment_target" in trials.extra  # the beam feedback's target, at every sample
        target = trials.extra["moment_target"][row] if fed else np.full(2, MOMENT_TARGET_N_M)
        for kind, values in zip(MOMENT_KINDS, (trials.extra["moment"][row], target), strict=True):
            _style(rec, paths.moment(kind), f"moment {kind}", *_MOMENT_STYLE[kind])
            _send(rec, paths.moment(kind), time if kind == "moment" or fed else ends, values)
