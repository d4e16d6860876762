"""The entity-path scheme: the one place that spells every path of a recording.

Every recorded trial lives under its own root, ``<prefix>trial_<id>`` (``id``
being the trial's `Trials.trial_index`), whether one trial is recorded or many,
so a path never depends on how many trials a file holds:

=================================================  ==========================
path (below the trial root)                        what
=================================================  ==========================
``fingers/<name>/force/{true,measured,estimate}``  y_i, m_i, yhat_i, N
``fingers/<name>/command/{u_par,u_perp}``          task-level / consensus part of u_i, N/s^2
``fingers/<name>/share``                           sharing ratio s_i, 1
``team/{average,desired,target}``                  (1/N) sum_i y_i, y_d, y_t, N
``synergy/{ucm,ort}``                              per-sample UCM (N^2) and ORT (N) components
``apparatus/beam_angle``                           beam angle, rad (when the plant reports it)
``task/moment/{moment,target}``                    moment about the fulcrum and its target 0, N m
``apparatus/bodies/<body>``                        body poses (3D, with a model)
``apparatus/visual_geometries/<body>/<geom>``      static geometry (3D, with a model)
``apparatus/forces/<name>``                        force arrow at finger <name>'s pad (3D)
=================================================  ==========================
"""

from __future__ import annotations

import dataclasses

FORCE_KINDS = ("true", "measured", "estimate")
"""Leaves of ``fingers/<name>/force``."""
COMMAND_KINDS = ("u_par", "u_perp")
"""Leaves of ``fingers/<name>/command``."""
TEAM_KINDS = ("average", "desired", "target")
"""Leaves of ``team``."""
SYNERGY_KINDS = ("ucm", "ort")
"""Leaves of ``synergy``."""
MOMENT_KINDS = ("moment", "target")
"""Leaves of ``task/moment``."""


def clean_prefix(prefix: str) -> str:
    """The root `prefix` names: ``"ideal"``, ``"ideal/"``, ``"/ideal/"`` all give ``"ideal/"``.

    ``""`` and ``"/"`` give ``""``.
    """
    stripped = prefix.strip("/")
    return f"{stripped}/" if stripped else ""


@dataclasses.dataclass(frozen=True)
class TrialPaths:
    """Entity paths of one recorded trial.

    Attributes:
      root: the trial's root, ``<prefix>trial_<id>``.
      agent_names: the finger names, in the order of the trials' agent axis.
    """

    root: str
    agent_names: tuple[str, ...]

    @classmethod
    def of(cls, prefix: str, trial_id: int, agent_names: tuple[str, ...]) -> TrialPaths:
        """Paths of trial `trial_id` below `prefix` (e.g. ``"ideal/"``, or ``""``)."""
        return cls(root=f"{clean_prefix(prefix)}trial_{int(trial_id)}", agent_names=agent_names)

    @property
    def title(self) -> str:
        """A human name for views: the root with spaces, e.g. ``ideal trial_0``."""
        return self.root.replace("/", " ")

    def finger_force(self, name: str, kind: str) -> str:
        """``fingers/<name>/force/<kind>``, kind in `FORCE_KINDS`."""
        return f"{self.root}/fingers/{name}/force/{kind}"

    def finger_forces(self, name: str) -> str:
        """``fingers/<name>/force``, the parent of a finger's force series."""
        return f"{self.root}/fingers/{name}/force"

    def command(self, name: str, kind: str) -> str:
        """``fingers/<name>/command/<kind>``, kind in `COMMAND_KINDS`."""
        return f"{self.root}/fingers/{name}/command/{kind}"

    def share(self, name: str) -> str:
        """``fingers/<name>/share``."""
        return f"{self.root}/fingers/{name}/share"

    def team(self, kind: str = "") -> str:
        """``team/<kind>`` (kind in `TEAM_KINDS`), or ``team`` itself."""
        return f"{self.root}/team/{kind}" if kind else f"{self.root}/team"

    def synergy(self, kind: str = "") -> str:
        """``synergy/<kind>`` (kind in `SYNERGY_KINDS`), or ``synergy`` itself."""
        return f"{self.root}/synergy/{kind}" if kind else f"{self.root}/synergy"

    @property
    def apparatus(self) -> str:
        """``apparatus``, the root of the 3D scene (z up, metres)."""
        return f"{self.root}/apparatus"

    @property
    def beam_angle(self) -> str:
        """``apparatus/beam_angle``."""
        return f"{self.apparatus}/beam_angle"

    def moment(self, kind: str = "") -> str:
        """``task/moment/<kind>`` (kind in `MOMENT_KINDS`), or ``task/moment`` itself."""
        return f"{self.root}/task/moment/{kind}" if kind else f"{self.root}/task/moment"

    def pad_force(self, name: str) -> str:
        """``apparatus/forces/<name>``, the arrow at finger `name`'s pad."""
        return f"{self.apparatus}/forces/{name}"

    def series(self, *, beam_angle: bool, moment: bool = False) -> tuple[str, ...]:
        """Every scalar time series of the trial, in logging order.

        Args:
          beam_angle: whether the plant reports a beam angle.
          moment: whether the trials carry the moment about the fulcrum.
        """
        paths = []
        for name in self.agent_names:
            paths += [self.finger_force(name, kind) for kind in FORCE_KINDS]
            paths += [self.command(name, kind) for kind in COMMAND_KINDS]
            paths.append(self.share(name))
        paths += [self.team(kind) for kind in TEAM_KINDS]
        paths += [self.synergy(kind) for kind in SYNERGY_KINDS]
        if beam_angle:
            paths.append(self.beam_angle)
        if moment:
            paths += [self.moment(kind) for kind in MOMENT_KINDS]
        return tuple(paths)
