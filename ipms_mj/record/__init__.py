"""Rerun recordings of runs: the only package of ipms_mj that imports rerun.

`record_plants` writes one complete ``.rrd`` file (atomically) of some trials
of one or several plants (a `PlantPart` each, e.g. ``ideal/`` and
``apparatus/``); `record_trials` is its one-plant form. Of each trial: every
finger's forces and commands, the shares, the team average against the desired
response and the target, per-sample UCM/ORT components, the beam angle, and
with a MuJoCo model the apparatus in 3D with force arrows at the pads; one
``sim_time`` timeline (seconds, duration type), and a default blueprint (a tab
per plant) saved in the file. `check_writable` fails fast on a
path that cannot be written. `open_live` starts a live view (a viewer spawned
here, one already running, or a web viewer served by this process) whose
gRPC URLs `record_plants(live_urls=)` streams to besides the file.

Entity paths, below ``<prefix>trial_<id>/`` for each recorded trial (``id``
its `Trials.trial_index`; see `ipms_mj.record.paths` and docs/recording.md):

- ``fingers/<name>/force/{true,measured,estimate}``  y_i, m_i, yhat_i (N)
- ``fingers/<name>/command/{u_par,u_perp}``  parts of u_i (N/s^2)
- ``fingers/<name>/share``  s_i (two samples: first and last time)
- ``team/{average,desired,target}``  (1/N) sum_i y_i, y_d, y_t (N)
- ``synergy/{ucm,ort}``  per-sample UCM (N^2) and ORT (N) components
- ``apparatus/beam_angle``  beam angle (rad), when the plant reports one
- ``apparatus/{bodies,visual_geometries}/...``  the 3D apparatus (with a model)
- ``apparatus/forces/<name>``  force arrow at each finger's pad (with a model)
"""

from __future__ import annotations

from ipms_mj.record.blueprint import PlantLayout, default_blueprint
from ipms_mj.record.live import LiveView, open_live
from ipms_mj.record.paths import TrialPaths
from ipms_mj.record.recording import PlantPart, record_plants, record_trials
from ipms_mj.record.stream import LiveStreamError, check_writable
from ipms_mj.record.timeline import SIM_TIME

__all__ = [
    "SIM_TIME",
    "LiveStreamError",
    "LiveView",
    "PlantLayout",
    "PlantPart",
    "TrialPaths",
    "check_writable",
    "default_blueprint",
    "open_live",
    "record_plants",
    "record_trials",
]
