"""Writing ``.rrd`` files: `record_plants` (several plants, one file), `record_trials` (one)."""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr

from ipms_mj.record.blueprint import PlantLayout, default_blueprint
from ipms_mj.record.live import LiveView
from ipms_mj.record.paths import TrialPaths, clean_prefix
from ipms_mj.record.scene3d import display_frames, eye_controls, log_apparatus, pad_site_ids
from ipms_mj.record.series import log_series
from ipms_mj.record.stream import atomic_recording, check_writable
from ipms_mj.record.synergy import checked_ucm, ucm_ort
from ipms_mj.record.timeline import sim_time_column
from ipms_mj.trials import Trials


@dataclasses.dataclass(frozen=True)
class PlantPart:
    """One plant's share of a recording: its trials, below `prefix`.

    Attributes:
      prefix: root of the plant's entities, ``""`` or ending in ``/`` (e.g.
        ``"ideal/"``); each recorded trial is under ``<prefix>trial_<id>/``.
      trials: the plant's batch.
      trial_ids: `trials.trial_index` values of the trials to record.
      model: the apparatus; with it the 3D scene is logged, without it (the
        ideal plant) only the time series.
      qpos: (ntrial, nstep, nq) joint positions of `model` at `trials.t`
        (given with `model`).
      pad_force: (ntrial, nstep, nagent) force drawn at the pads, N; None
        draws the sensed force `trials.measured`.
      ucm: ``{"ucm": (ntrial, nstep) N^2, "ort": (ntrial, nstep) N}`` to log
        under ``synergy/``; None computes them from `trials.force` as in
        `ipms_mj.record.synergy`.
      pad_sites: finger name -> pad site name in `model`; by default the
        site of the finger's force sensor ``<finger>_force``.

    Raises:
      ValueError: if `prefix` is neither ``""`` nor ends in ``/``. The other
        fields are checked against each other by `record_plants`.
    """

    prefix: str
    trials: Trials
    trial_ids: tuple[int, ...] = (0,)
    model: mujoco.MjModel | None = None
    qpos: np.ndarray | None = None
    pad_force: np.ndarray | None = None
    ucm: Mapping[str, np.ndarray] | None = None
    pad_sites: Mapping[str, str] | None = None

    def __post_init__(self) -> None:
        """Reject a prefix that is not ``""`` and does not end in ``/``."""
        if self.prefix and not self.prefix.endswith("/"):
            raise ValueError(f"PlantPart.prefix must be '' or end with '/', e.g. 'ideal/', "
                             f"got {self.prefix!r}")


@dataclasses.dataclass(frozen=True)
class _Plan:
    """A checked part, ready to log: what `record_plants` computes before writing.

    Attributes:
      part: the part.
      rows: (nrow,) positions in `part.trials` of the recorded trials.
      layout: the part's views, its trials' paths in the order of `rows`.
      synergy: ``{"ucm": (nrow, nstep) N^2, "ort": (nrow, nstep) N}``.
      site_ids: (nagent,) pad site ids; None without a model.
      pad_force: (ntrial, nstep, nagent) force drawn at the pads, N.
      frames: (nframe,) sample positions of the 3D frames.
    """

    part: PlantPart
    rows: np.ndarray
    layout: PlantLayout
    synergy: dict[str, np.ndarray]
    site_ids: np.ndarray | None
    pad_force: np.ndarray
    frames: np.ndarray


def _rows(trials: Trials, trial_ids: Sequence[int]) -> np.ndarray:
    """Positions in `trials` of the trials whose `trial_index` is in `trial_ids`."""
    ids = [int(i) for i in trial_ids]
    if not ids or len(set(ids)) != len(ids):
        raise ValueError(f"trial_ids must be distinct and not empty, got {list(trial_ids)}")
    where = {int(k): row for row, k in enumerate(trials.trial_index)}
    missing = [i for i in ids if i not in where]
    if missing:
        raise ValueError(f"trial_ids {missing} are not in the trials, whose trial_index is "
                         f"{sorted(where)}")
    return np.array([where[i] for i in ids])


def _check_3d(trials: Trials, model: mujoco.MjModel | None, qpos: np.ndarray | None,
              pad_force: np.ndarray | None, display_rate_hz: float) -> None:
    """Reject 3D arguments that do not fit `trials` (or each other), naming them."""
    if (model is None) != (qpos is None):
        raise ValueError("model and qpos go together: give both (apparatus) or neither (ideal)")
    if not (math.isfinite(display_rate_hz) and display_rate_hz > 0):
        raise ValueError(f"display_rate_hz must be finite and > 0, got {display_rate_hz}")
    if model is not None and np.shape(qpos) != (trials.ntrial, trials.nstep, model.nq):
        raise ValueError(f"qpos has shape {np.shape(qpos)}, expected (ntrial, nstep, nq) = "
                         f"{(trials.ntrial, trials.nstep, model.nq)}")
    shape = (trials.ntrial, trials.nstep, trials.nagent)
    if pad_force is not None and np.shape(pad_force) != shape:
        raise ValueError(f"pad_force has shape {np.shape(pad_force)}, expected "
                         f"(ntrial, nstep, nagent) = {shape}")


def _check_prefixes(parts: Sequence[PlantPart]) -> None:
    """Reject no parts, and two parts whose prefixes name the same root."""
    if not parts:
        raise ValueError("parts must hold at least one PlantPart, got none")
    roots: dict[str, str] = {}
    for part in parts:
        root = clean_prefix(part.prefix)
        if root in roots:
            raise ValueError(f"the prefixes of the parts must differ, got {part.prefix!r} "
                             f"after {roots[root]!r} (both name the root {root!r})")
        roots[root] = part.prefix


def _plan(part: PlantPart, *, display_rate_hz: float, steady_window_s: tuple[float, float]
          ) -> _Plan:
    """Check `part` (ValueError naming the argument) and compute what is logged of it."""
    trials, model = part.trials, part.model
    rows = _rows(trials, part.trial_ids)
    _check_3d(trials, model, part.qpos, part.pad_force, display_rate_hz)
    synergy = (ucm_ort(trials.force, trials.t, trials.failed, rows,
                       steady_window_s=steady_window_s)
               if part.ucm is None else checked_ucm(part.ucm, (trials.ntrial, trials.nstep), rows))
    site_ids = (None if model is None
                else pad_site_ids(model, trials.agent_names, part.pad_sites))
    layout = PlantLayout(
        name=part.prefix.strip("/") or None,
        trials=tuple(TrialPaths.of(part.prefix, trials.trial_index[row], trials.agent_names)
                     for row in rows),
        eye=None if model is None else eye_controls(model),
        with_beam="beam_angle" in trials.extra, with_moment="moment" in trials.extra)
    pad_force = trials.measured if part.pad_force is None else np.asarray(part.pad_force)
    return _Plan(part=part, rows=rows, layout=layout, synergy=synergy, site_ids=site_ids,
                 pad_force=pad_force, frames=display_frames(trials.t, display_rate_hz))


def _plans(parts: Sequence[PlantPart], *, display_rate_hz: float,
           steady_window_s: tuple[float, float]) -> list[_Plan]:
    """`_plan` of every part; with several parts an error names the part's prefix."""
    _check_prefixes(parts)
    plans = []
    for part in parts:
        try:
            plans.append(_plan(part, display_rate_hz=display_rate_hz,
                               steady_window_s=steady_window_s))
        except ValueError as err:
            if len(parts) == 1:
                raise
            raise ValueError(f"part {part.prefix!r}: {err}") from err
    return plans


def _log_plan(rec: rr.RecordingStream, plan: _Plan) -> None:
    """Log every recorded trial of one checked part to the open recording `rec`."""
    trials, model = plan.part.trials, plan.part.model
    time = sim_time_column(trials.t)
    ends = sim_time_column(trials.t[[0, -1]])
    for k, (paths, row) in enumerate(zip(plan.layout.trials, plan.rows)):
        log_series(rec, paths, trials, row, time=time, ends=ends,
                   synergy={key: value[k] for key, value in plan.synergy.items()})
        if model is not None:
            log_apparatus(rec, paths, model, t=trials.t[plan.frames],
                          qpos=plan.part.qpos[row, plan.frames],
                          pad_force=plan.pad_force[row, plan.frames], site_ids=plan.site_ids,
                          target_force_n=trials.target_force_n)


def record_plants(
    path: str | os.PathLike[str],
    parts: Sequence[PlantPart],
    *,
    display_rate_hz: float = 100.0,
    steady_window_s: tuple[float, float] = (16.0, 23.0),
    recording_id: str | None = None,
    live: LiveView | None = None,
) -> Path:
    """Write one Rerun recording of several plants' trials, atomically.

    Every part lives below its own prefix, all on the one ``sim_time``
    timeline; the default blueprint saved in the file shows every part (a tab
    per plant when there are several). Entity paths and series are those of
    `ipms_mj.record.paths` and ``docs/recording.md``. Every argument of every
    part is checked before anything is written.

    Args:
      path: the ``.rrd`` file; its directory must exist and be writable.
      parts: the plants, in the order of their tabs; their prefixes must
        name different roots.
      display_rate_hz: rate of the 3D frames, Hz (the samples are decimated).
      steady_window_s: (start, end) of the steady-state window, s, for a
        part's default UCM/ORT reference when fewer than two of its trials
        did not fail.
      recording_id: rerun recording id; None makes a random one (or takes
        `live`'s, which a served web viewer needs).
      live: live viewers (`ipms_mj.record.live.open_live`) that get the
        recording too, as it is logged.

    Returns:
      `path`, complete.

    Raises:
      LiveStreamError: once `path` is complete, if a live viewer did not
        take the whole recording.
      ValueError: before anything is written, if `path` cannot be written,
        `parts` is empty, two prefixes name the same root, or an argument does
        not fit its part's trials (the message names it, and with several
        parts the part's prefix).
    """
    path = check_writable(path)
    plans = _plans(parts, display_rate_hz=display_rate_hz, steady_window_s=steady_window_s)
    blueprint = default_blueprint([plan.layout for plan in plans])
    if recording_id is None and live is not None:
        recording_id = live.recording_id
    with atomic_recording(path, blueprint=blueprint, recording_id=recording_id,
                          live_urls=() if live is None else live.urls) as rec:
        for plan in plans:
            _log_plan(rec, plan)
    if live is not None and live.web is not None:
        live.web.activate(blueprint)
    return path


def record_trials(
    path: str | os.PathLike[str],
    trials: Trials,
    *,
    trial_ids: Sequence[int] = (0,),
    model: mujoco.MjModel | None = None,
    qpos: np.ndarray | None = None,
    display_rate_hz: float = 100.0,
    ucm: Mapping[str, np.ndarray] | None = None,
    prefix: str = "",
    pad_force: np.ndarray | None = None,
    pad_sites: Mapping[str, str] | None = None,
    steady_window_s: tuple[float, float] = (16.0, 23.0),
    recording_id: str | None = None,
    live: LiveView | None = None,
) -> Path:
    """Write a complete Rerun recording of some trials of one plant, atomically.

    `record_plants` with one `PlantPart`. Entity paths, timeline and series are
    those of `ipms_mj.record.paths` and ``docs/recording.md``; the default
    blueprint is saved in the file.

    Args:
      path: the ``.rrd`` file; its directory must exist and be writable.
      trials: the batch.
      trial_ids: `trials.trial_index` values of the trials to record, each
        under ``<prefix>trial_<id>/``.
      model: the apparatus; with it the 3D scene is logged, without it (the
        ideal plant) only the time series.
      qpos: (ntrial, nstep, nq) joint positions of `model` at `trials.t`
        (given with `model`).
      display_rate_hz: rate of the 3D frames, Hz (the samples are decimated).
      ucm: ``{"ucm": (ntrial, nstep) N^2, "ort": (ntrial, nstep) N}`` to log
        under ``synergy/``; None computes them from `trials.force` as in
        `ipms_mj.record.synergy`.
      prefix: root of everything, e.g. ``"ideal/"`` (``"ideal"`` and
        ``"/ideal/"`` mean the same); to put two plants in one file use
        `record_plants`.
      pad_force: (ntrial, nstep, nagent) force drawn at the pads, N; None
        draws the sensed force `trials.measured`.
      pad_sites: finger name -> pad site name in `model`; by default the
        site of the finger's force sensor ``<finger>_force``.
      steady_window_s: (start, end) of the steady-state window, s, for the
        default UCM/ORT reference when fewer than two trials did not fail.
      recording_id: rerun recording id; None makes a random one.
      live: live viewers that get the recording too (as in `record_plants`).

    Returns:
      `path`, complete.

    Raises:
      LiveStreamError: once `path` is complete, if a live viewer did not
        take the whole recording.
      ValueError: before anything is written, if `path` cannot be written or
        an argument does not fit `trials` (the message names it).
    """
    part = PlantPart(prefix=clean_prefix(prefix), trials=trials, trial_ids=tuple(trial_ids),
                     model=model, qpos=qpos, pad_force=pad_force, ucm=ucm, pad_sites=pad_sites)
    return record_plants(path, [part], display_rate_hz=display_rate_hz,
                         steady_window_s=steady_window_s, recording_id=recording_id,
                         live=live)
