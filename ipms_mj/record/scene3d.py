"""The apparatus in 3D: static geometry, body poses and force arrows at the pads.

Geometry and body poses come from rerun-loader-mjcf: `MJCFLogger.log_model`
logs every visual geom once as static data, attached to its body's frame, and
`MJCFRecorder` sends the body poses (``data.xpos``, ``data.xquat``) in columns.
The change of quaternion order, wxyz (MuJoCo) to xyzw (Rerun), happens in one
place only, `MJCFRecorder.flush`: this module hands MuJoCo's data over as is.
`log_model` also logs the model's reference pose at the first time; the first
recorded frame, at the same time, supersedes it.

Poses are the forward kinematics of the recorded joint positions at the
display rate. The arrow of finger i is drawn in world coordinates along the
normal n (z axis) of its pad site, pointing into the pad, its tip on the site:

    origin = p_site + f_i k n,   vector = -f_i k n,   k = 0.2 extent / y_t

with f_i the sensed force (N) and k (m/N) chosen so that the per-finger target
y_t draws an arrow a fifth of the model's extent (`mjModel.stat.extent`) long.
A frame whose joint positions are not finite (after a trial failed) is left
out.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun_loader_mjcf import MJCFLogger, MJCFRecorder

from ipms_mj.record.paths import TrialPaths
from ipms_mj.record.series import finger_color
from ipms_mj.record.timeline import SIM_TIME, set_sim_time, sim_time_column

_ARROW_EXTENT_FRACTION = 0.2
"""Arrow length at the per-finger target force, as a fraction of the model's extent."""
_ARROW_RADIUS_FRACTION = 0.006
"""Arrow shaft radius, as a fraction of the model's extent."""


def pad_site_ids(model: mujoco.MjModel, agent_names: tuple[str, ...],
                 pad_sites: Mapping[str, str] | None = None) -> np.ndarray:
    """Site ids of the fingers' pads, in agent order.

    By default the pad of finger ``<name>`` is the site of its force sensor
    ``<name>_force`` (as in models/seesaw.xml); `pad_sites` names the sites
    of other models.

    Args:
      model: the apparatus.
      agent_names: finger names.
      pad_sites: finger name -> site name, overriding the sensor's site.

    Returns:
      (nagent,) site ids.

    Raises:
      ValueError: naming the fingers whose pad site the model lacks.
    """
    ids, missing = [], []
    for name in agent_names:
        if pad_sites is not None and name in pad_sites:
            site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, pad_sites[name])
            wanted = f"site {pad_sites[name]!r}"
        else:
            sensor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"{name}_force")
            on_site = sensor >= 0 and model.sensor_objtype[sensor] == mujoco.mjtObj.mjOBJ_SITE
            site = model.sensor_objid[sensor] if on_site else -1
            wanted = f"sensor '{name}_force' on a site"
        ids.append(site)
        if site < 0:
            missing.append(f"{name}: {wanted}")
    if missing:
        raise ValueError(f"the model has no pad site for {missing} (give pad_sites, "
                         "finger name -> site name)")
    return np.array(ids)


def eye_controls(model: mujoco.MjModel) -> rrb.EyeControls3D:
    """The 3D view's camera: MuJoCo's default free camera of `model`.

    It looks at ``stat.center`` from 1.5 ``stat.extent`` away, at the model's
    ``visual/global`` azimuth and elevation (z up).
    """
    azimuth = np.radians(model.vis.global_.azimuth)
    elevation = np.radians(model.vis.global_.elevation)
    forward = np.array([np.cos(elevation) * np.cos(azimuth),
                        np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    center = np.array(model.stat.center)
    return rrb.EyeControls3D(position=center - 1.5 * model.stat.extent * forward,
                             look_target=center, eye_up=[0.0, 0.0, 1.0])


def display_frames(t: np.ndarray, display_rate_hz: float) -> np.ndarray:
    """Sample positions to show at about `display_rate_hz` (every k-th sample, from 0).

    Args:
      t: (nstep,) uniform time base, s.
      display_rate_hz: wanted frame rate, Hz.

    Returns:
      (nframe,) positions into `t`.
    """
    dt_s = t[1] - t[0] if len(t) > 1 else 1.0
    stride = min(len(t), 1.0 / (display_rate_hz * dt_s))  # a rate below 1/duration: frame 0
    return np.arange(0, len(t), max(1, round(stride)))


def log_apparatus(
    rec: rr.RecordingStream,
    paths: TrialPaths,
    model: mujoco.MjModel,
    *,
    t: np.ndarray,
    qpos: np.ndarray,
    pad_force: np.ndarray,
    site_ids: np.ndarray,
    target_force_n: float,
) -> None:
    """Log the apparatus of one trial: geometry once, then poses and arrows per frame.

    Args:
      rec: the open recording.
      paths: the trial's entity paths.
      model: the apparatus.
      t: (nframe,) frame times, s.
      qpos: (nframe, nq) joint positions at those times.
      pad_force: (nframe, nagent) sensed force per finger, N.
      site_ids: (nagent,) pad site ids, from `pad_site_ids`.
      target_force_n: per-finger target y_t, N, which sets the arrow scale (a
        target of 0 N scales as 1 N).
    """
    rec.log(paths.apparatus, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    logger = MJCFLogger(model, entity_path_prefix=paths.apparatus)
    set_sim_time(rec, float(t[0]))
    logger.log_model(recording=rec)

    keep = np.isfinite(qpos).all(axis=1)
    data = mujoco.MjData(model)
    site_pos = np.empty((keep.sum(), len(site_ids), 3))
    site_normal = np.empty_like(site_pos)
    with MJCFRecorder(logger, timeline_name=SIM_TIME, recording=rec) as recorder:
        for k, (time_s, q) in enumerate(zip(t[keep], qpos[keep])):
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            recorder.record(data, duration=float(time_s))
            site_pos[k] = data.site_xpos[site_ids]
            site_normal[k] = data.site_xmat[site_ids][:, [2, 5, 8]]  # z column of each R

    scale_m_per_n = _ARROW_EXTENT_FRACTION * model.stat.extent / (target_force_n or 1.0)
    length = pad_force[keep][..., None] * scale_m_per_n * site_normal  # (nframe, nagent, 3)
    time = sim_time_column(t[keep])
    for i, name in enumerate(paths.agent_names):
        path = paths.pad_force(name)
        rec.log(path, rr.Arrows3D.from_fields(
            colors=finger_color(i), radii=_ARROW_RADIUS_FRACTION * model.stat.extent),
            static=True)
        rec.send_columns(path, indexes=[time], columns=rr.Arrows3D.columns(
            origins=site_pos[:, i] + length[:, i], vectors=-length[:, i]))
