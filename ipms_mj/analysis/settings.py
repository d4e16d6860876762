"""The analysis settings, owned here with their checks: `AnalysisSettings` and its config section.

`summarize` and `summarize_chunks` take one `AnalysisSettings`, a frozen,
self-checking value whose defaults are THE defaults. The config's
``[analysis]`` section, `AnalysisConfig`, is the part of it that a run's
configuration sets, under the TOML keys that are an interface (units in the
names; 0 Hz turns the filter off); it takes its defaults from
`AnalysisSettings` and builds one (`AnalysisConfig.settings`). What depends on
the trials' time base (windows inside the record, a cut-off below Nyquist) is
checked by `ipms_mj.analysis.plan.make_plan`, which knows it, or before a
simulation by `AnalysisConfig.check_trials`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import numpy as np

from controllers import checks
from controllers.checks import ConfigError
from ipms_mj.analysis.deviations import Deviations
from ipms_mj.analysis.errors import AnalysisError, check_choice, check_finite
from ipms_mj.analysis.rmse import TeamOutput
from ipms_mj.analysis.signals import CutoffConvention, butterworth_sos, window_slice


@dataclasses.dataclass(frozen=True)
class AnalysisSettings:
    """How `summarize` analyses a batch (definitions: docs/analysis.md).

    Choices may be given as members or their value strings; they are stored
    as members. Windows are (start, stop) in s, checked against the record by
    `make_plan`.

    Attributes:
      steady: steady-state window, s (RMSE, PCA, UCM, C_m).
      transient: transient window, s (R).
      step_window: samples of the step-response fit, s.
      team_output: what the RMSE compares with the target.
      filter_hz: zero-phase Butterworth low-pass cut-off, Hz; None: no filter.
      filter_order: Butterworth order of one pass.
      cutoff_convention: where the cut-off sits on the zero-phase response.
      drop_outliers: drop the outlier trials (they are reported either way).
      outlier_threshold_n: a trial is an outlier if some finger's mean force
        is below it, N.
      pca_deviations: the deviations of the main PCA.
      step_fit_rate_hz: rate the step fit decimates to, Hz.

    Raises:
      AnalysisError: naming the field, for a bad choice or number.
    """

    steady: tuple[float, float] = (16.0, 23.0)
    transient: tuple[float, float] = (2.0, 16.0)
    step_window: tuple[float, float] = (0.0, 2.0)
    team_output: TeamOutput = TeamOutput.AVERAGE
    filter_hz: float | None = 15.0
    filter_order: int = 2
    cutoff_convention: CutoffConvention = CutoffConvention.SINGLE_PASS
    drop_outliers: bool = False
    outlier_threshold_n: float = 1.0
    pca_deviations: Deviations = Deviations.POOLED
    step_fit_rate_hz: float = 200.0

    def __post_init__(self):
        checked = {
            "cutoff_convention": check_choice(CutoffConvention, self.cutoff_convention,
                                              name="cutoff_convention"),
            "team_output": check_choice(TeamOutput, self.team_output, name="team_output"),
            "drop_outliers": bool(self.drop_outliers),
            "outlier_threshold_n": check_finite(self.outlier_threshold_n,
                                                name="outlier_threshold_n"),
            "pca_deviations": check_choice(Deviations, self.pca_deviations,
                                           name="pca_deviations"),
            "step_fit_rate_hz": check_finite(self.step_fit_rate_hz, name="step_fit_rate_hz",
                                             positive=True),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    def for_record(self, t: np.ndarray) -> AnalysisSettings:
        """These settings with the step window clipped to the record `t` (nstep,), s.

        So that short trials (and records starting after the step) still fit.
        """
        start, stop = self.step_window
        return dataclasses.replace(self, step_window=(max(start, float(t[0])),
                                                      min(stop, float(t[-1]))))


_DEFAULTS = AnalysisSettings()


@dataclasses.dataclass(frozen=True)
class AnalysisConfig:
    """Defaults of the analyses run on a batch (model.md sections 1 and 7).

    Attributes:
      team_output: `TeamOutput`: the RMSE's team output, "average" (compared
        with y_t) or "sum" (compared with N y_t).
      steady_s: steady-state window (start, end), s, 0 <= start < end, finite.
      transient_s: transient window (start, end), s, as steady_s.
      filter_hz: zero-phase Butterworth low-pass cut-off applied before the
        analyses, Hz, in [1e-6 fs/2, fs/2) (`signals.MIN_CUTOFF_FRACTION`);
        0 disables it.
      drop_outliers: drop trials in which some finger's mean force is below
        outlier_force_n (the study dropped 28 of 210 trials so). Off by
        default, like ``analyze``'s ``--drop-outliers``, so that a batch's
        summary.json equals ``analyze`` on its trials.npz; outliers are
        reported either way.
      outlier_force_n: the outlier threshold, N (20 % of the per-finger average).
    """

    SECTION: ClassVar[str] = "analysis"
    team_output: TeamOutput = _DEFAULTS.team_output
    steady_s: tuple[float, ...] = _DEFAULTS.steady
    transient_s: tuple[float, ...] = _DEFAULTS.transient
    filter_hz: float = _DEFAULTS.filter_hz
    drop_outliers: bool = _DEFAULTS.drop_outliers
    outlier_force_n: float = _DEFAULTS.outlier_threshold_n

    def __post_init__(self):
        for name in ("steady_s", "transient_s"):
            win = getattr(self, name)
            if len(win) != 2 or not (0 <= win[0] < win[1] < math.inf):
                checks.fail(name, "(start, end) with 0 <= start < end finite, s", list(win),
                            section=self.SECTION)
        checks.nonnegative("filter_hz", self.filter_hz, section=self.SECTION)
        checks.nonnegative("outlier_force_n", self.outlier_force_n, section=self.SECTION)

    def settings(self, t: np.ndarray) -> AnalysisSettings:
        """The `AnalysisSettings` of this section for trials sampled at `t` (nstep,), s.

        The step window is the analysis default clipped to the record; the
        other settings not in this section keep the analysis defaults.
        """
        return AnalysisSettings(
            steady=self.steady_s, transient=self.transient_s, team_output=self.team_output,
            filter_hz=self.filter_hz or None, drop_outliers=self.drop_outliers,
            outlier_threshold_n=self.outlier_force_n).for_record(t)

    def check_trials(self, *, duration_s: float, control_rate_hz: float) -> None:
        """Fail unless these analyses can run on trials of `duration_s` s at `control_rate_hz` Hz.

        The windows must lie within a trial and the filter's cut-off below the
        Nyquist rate (checked before a simulation whose summary comes after it).

        Raises:
          ConfigError: naming the key, the allowed range and the value.
        """
        t = np.arange(round(duration_s * control_rate_hz) + 1) * (1.0 / control_rate_hz)
        for key in ("steady_s", "transient_s"):
            try:
                window_slice(t, getattr(self, key), name=f"{self.SECTION}.{key}")
            except AnalysisError as err:
                raise ConfigError(
                    f"{err} (trials of trial.duration_s = {duration_s:g} s at "
                    f"trial.control_rate_hz = {control_rate_hz:g}; set it with --set "
                    f"{self.SECTION}.{key}=[START,END])") from None
        try:
            if self.filter_hz:
                butterworth_sos(control_rate_hz, cutoff_hz=self.filter_hz)
        except AnalysisError as err:
            raise ConfigError(f"{self.SECTION}.filter_hz: {err} (0 turns the filter off)") from None
