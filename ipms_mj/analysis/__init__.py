"""Analyses of finger forces: filtering, RMSE, PCA, UCM, step fits, estimators, I/O.

Pure numpy/scipy on plain arrays (`(ntrial, nstep, nagent)` forces in N and an
`(nstep,)` time base in s), so simulated batches and experimental recordings go
through the same code. Definitions and choices: docs/analysis.md.
"""

from __future__ import annotations

from ipms_mj.analysis.batch import FAILED_KEY, summarize_trial_chunks, summarize_trials
from ipms_mj.analysis.dataio import ForceData, load_forces
from ipms_mj.analysis.deviations import (
    Deviations,
    covariance,
    deviation_chunks,
    deviations,
    trial_means,
)
from ipms_mj.analysis.errors import AnalysisError
from ipms_mj.analysis.estimators import estimate_c_m, estimate_r, estimate_share_covariance
from ipms_mj.analysis.outliers import Outliers, find_outliers
from ipms_mj.analysis.pca import PCAResult, pca, pca_from_covariance
from ipms_mj.analysis.report import format_report
from ipms_mj.analysis.rmse import TeamOutput, mean_and_se, rmse_per_trial
from ipms_mj.analysis.settings import AnalysisConfig, AnalysisSettings
from ipms_mj.analysis.signals import (
    CutoffConvention,
    butterworth_sos,
    design_frequency_hz,
    lowpass,
    window_slice,
    zero_phase_gain,
)
from ipms_mj.analysis.stepfit import StepFit, fit_step, step_response
from ipms_mj.analysis.summary import SCHEMA_KEYS, summarize, summarize_chunks
from ipms_mj.analysis.ucm import (
    Subspaces,
    UCMResult,
    UCMSeries,
    fisher_z,
    subspaces,
    synergy_index,
    ucm_across_trials,
    ucm_from_covariance,
    ucm_pooled,
)

__all__ = [
    "FAILED_KEY",
    "SCHEMA_KEYS",
    "AnalysisConfig",
    "AnalysisError",
    "AnalysisSettings",
    "CutoffConvention",
    "Deviations",
    "ForceData",
    "Outliers",
    "PCAResult",
    "StepFit",
    "Subspaces",
    "TeamOutput",
    "UCMResult",
    "UCMSeries",
    "butterworth_sos",
    "covariance",
    "design_frequency_hz",
    "deviation_chunks",
    "deviations",
    "estimate_c_m",
    "estimate_r",
    "estimate_share_covariance",
    "find_outliers",
    "fisher_z",
    "fit_step",
    "format_report",
    "load_forces",
    "lowpass",
    "mean_and_se",
    "pca",
    "pca_from_covariance",
    "rmse_per_trial",
    "step_response",
    "subspaces",
    "summarize",
    "summarize_chunks",
    "summarize_trial_chunks",
    "summarize_trials",
    "synergy_index",
    "trial_means",
    "ucm_across_trials",
    "ucm_from_covariance",
    "ucm_pooled",
    "window_slice",
    "zero_phase_gain",
]
