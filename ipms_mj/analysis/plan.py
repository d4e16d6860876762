"""The checked settings of one `summarize` call, and the filter step they imply.

Everything that does not depend on the forces is checked here, once, before
any trial is read, so bad arguments fail before long work.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ipms_mj.analysis.deviations import Deviations
from ipms_mj.analysis.errors import AnalysisError, check_finite, check_time
from ipms_mj.analysis.rmse import TeamOutput
from ipms_mj.analysis.settings import AnalysisSettings
from ipms_mj.analysis.signals import (
    CutoffConvention,
    butterworth_sos,
    lowpass,
    window_slice,
    zero_phase_gain,
)
from ipms_mj.analysis.ucm import Subspaces, subspaces


@dataclasses.dataclass(frozen=True)
class Plan:
    """What `summarize` does to every trial, with the arguments checked.

    Attributes:
      t: (nstep,) uniform sample times, s.
      fs_hz: sampling rate, Hz.
      target_force_n: per-finger target y_t, N.
      steady, transient, step_window: the windows (start, stop), s, as given.
      steady_sl, transient_sl, step_sl: their samples.
      team_output: what the RMSE compares with the target.
      jacobian: (m, nagent) task Jacobian as given, or None for total force.
      filter_hz: low-pass cut-off, Hz, or None for no filter.
      filter_order: Butterworth order of one pass.
      cutoff_convention: where the cut-off sits on the zero-phase response.
      sos: (nsection, 6) the filter's sections, or None.
      drop_outliers: whether outlier trials are dropped.
      outlier_threshold_n: outlier threshold, N.
      pca_deviations: the deviations of the main PCA.
      step_fit_rate_hz: rate the step fit decimates to, Hz.
      agent_names: (nagent,) finger names, or None for f0, f1, ...
      series: whether the across-trials UCM series is returned.
    """

    t: np.ndarray
    fs_hz: float
    target_force_n: float
    steady: tuple[float, float]
    transient: tuple[float, float]
    step_window: tuple[float, float]
    steady_sl: slice
    transient_sl: slice
    step_sl: slice
    team_output: TeamOutput
    jacobian: np.ndarray | None
    filter_hz: float | None
    filter_order: int
    cutoff_convention: CutoffConvention
    sos: np.ndarray | None
    drop_outliers: bool
    outlier_threshold_n: float
    pca_deviations: Deviations
    step_fit_rate_hz: float
    agent_names: Sequence[str] | None
    series: bool

    @property
    def nstep(self) -> int:
        """Samples per trial."""
        return len(self.t)

    def names(self, nagent: int) -> list[str]:
        """The finger names for `nagent` fingers.

        Raises:
          AnalysisError: if `agent_names` has another length.
        """
        if self.agent_names is None:
            return [f"f{i}" for i in range(nagent)]
        names = list(self.agent_names)
        if len(names) != nagent:
            raise AnalysisError(f"agent_names must have {nagent} entries (one per finger), "
                                f"got {len(names)}")
        return names

    def subspaces(self, nagent: int) -> Subspaces:
        """UCM and ORT of the Jacobian for `nagent` fingers (raises on a bad Jacobian)."""
        return subspaces(nagent, self.jacobian)

    def filtered(self, force: np.ndarray) -> np.ndarray:
        """(k, nstep, nagent) forces to analyse, N, in C order: low-passed unless no filter."""
        if self.sos is None:
            # A copy only if not C order: plants may hand over a transposed view, and the
            # analyses reshape and reduce over (trial, time). lowpass returns C order.
            return np.ascontiguousarray(force)
        return lowpass(force, self.fs_hz, cutoff_hz=self.filter_hz, order=self.filter_order,
                       convention=self.cutoff_convention)

    def filter_info(self) -> dict | None:
        """The filter as ``settings.filter`` of the summary (None if off)."""
        if self.sos is None:
            return None
        gain = zero_phase_gain(self.sos, self.filter_hz, self.fs_hz)
        return {
            "kind": "butterworth low-pass, zero-phase (sosfiltfilt)",
            "cutoff_hz": float(self.filter_hz), "order": int(self.filter_order),
            "cutoff_convention": self.cutoff_convention.value,
            "zero_phase_gain_at_cutoff_db": float(20 * np.log10(gain)),
        }


def make_plan(t: np.ndarray, settings: AnalysisSettings, *, target_force_n: float,
              jacobian: np.ndarray | None = None, agent_names: Sequence[str] | None = None,
              series: bool = False) -> Plan:
    """Check `settings` against the time base `t` (nstep,), s, into a `Plan`.

    Args:
      t: (nstep,) uniform sample times, s.
      settings: the analyses' windows, filter, choices and thresholds.
      target_force_n: per-finger target y_t, N.
      jacobian: (m, nagent) task Jacobian; None for total force.
      agent_names: (nagent,) finger names; None for f0, f1, ...
      series: whether to return the across-trials UCM series.

    Raises:
      AnalysisError: naming the argument, for a bad time base, window, number
        or filter. The Jacobian is checked when the number of fingers is known
        (`Plan.subspaces`).
    """
    fs_hz = check_time(t, np.size(t))
    t = np.asarray(t, dtype=np.float64)
    sos = None if settings.filter_hz is None else butterworth_sos(
        fs_hz, cutoff_hz=settings.filter_hz, order=settings.filter_order,
        convention=settings.cutoff_convention)
    return Plan(
        t=t, fs_hz=fs_hz, target_force_n=check_finite(target_force_n, name="target_force_n"),
        steady=settings.steady, transient=settings.transient,
        step_window=settings.step_window,
        steady_sl=window_slice(t, settings.steady, name="steady"),
        transient_sl=window_slice(t, settings.transient, name="transient"),
        step_sl=window_slice(t, settings.step_window, name="step_window"),
        team_output=settings.team_output, jacobian=jacobian, filter_hz=settings.filter_hz,
        filter_order=settings.filter_order, cutoff_convention=settings.cutoff_convention,
        sos=sos, drop_outliers=settings.drop_outliers,
        outlier_threshold_n=settings.outlier_threshold_n,
        pca_deviations=settings.pca_deviations, step_fit_rate_hz=settings.step_fit_rate_hz,
        agent_names=agent_names, series=bool(series),
    )
