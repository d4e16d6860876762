"""The analysis settings: one frozen, self-checking value whose defaults are THE defaults.

`summarize` and `summarize_chunks` take one `AnalysisSettings`; the config's
``[analysis]`` section (`ipms_mj.config.AnalysisConfig`) takes its defaults
from here and builds one (`AnalysisConfig.settings`). What depends on the
trials' time base (windows inside the record, a cut-off below Nyquist) is
checked by `ipms_mj.analysis.plan.make_plan`, which knows it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ipms_mj.analysis.deviations import Deviations
from ipms_mj.analysis.errors import check_choice, check_finite
from ipms_mj.analysis.rmse import TeamOutput
from ipms_mj.analysis.signals import CutoffConvention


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
