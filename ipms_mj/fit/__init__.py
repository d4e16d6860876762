"""Fitting the model to data: one trial (`fit_trial`) and a study's moments (docs/fit.md)."""

from __future__ import annotations

from ipms_mj.fit.replicate import TrialFit, fit_trial

__all__ = ["TrialFit", "fit_trial"]
