"""The default blueprint saved in every recording: a tab per plant, 3D beside plots.

Per recorded trial: the apparatus in 3D on the left (with a model), and on the
right, top to bottom, the team's average against the desired response and the
target; one tab per finger with its true, measured and estimated force; the
task-level and consensus commands of all fingers; and tabs for the synergy
components, the shares, the moment about the fulcrum against its target and
the beam angle. Several trials of a plant are tabs
of their own; several plants (e.g. ``ideal/`` and ``apparatus/``) are tabs at
the top, each holding its trials. The time panel starts collapsed (time bar
only) on ``sim_time``; the blueprint and selection panels start collapsed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import rerun.blueprint as rrb

from ipms_mj.record.paths import TrialPaths
from ipms_mj.record.timeline import SIM_TIME


@dataclasses.dataclass(frozen=True)
class PlantLayout:
    """What the blueprint shows of one plant.

    Attributes:
      name: title of the plant's tab, e.g. ``"apparatus"`` (None: rerun's default).
      trials: the plant's recorded trials' paths, in recording order (at least one).
      eye: camera of the 3D views (`apparatus.eye_controls`); None when the
        plant is not logged in 3D (no 3D view).
      with_beam: whether the plant logs a beam angle.
      with_moment: whether the plant logs the moment about the fulcrum.
    """

    name: str | None
    trials: tuple[TrialPaths, ...]
    eye: rrb.EyeControls3D | None
    with_beam: bool
    with_moment: bool = False


def _trial_views(paths: TrialPaths, *, eye: rrb.EyeControls3D | None, with_beam: bool,
                 with_moment: bool = False) -> rrb.Container:
    names = paths.agent_names
    forces = rrb.Tabs(*[
        rrb.TimeSeriesView(origin=paths.finger_forces(name), name=f"{name} force (N)")
        for name in names])
    commands = rrb.Tabs(*[
        rrb.TimeSeriesView(origin=paths.root, name=f"{kind} (N/s²)",
                           contents=[paths.command(name, kind) for name in names])
        for kind in ("u_par", "u_perp")])
    extras = [
        rrb.TimeSeriesView(origin=paths.synergy(), name="UCM (N²) and ORT (N)"),
        rrb.TimeSeriesView(origin=paths.root, name="shares",
                           contents=[paths.share(name) for name in names]),
    ]
    if with_moment:
        extras.append(rrb.TimeSeriesView(origin=paths.moment(), name="moment, target 0 (N m)"))
    if with_beam:
        extras.append(rrb.TimeSeriesView(origin=paths.beam_angle, name="beam angle (rad)"))
    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin=paths.team(), name="team average, desired, target (N)"),
        forces, commands, rrb.Tabs(*extras), name=f"{paths.title} signals")
    if eye is None:
        return plots
    return rrb.Horizontal(
        rrb.Spatial3DView(origin=paths.apparatus, name=f"{paths.title} apparatus",
                          eye_controls=eye),
        plots, column_shares=[2, 3], name=paths.title)


def _plant_views(plant: PlantLayout) -> rrb.Container:
    views = [_trial_views(p, eye=plant.eye, with_beam=plant.with_beam,
                          with_moment=plant.with_moment) for p in plant.trials]
    return views[0] if len(views) == 1 else rrb.Tabs(*views, name=plant.name)


def default_blueprint(plants: Sequence[PlantLayout]) -> rrb.Blueprint:
    """The layout of a recording of `plants`: one tab per plant (none for one plant).

    Args:
      plants: the recorded plants, in recording order (at least one).
    """
    views = [_plant_views(plant) for plant in plants]
    return rrb.Blueprint(
        views[0] if len(views) == 1 else rrb.Tabs(*views),
        rrb.TimePanel(timeline=SIM_TIME, state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        auto_views=False,
    )
