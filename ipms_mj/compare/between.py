"""Between-plant metrics: how far the plants' true finger forces are apart, per window."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from ipms_mj import config as config_mod
from ipms_mj.analysis import AnalysisError, window_slice
from ipms_mj.analysis.batch import FAILED_KEY
from ipms_mj.trials import Trials

WINDOWS = ("whole", "steady", "transient")
"""Windows of the between-plant metrics: the whole trial and the two analysis windows."""


@dataclasses.dataclass(frozen=True)
class PlantDifference:
    """How far the plants' true finger forces are apart in one time window.

    With d_kti = F_app,kti - F_ideal,kti (trial k, sample t, finger i), over
    the trials that failed in neither plant and the window's samples:

    Attributes:
      window_s: (start, stop) of the window, s (both ends included).
      rmse_per_finger_n: (nagent,) sqrt(mean_kt d_kti^2), N.
      rmse_fingers_n: sqrt(mean_kti d_kti^2), all fingers pooled, N.
      rmse_team_n: sqrt(mean_kt dbar_kt^2) of the team average dbar = (1/N) sum_i d_i, N.
      max_abs_n: max_kti |d_kti|, N.
      max_abs_team_n: max_kt |dbar_kt|, N.
    """

    window_s: tuple[float, float]
    rmse_per_finger_n: tuple[float, ...]
    rmse_fingers_n: float
    rmse_team_n: float
    max_abs_n: float
    max_abs_team_n: float

    def __post_init__(self):
        values = (*self.rmse_per_finger_n, self.rmse_fingers_n, self.rmse_team_n,
                  self.max_abs_n, self.max_abs_team_n)
        if not all(np.isfinite(v) and v >= 0 for v in values):
            raise ValueError(f"PlantDifference: metrics must be finite and >= 0, got {values}")

    @classmethod
    def of(cls, diff: np.ndarray, window_s: tuple[float, float]) -> PlantDifference:
        """The metrics of differences `diff` (ntrial, nsample, nagent), N, in `window_s` (s)."""
        team = diff.mean(axis=2)
        return cls(window_s=(float(window_s[0]), float(window_s[1])),
                   rmse_per_finger_n=tuple(np.sqrt(np.mean(diff ** 2, axis=(0, 1))).tolist()),
                   rmse_fingers_n=float(np.sqrt(np.mean(diff ** 2))),
                   rmse_team_n=float(np.sqrt(np.mean(team ** 2))),
                   max_abs_n=float(np.abs(diff).max()), max_abs_team_n=float(np.abs(team).max()))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict, keys as the attributes."""
        out = dataclasses.asdict(self)
        out["window_s"], out["rmse_per_finger_n"] = list(self.window_s), list(
            self.rmse_per_finger_n)
        return out


@dataclasses.dataclass(frozen=True)
class BetweenPlants:
    """Between-plant metrics of the whole trial and of the analysis windows.

    Attributes:
      windows: `WINDOWS` name -> its `PlantDifference`.
      agent_names: finger names, the order of every per-finger value.
      trial_ids: indices of the trials compared (failed in neither plant).
      excluded_trial_ids: indices of the trials left out (failed in a plant).
    """

    windows: Mapping[str, PlantDifference]
    agent_names: tuple[str, ...]
    trial_ids: tuple[int, ...]
    excluded_trial_ids: tuple[int, ...]

    def __post_init__(self):
        if tuple(self.windows) != WINDOWS:
            raise ValueError(f"BetweenPlants.windows: must have the keys {WINDOWS}, "
                             f"got {tuple(self.windows)}")

    @classmethod
    def of(cls, ideal: Trials, apparatus: Trials, analysis: config_mod.AnalysisConfig
           ) -> BetweenPlants:
        """Compare two batches of the same trials (ntrial, nstep, nagent forces, N).

        Raises:
          AnalysisError: if every trial failed in one of the plants.
        """
        failed = ideal.failed | apparatus.failed
        rows = np.flatnonzero(~failed)
        if not len(rows):
            raise AnalysisError(f"all {ideal.ntrial} trials failed in one of the plants: "
                                "no trial to compare")
        t = ideal.t
        spans = {"whole": (float(t[0]), float(t[-1])), "steady": analysis.steady_s,
                 "transient": analysis.transient_s}
        windows = {}
        for name in WINDOWS:
            cols = window_slice(t, spans[name], name=f"the {name} window")
            windows[name] = PlantDifference.of(
                apparatus.force[rows, cols] - ideal.force[rows, cols], spans[name])
        ids = ideal.trial_index
        return cls(windows=windows, agent_names=tuple(ideal.agent_names),
                   trial_ids=tuple(int(k) for k in ids[rows]),
                   excluded_trial_ids=tuple(int(k) for k in ids[failed]))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: names, trial ids, then one dict per window."""
        return {"agent_names": list(self.agent_names), "trial_ids": list(self.trial_ids),
                FAILED_KEY: list(self.excluded_trial_ids),
                **{name: diff.to_dict() for name, diff in self.windows.items()}}
