"""The model paper's published numbers (``ipms_mj/data/published.toml``), for comparison.

The file holds them exactly as printed, with the citation; its comments say
where each number comes from and why Tables II and III sit under the summary
schema's ``trial_means`` keys.
"""

from __future__ import annotations

import tomllib
from importlib import resources

DATA_FILE = "published.toml"
"""Name of the data file in the package's ``data`` directory."""


def published() -> dict:
    """The published numbers, in the summary.json schema where they have a place.

    Returns:
      ``{"citation": {"model", "experiment"},
      "simulation"/"experiment": {"rmse": {"mean", "se"} (N),
      "pca": {"trial_means": {"explained_variance_pct" (4,) %, "angle_deg" (4,) deg}},
      "ucm": {"trial_means": {"v_ucm", "v_ort"} (N^2), "dv"}}},
      "table1": {"zeta", "omega_n_rad_s", "eta", "shares", "team": {"mean", "se"},
      "fingers": [{"mean", "se"}] x 4} (RMSE, N)}``: a new dict on every call.
    """
    text = resources.files("ipms_mj").joinpath("data", DATA_FILE).read_text(encoding="utf-8")
    return tomllib.loads(text)
