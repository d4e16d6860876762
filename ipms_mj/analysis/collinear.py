"""A lab file's finger columns checked for (near) linear dependence: a display or sum column.

A finger's force varies across trials with a part of its own (its motor and
sensor noise). A column computed from the others (a display of the total,
a copy, a constant) has none, and would enter PCA and the UCM analysis as a
finger with a singular covariance: the numbers come out wrong without a sign.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ipms_mj.analysis.errors import AnalysisError

MIN_OWN_SD = 0.05
"""The least own part a finger column must have: its across-trial SD not explained by
the columns before it, as a fraction of its across-trial SD (a linear regression).

Why 0.05: a real finger's own part is far above it; in 40 simulated trials at
500 Hz of the presets paper, paper-zeta-wn and representative-trial (strong
synergies: V_ORT 1.7-3.5 % of V_TOT), the smallest is 0.46. A display column,
the fingers' sum, with it and the fingers written to 3 or 2 decimals, has 0.0016
or 0.016 in the paper preset: the rounding against the total force's across-trial
SD (0.4 N). So a display column is caught while its rounding is below about 5 % of
the total's SD."""


def check_independent(force: np.ndarray, names: Sequence[str], *, source: str) -> None:
    """Raise unless every finger column varies across trials with a part of its own.

    Columns are taken in order; column j's own part is the root mean square of
    its across-trial deviations d (force minus the trials' mean at each sample,
    pooled over samples) after the least-squares fit on the earlier columns'
    d, relative to the RMS of its d (the pivot |R_jj| / ||d_j|| of a QR
    decomposition). A single trial has no across-trial deviations: not checked.

    Args:
      force: (ntrial, nstep, nagent) finger forces, N, finite.
      names: the nagent finger (column) names.
      source: the file, for the message.

    Raises:
      AnalysisError: naming the first column that does not vary across trials, or
        whose own part is below `MIN_OWN_SD`, with the combination it follows.
    """
    if force.shape[0] < 2:
        return
    dev = (force - force.mean(axis=0)).reshape(-1, force.shape[2])
    norms = np.linalg.norm(dev, axis=0)
    if not norms.all():
        name = names[int(np.flatnonzero(norms == 0)[0])]
        raise AnalysisError(f"{source}: column {name!r} does not vary across trials: not a "
                            "finger (leave it out with --fingers)")
    r = np.linalg.qr(dev / norms, mode="r")  # column j's own part: |R_jj|
    own = np.abs(np.diag(r))
    if (own >= MIN_OWN_SD).all():
        return
    j = int(np.flatnonzero(own < MIN_OWN_SD)[0])
    coef = np.linalg.lstsq(dev[:, :j], dev[:, j], rcond=None)[0]
    terms = " + ".join(f"{c:.3g} {n}" for c, n in zip(coef, names[:j], strict=True)
                       if abs(c) >= 0.01 * np.abs(coef).max())
    raise AnalysisError(
        f"{source}: column {names[j]!r} is (nearly) a linear combination of the columns before "
        f"it, {names[j]} ~ {terms}: its own part is {100 * own[j]:.2f} % of its across-trial "
        f"SD, a finger needs {100 * MIN_OWN_SD:g} % (a display or sum column? leave it out "
        "with --fingers)")
