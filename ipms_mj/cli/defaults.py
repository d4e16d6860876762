"""The choices and defaults the parser shows that other modules own, copied.

``ipms-mj --help`` and ``ipms-mj CMD --help`` import neither MuJoCo, numba,
SciPy nor NumPy (`ipms_mj.cli.parser`): the owners below import them, so
their few names and numbers are copied here; tests/test_cli_help.py checks
every copy against its owner, so a change there fails until it is made here.
"""

from __future__ import annotations

PRESETS = ("paper", "paper-zeta-wn", "representative-trial", "moving-level")
"""The names of `ipms_mj.config.presets.PRESETS`, in order."""
DEFAULT_PRESET = "paper"
"""`ipms_mj.config.presets.DEFAULT_PRESET`."""
CONDITIONS = ("fixed", "moving")
"""The values of `ipms_mj.plants.params.Condition`."""
PLANTS = ("ideal", "apparatus")
"""The values of `ipms_mj.runner.Plant`."""

ZARR_NAME, NPZ_NAME = "trials.zarr", "trials.npz"
"""`ipms_mj.store.ZARR_NAME` and ``NPZ_NAME``."""
DTYPES = ("float64", "float32")
"""`ipms_mj.store.DTYPES`."""
AGENT_SIGNALS = ("force", "rate", "measured", "estimate", "u", "u_par", "u_perp")
"""`ipms_mj.trials.AGENT_SIGNALS`."""

TEAM_OUTPUTS = ("average", "sum")
"""The values of `ipms_mj.analysis.TeamOutput`."""
TEAM_OUTPUT = "average"
"""``AnalysisConfig().team_output``'s value (`ipms_mj.analysis.AnalysisConfig`)."""
STEADY_S = (16.0, 23.0)
"""``AnalysisConfig().steady_s``, s."""
TRANSIENT_S = (2.0, 16.0)
"""``AnalysisConfig().transient_s``, s."""
FILTER_HZ = 15.0
"""``AnalysisConfig().filter_hz``, Hz."""
OUTLIER_FORCE_N = 1.0
"""``AnalysisConfig().outlier_force_n``, N."""
STEP_WINDOW_S = (0.0, 2.0)
"""``AnalysisSettings().step_window``, s (`ipms_mj.analysis.AnalysisSettings`)."""
TARGET_FORCE_N = 5.0
"""``TaskConfig().target_force_n``, N (`ipms_mj.config.TaskConfig`)."""
LAB_AGENTS = 4
"""A lab file's finger count without ``--fingers``: ``len(AgentsConfig().names)``.

``export`` reads no config, so a lab file of another finger count names its columns.
"""
TIME_SPELLINGS = ("time", "time_s", "t", "t_s", "time (s)", "time [s]")
"""`ipms_mj.analysis.csvdata.TIME_SPELLINGS`."""
TRIAL_SPELLINGS = ("trial", "trial_index", "trial_id", "trial_no", "trial_nr", "trial_number")
"""`ipms_mj.analysis.csvdata.TRIAL_SPELLINGS`."""

BATCH_SIZE_PX = (1600, 2000)
"""`ipms_mj.figures.batch.BATCH_SIZE_PX`, pixels."""
FIT_PARAMS = ("task.zeta", "task.omega_n_rad_s", "consensus.eta", "noise.process_var",
              "noise.measurement_var", "task.target_force_n", "shares.covariance")
"""`ipms_mj.fit.params.CHOICES`."""
FIT_DEFAULT = FIT_PARAMS[:5]
"""`ipms_mj.fit.params.DEFAULT`."""
