"""Exact moments of the ideal plant's linear-Gaussian closed loop (docs/theory.md).

`predict(config, ntrial=K)` gives the expected value of every quadratic
number of a batch's summary.json and its sampling SD for K trials, without
simulating: the team decouples into Laplacian modes (`modes`), each mode's
mean and covariance are propagated exactly (`kernels`, `mode_moments`), the
shares add their part (`share_moments`), and the estimators' expectations
(`moments`) and sampling covariances (`sampling`) follow.
"""

from __future__ import annotations

from ipms_mj.theory.predict import predict

__all__ = ["predict"]
