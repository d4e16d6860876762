"""CF attributes of the arrays of ``trials.zarr``: ``units`` (UDUNITS) and ``long_name``.

Names and meanings are those of ``trials.npz`` (`ipms_mj.trials`). String
arrays (finger names, failure messages) have a long name but no units.
"""

from __future__ import annotations

from controllers import task_space
from ipms_mj.config import Config

_ATTRS: dict[str, tuple[str | None, str]] = {
    "force": ("N", "true finger force y_i"),
    "rate": ("N/s", "true rate of force ydot_i"),
    "measured": ("N", "measured force m_i = y_i + v_i"),
    "estimate": ("N", "Kalman estimate of the force yhat_i (posterior)"),
    "estimate_rate": ("N/s", "Kalman estimate of the rate ydothat_i (posterior)"),
    "u": ("N/s^2", "command u_i (second derivative of force)"),
    "u_par": ("N/s^2", "task-level part of the command, in range(J^T)"),
    "u_perp": ("N/s^2", "inter-agent part of the command, in null(J)"),
    "moment": ("N m", "moment l^T y of the forces about the fulcrum"),
    "contact_force": ("N", "pad contact force with the preload, noise-free"),
    "actuator_force": ("N", "force command applied over [t_k-1, t_k)"),
    "beam_angle": ("rad", "beam angle (positive: B's end down)"),
    "moment_target": ("N m", "target of the moment from the measured beam"),
    "qpos": ("rad, m", "joint positions (beam hinge rad, finger slides m)"),
    "shares": ("1", "sharing ratio s_i (sum 1 over the fingers)"),
    "trial_index": ("1", "index of the trial in its batch (its seed stream)"),
    "failed": ("1", "true where the trial stopped early"),
    "failure": (None, "message of a failed trial, empty otherwise"),
    "done": ("1", "true once every array of the run chunk is written"),
    "t": ("s", "sample time k dt"),
    "desired": ("N", "desired average force y_d"),
    "desired_rate": ("N/s", "desired average rate of force"),
    "agent_names": (None, "finger name"),
    "time": ("s", "sample time k / control rate"),
    "finger": (None, "finger (agent) name"),
    "trial": ("1", "trial id"),
}


def _task_units(config: Config) -> str:
    """Units of ``task`` (J y), by row of J."""
    if config.task.jacobian == task_space.TOTAL:
        return "N"
    if config.task.jacobian == task_space.FORCE_MOMENT:
        return "N, N m"
    return "N times the units of each row of J"


def attrs(name: str, config: Config) -> dict[str, str]:
    """``units`` (where numeric) and ``long_name`` of the array `name` of a run of `config`.

    A signal of the configured law that this module does not describe gets the
    law's own description (`controllers.protocol.Signal.doc`) as its long name.

    Raises:
      KeyError: for an array neither this module nor the law describes.
    """
    if name == "task":
        return {"units": _task_units(config),
                "long_name": f"task variables J y of the force (J: {config.task.jacobian})"}
    if name not in _ATTRS:
        docs = {signal.name: signal.doc for signal in config.law.law.signals}
        return {"long_name": docs[name]}
    units, long_name = _ATTRS[name]
    return {"long_name": long_name} if units is None else {"units": units,
                                                           "long_name": long_name}
