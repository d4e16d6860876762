"""Configuration: frozen, self-validating dataclasses; TOML in and out; ``--set``.

Every number that model.md leaves open is a field here, documented where it is
defined. Dotted keys (``consensus.eta``) name ``section.field``; they are what
``ipms-mj config show`` prints and what ``--set`` accepts. A bad value raises
`ConfigError` with one line naming the key, the allowed range and the value.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import sys
import tomllib
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from controllers import feasible, graphs, task_space
from ipms_mj.analysis.errors import AnalysisError
from ipms_mj.analysis.rmse import TeamOutput
from ipms_mj.analysis.settings import AnalysisSettings
from ipms_mj.analysis.signals import butterworth_sos, window_slice
from ipms_mj.apparatus_params import ApparatusParams


class ConfigError(ValueError):
    """A configuration value is missing, unknown or out of range."""


def _fail(section: str, name: str, allowed: str, got: Any) -> typing.NoReturn:
    raise ConfigError(f"{section}.{name}: must be {allowed}, got {got!r}")


def _positive(section: str, name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        _fail(section, name, "a finite number > 0", value)


def _nonnegative(section: str, name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0):
        _fail(section, name, "a finite number >= 0", value)


def _matrix(section: str, name: str, value, shape: tuple[int, int] | None = None) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        _fail(section, name, "a matrix of numbers", value)
    if arr.ndim != 2 or (shape is not None and arr.shape != shape):
        want = f"a {shape[0]}x{shape[1]} matrix" if shape else "a square matrix"
        _fail(section, name, want, value)
    if not np.all(np.isfinite(arr)):
        _fail(section, name, "finite", value)
    return arr


def _spd(section: str, name: str, value, *, semi: bool = False) -> None:
    arr = _matrix(section, name, value)
    if arr.shape[0] != arr.shape[1]:
        _fail(section, name, "a square matrix", value)
    if not np.allclose(arr, arr.T, rtol=0, atol=1e-12 * max(1.0, np.abs(arr).max())):
        _fail(section, name, "symmetric", value)
    eig_min = float(np.linalg.eigvalsh(arr).min())
    if (eig_min < 0) if semi else (eig_min <= 0):
        kind = "positive semi-definite" if semi else "positive definite"
        _fail(section, name, f"{kind} (smallest eigenvalue {eig_min:.3g})", value)


class Discretization(enum.Enum):
    """How the continuous process-noise covariance Q becomes a per-step one."""

    VAN_LOAN = "van_loan"
    """Exact: Q_d = int_0^dt e^{A s} Q e^{A^T s} ds (Van Loan), Q a white-noise intensity."""
    EULER = "euler"
    """First order: Q_d = Q dt (the white-noise-intensity reading, cross terms dropped)."""


class DesiredForm(enum.Enum):
    """Where the desired 2nd-order response comes from."""

    MATRICES = "matrices"
    """The printed A_d, B_d (task.a_d, task.b_d)."""
    ZETA_WN = "zeta_wn"
    """A_d = [[0, 1], [-wn^2, -2 zeta wn]], B_d = [0, wn^2] from task.zeta, task.omega_n_rad_s."""


class Graph(enum.Enum):
    """Interaction graph of the consensus law (undirected, connected)."""

    COMPLETE = "complete"
    RING = "ring"
    PATH = "path"
    STAR = "star"
    ADJACENCY = "adjacency"
    """A weighted adjacency matrix given in consensus.adjacency."""


STEP_TOLERANCE = 1e-6
"""How far, in control steps, trial.duration_s may be from a whole number of steps
(decimal durations such as 0.1 s at 30 Hz are not exact in binary)."""


@dataclasses.dataclass(frozen=True)
class TrialConfig:
    """Duration and sample rate of a trial.

    Attributes:
      duration_s: trial length, s (model.md: 23 s). Samples are at
        t = 0, dt, ..., duration_s; it must be a whole number of control
        steps dt = 1 / control_rate_hz (within 1e-6 of a step), never rounded.
      control_rate_hz: the sensor, estimator and controller rate, Hz. The
        measurement variance R is a per-sample variance at this rate
        (model.md section 2); default 1 kHz, a common force-sensor rate.
    """

    SECTION: ClassVar[str] = "trial"
    duration_s: float = 23.0
    control_rate_hz: float = 1000.0

    def __post_init__(self):
        _positive(self.SECTION, "control_rate_hz", self.control_rate_hz)
        if not (math.isfinite(self.duration_s) and self.duration_s >= 1.0 / self.control_rate_hz):
            _fail(self.SECTION, "duration_s",
                  f">= one control step ({1.0 / self.control_rate_hz:g} s)", self.duration_s)
        steps = self.duration_s * self.control_rate_hz
        if abs(steps - round(steps)) > STEP_TOLERANCE:
            _fail(self.SECTION, "duration_s",
                  f"a whole number of control steps of {1.0 / self.control_rate_hz:g} s "
                  f"(trial.control_rate_hz = {self.control_rate_hz:g}), e.g. "
                  f"{math.floor(steps) / self.control_rate_hz:g} or "
                  f"{math.ceil(steps) / self.control_rate_hz:g}", self.duration_s)

    @property
    def dt_s(self) -> float:
        """Control period, s."""
        return 1.0 / self.control_rate_hz

    @property
    def nstep(self) -> int:
        """Number of samples, t = 0 .. duration_s inclusive."""
        return round(self.duration_s * self.control_rate_hz) + 1


@dataclasses.dataclass(frozen=True)
class AgentsConfig:
    """The agents (fingers).

    Attributes:
      names: one name per agent; N = len(names). Default: person A's index
        and middle finger, then person B's (the apparatus's pad order). The
        apparatus plant has exactly these four pads and refuses other names
        or another order; the ideal plant takes any N >= 2 distinct names.
    """

    SECTION: ClassVar[str] = "agents"
    names: tuple[str, ...] = ("a_index", "a_middle", "b_index", "b_middle")

    def __post_init__(self):
        if len(self.names) < 2:
            _fail(self.SECTION, "names", "at least 2 names", list(self.names))
        if len(set(self.names)) != len(self.names) or not all(self.names):
            _fail(self.SECTION, "names", "distinct non-empty names", list(self.names))


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    """Target and desired team response (model.md section 4), task-level law design.

    Attributes:
      target_force_n: per-finger target y_t, N; the team's average should reach
        it (20 N combined for 4 fingers).
      desired_form: `DesiredForm`: the printed matrices (paper preset) or
        (zeta, wn).
      a_d: desired A_d in companion form [[0, 1], [-a0, -a1]], 1/s^2 and 1/s.
        Printed in the source: [[0, 1], [-82, -13.04]] (wn = 9.055 rad/s,
        zeta = 0.720).
      b_d: desired B_d = [0, b], 1/s^2; printed 82.004 (so the printed
        response's DC gain is 82.004/82, not exactly 1).
      zeta: damping ratio, used when desired_form = "zeta_wn" (fit: 0.72).
      omega_n_rad_s: natural frequency, rad/s, for "zeta_wn" (fit: 9.32).
      q_task: Q_task = Q_task^T > 0 of the task-level Riccati equation; the
        source gives none, I_2 is the default.
      jacobian: the task variables r = J y the task-level law acts on
        (`controllers.task_space`): "total" (the paper's: the team's force,
        J = 1_N^T), "force_moment" (total force and the moment about the
        fulcrum, J = [1_N^T; l^T], lever arms l = apparatus.pad_positions_m,
        4 agents), or the path of a file holding a (k, N) matrix of full row
        rank k < N (.npy, or text with comma or blank separated columns).
      targets: targets r_t of the task variables r = J y, one per row of J in
        its units (N for a force row, N m for a moment row); empty: every
        agent at y_t, J (y_t 1_N) (the total N y_t), but the moment of
        "force_moment" at 0. A total-force row c 1^T must have c N y_t (set
        the total with target_force_n). Shares must be able to meet them
        (`controllers.feasible`).
      moment_bandwidth_ratio: how tightly the moment (every task variable
        after the first) is held relative to the total: its desired response
        is the total's run this many times faster (natural frequency times
        the ratio, same damping and DC gain). 1: the same response.
      beam_feedback: with "force_moment" on the apparatus in MOVING, the
        agents see the beam: the moment's target is its task.targets entry
        minus (kp angle + kd rate) of the measured beam (`controllers.beam`);
        false, or any other plant,
        condition or Jacobian: the moment is held at its target from the
        forces alone.
      beam_kp_n_m_per_rad: kp of that PD, N m/rad. Default I omega_b^2 with
        I = 0.020 kg m^2 (beam 0.0150 plus 4 fingers of 0.02 kg at 0.25 m)
        and omega_b = sqrt(82)/5 = 1.81 rad/s, a factor 5 below the moment
        loop's natural frequency (`controllers.beam`).
      beam_kd_n_m_s_per_rad: kd of that PD, N m s/rad: 2 zeta_b omega_b I
        with zeta_b = 0.7.
      beam_angle_noise_rad: SD of the measured beam angle's noise, per
        sample at the control rate, rad (a guess: 0.3 degrees).
      beam_rate_noise_rad_s: SD of the measured beam rate's noise, per
        sample, rad/s (a guess).
    """

    SECTION: ClassVar[str] = "task"
    target_force_n: float = 5.0
    desired_form: DesiredForm = DesiredForm.MATRICES
    a_d: tuple[tuple[float, ...], ...] = ((0.0, 1.0), (-82.0, -13.04))
    b_d: tuple[float, ...] = (0.0, 82.004)
    zeta: float = 0.72
    omega_n_rad_s: float = 9.32
    q_task: tuple[tuple[float, ...], ...] = ((1.0, 0.0), (0.0, 1.0))
    jacobian: str = task_space.TOTAL
    targets: tuple[float, ...] = ()
    moment_bandwidth_ratio: float = 1.0
    beam_feedback: bool = True
    beam_kp_n_m_per_rad: float = 0.0657
    beam_kd_n_m_s_per_rad: float = 0.0508
    beam_angle_noise_rad: float = 0.005
    beam_rate_noise_rad_s: float = 0.05

    def __post_init__(self):
        s = self.SECTION
        bad = task_space.settings_defect(**{f: getattr(self, f) for f in (
            "moment_bandwidth_ratio", "beam_kp_n_m_per_rad", "beam_kd_n_m_s_per_rad",
            "beam_angle_noise_rad", "beam_rate_noise_rad_s")})
        if bad:
            _fail(s, *bad, getattr(self, bad[0]))
        if self.jacobian not in task_space.NAMED and not Path(self.jacobian).is_file():
            _fail(s, "jacobian", f"{' or '.join(map(repr, task_space.NAMED))} or an existing "
                  "file holding a (k, N) matrix", self.jacobian)
        if not math.isfinite(self.target_force_n):
            _fail(s, "target_force_n", "finite", self.target_force_n)
        a_d = _matrix(s, "a_d", self.a_d, (2, 2))
        if a_d[0, 0] != 0.0 or a_d[0, 1] != 1.0:
            _fail(s, "a_d", "companion form [[0, 1], [-a0, -a1]] (first row [0, 1])",
                  self.a_d)
        if self.desired_form is DesiredForm.MATRICES and np.linalg.eigvals(a_d).real.max() >= 0:
            _fail(s, "a_d", "Hurwitz (a0 > 0 and a1 > 0)", self.a_d)
        b_d = np.array(self.b_d, dtype=float)
        if b_d.shape != (2,) or b_d[0] != 0.0 or not np.all(np.isfinite(b_d)):
            _fail(s, "b_d", "[0, b] with b finite", self.b_d)
        _positive(s, "zeta", self.zeta)
        _positive(s, "omega_n_rad_s", self.omega_n_rad_s)
        _matrix(s, "q_task", self.q_task, (2, 2))
        _spd(s, "q_task", self.q_task)

    def desired_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A_d (2, 2), B_d (2,)) of the desired response, per `desired_form`."""
        if self.desired_form is DesiredForm.ZETA_WN:
            wn, zeta = self.omega_n_rad_s, self.zeta
            return (np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]]),
                    np.array([0.0, wn * wn]))
        return np.array(self.a_d, dtype=float), np.array(self.b_d, dtype=float)


@dataclasses.dataclass(frozen=True)
class ConsensusConfig:
    """Inter-agent (consensus) law.

    Attributes:
      eta: rate gain eta = 1/tau > 0, 1/s; paper 7.41 (tau = 135 ms).
      graph: `Graph`: "complete" (the source's), "ring", "path", "star"
        (centre: agent 0) or "adjacency" (the matrix below).
      adjacency: weighted adjacency matrix (N x N, symmetric, >= 0, zero
        diagonal, connected), used when graph = "adjacency".
    """

    SECTION: ClassVar[str] = "consensus"
    eta: float = 7.41
    graph: Graph = Graph.COMPLETE
    adjacency: tuple[tuple[float, ...], ...] = ()

    def __post_init__(self):
        _positive(self.SECTION, "eta", self.eta)
        if self.graph is Graph.ADJACENCY and not self.adjacency:
            _fail(self.SECTION, "adjacency", "an N x N matrix when graph = 'adjacency'", [])


@dataclasses.dataclass(frozen=True)
class NoiseConfig:
    """Process (motor) and measurement (sensory) noise, model.md section 2.

    The same Q and R are the Kalman filters' model.

    Attributes:
      enabled: draw the noises; false gives the noise-free runs of the
        theorems (the filters keep Q and R as their design model).
      process_var: q in Q = q I_2, the continuous-time covariance (intensity)
        of the process noise on [force, rate], paper 0.095.
      measurement_var: R, the per-sample variance of the measured force at
        the control rate, N^2; paper 2.24. Must be > 0 (the filter divides by it).
      discretization: `Discretization` of Q: "van_loan" (default, exact for
        white noise of intensity Q) or "euler" (Q dt).
    """

    SECTION: ClassVar[str] = "noise"
    enabled: bool = True
    process_var: float = 0.095
    measurement_var: float = 2.24
    discretization: Discretization = Discretization.VAN_LOAN

    def __post_init__(self):
        _nonnegative(self.SECTION, "process_var", self.process_var)
        _positive(self.SECTION, "measurement_var", self.measurement_var)


@dataclasses.dataclass(frozen=True)
class EstimationConfig:
    """Kalman filter start, model.md section 3.

    Attributes:
      p0: initial covariance P(0) of [force, rate], N^2 and (N/s)^2 (source:
        not given). Default I_2: the trial starts at rest with zhat(0) = 0, and
        one N^2 is a loose bound on the pre-trial offset; the rate gain still
        differs from its steady state by 51 % at 1 s and 5.6 % at 2 s
        (docs/model.md).
    """

    SECTION: ClassVar[str] = "estimation"
    p0: tuple[tuple[float, ...], ...] = ((1.0, 0.0), (0.0, 1.0))

    def __post_init__(self):
        _matrix(self.SECTION, "p0", self.p0, (2, 2))
        _spd(self.SECTION, "p0", self.p0, semi=True)


PAPER_SHARE_COVARIANCE = (
    (0.0242, 0.0038, -0.0069, -0.0106),
    (0.0038, 0.0217, -0.0072, -0.0087),
    (-0.0069, -0.0072, 0.0270, -0.0015),
    (-0.0106, -0.0087, -0.0015, 0.0335),
)
"""C_m of model.md section 6."""

SHARE_SUM_TOLERANCE = 1e-3
"""|sum(s) - 1| allowed for fixed shares before they are normalised: published
shares are printed to 4 decimals (the representative trial's sum to 0.9999)."""


@dataclasses.dataclass(frozen=True)
class SharesConfig:
    """Sharing ratios s, model.md section 6.

    Attributes:
      fixed: if non-empty, every trial uses these N shares (each in [0, 1],
        sum 1 within `SHARE_SUM_TOLERANCE`, then normalised to sum exactly 1).
        If empty, shares are drawn per trial: N(1/N, covariance) truncated to
        [0, 1]^N by rejection, then normalised to sum 1.
      covariance: C_m, N x N, symmetric positive definite. The default is the
        paper's C_m, for N = 4 only: with another number of agents it must be
        set (even with fixed shares), or the config is refused naming it.
      max_draws: rejection-sampling attempts per trial before giving up.
    """

    SECTION: ClassVar[str] = "shares"
    fixed: tuple[float, ...] = ()
    covariance: tuple[tuple[float, ...], ...] = PAPER_SHARE_COVARIANCE
    max_draws: int = 10_000

    def __post_init__(self):
        s = self.SECTION
        fixed = np.array(self.fixed, dtype=float)
        if fixed.size:
            if fixed.ndim != 1 or not np.all((fixed >= 0) & (fixed <= 1)):
                _fail(s, "fixed", "shares each in [0, 1]", list(self.fixed))
            if abs(fixed.sum() - 1.0) > SHARE_SUM_TOLERANCE:
                _fail(s, "fixed", f"shares summing to 1 (+- {SHARE_SUM_TOLERANCE:g})",
                      list(self.fixed))
        _matrix(s, "covariance", self.covariance)
        _spd(s, "covariance", self.covariance)
        if self.max_draws < 1:
            _fail(s, "max_draws", "an integer >= 1", self.max_draws)


_ANALYSIS_DEFAULTS = AnalysisSettings()


@dataclasses.dataclass(frozen=True)
class AnalysisConfig:
    """Defaults of the analyses run on a batch (model.md sections 1 and 7).

    Attributes:
      team_output: `TeamOutput`: the RMSE's team output, "average" (compared
        with y_t) or "sum" (compared with N y_t).
      steady_s: steady-state window (start, end), s.
      transient_s: transient window (start, end), s.
      filter_hz: zero-phase Butterworth low-pass cut-off applied before the
        analyses, Hz; 0 disables it.
      drop_outliers: drop trials in which some finger's mean force is below
        outlier_force_n (the study dropped 28 of 210 trials so). Off by
        default, like ``analyze``'s ``--drop-outliers``, so that a batch's
        summary.json equals ``analyze`` on its trials.npz; outliers are
        reported either way.
      outlier_force_n: the outlier threshold, N (20 % of the per-finger average).
    """

    SECTION: ClassVar[str] = "analysis"
    team_output: TeamOutput = _ANALYSIS_DEFAULTS.team_output
    steady_s: tuple[float, ...] = _ANALYSIS_DEFAULTS.steady
    transient_s: tuple[float, ...] = _ANALYSIS_DEFAULTS.transient
    filter_hz: float = _ANALYSIS_DEFAULTS.filter_hz
    drop_outliers: bool = _ANALYSIS_DEFAULTS.drop_outliers
    outlier_force_n: float = _ANALYSIS_DEFAULTS.outlier_threshold_n

    def __post_init__(self):
        for name in ("steady_s", "transient_s"):
            win = getattr(self, name)
            if len(win) != 2 or not (0 <= win[0] < win[1]):
                _fail(self.SECTION, name, "(start, end) with 0 <= start < end, s", list(win))
        _nonnegative(self.SECTION, "filter_hz", self.filter_hz)
        _nonnegative(self.SECTION, "outlier_force_n", self.outlier_force_n)

    def settings(self, t: np.ndarray) -> AnalysisSettings:
        """The `AnalysisSettings` of this section for trials sampled at `t` (nstep,), s.

        The step window is the analysis default clipped to the record; the
        other settings not in this section keep the analysis defaults.
        """
        return AnalysisSettings(
            steady=self.steady_s, transient=self.transient_s, team_output=self.team_output,
            filter_hz=self.filter_hz or None, drop_outliers=self.drop_outliers,
            outlier_threshold_n=self.outlier_force_n).for_record(t)

    def check_trials(self, trial: TrialConfig) -> None:
        """Fail unless these analyses can run on trials of `trial`.

        The windows must lie within a trial and the filter's cut-off below the
        Nyquist rate (checked before a simulation whose summary comes after it).

        Raises:
          ConfigError: naming the key, the allowed range and the value.
        """
        t = np.arange(trial.nstep) * trial.dt_s
        for key in ("steady_s", "transient_s"):
            try:
                window_slice(t, getattr(self, key), name=f"{self.SECTION}.{key}")
            except AnalysisError as err:
                raise ConfigError(
                    f"{err} (trials of trial.duration_s = {trial.duration_s:g} s at "
                    f"trial.control_rate_hz = {trial.control_rate_hz:g}; set it with --set "
                    f"{self.SECTION}.{key}=[START,END])") from None
        try:
            if self.filter_hz:
                butterworth_sos(trial.control_rate_hz, cutoff_hz=self.filter_hz)
        except AnalysisError as err:
            raise ConfigError(f"{self.SECTION}.filter_hz: {err} (0 turns the filter off)") from None


@dataclasses.dataclass(frozen=True)
class RecordingConfig:
    """Rerun recordings.

    Attributes:
      display_rate_hz: rate of the 3D body transforms and force arrows in a
        recording, Hz (the time series keep every sample).
    """

    SECTION: ClassVar[str] = "recording"
    display_rate_hz: float = 100.0

    def __post_init__(self):
        _positive(self.SECTION, "display_rate_hz", self.display_rate_hz)


_SECTIONS = {
    "trial": TrialConfig,
    "agents": AgentsConfig,
    "task": TaskConfig,
    "consensus": ConsensusConfig,
    "noise": NoiseConfig,
    "estimation": EstimationConfig,
    "shares": SharesConfig,
    "analysis": AnalysisConfig,
    "apparatus": ApparatusParams,
    "recording": RecordingConfig,
}


@dataclasses.dataclass(frozen=True)
class Config:
    """The whole configuration of a run; cross-section checks in __post_init__."""

    trial: TrialConfig = TrialConfig()
    agents: AgentsConfig = AgentsConfig()
    task: TaskConfig = TaskConfig()
    consensus: ConsensusConfig = ConsensusConfig()
    noise: NoiseConfig = NoiseConfig()
    estimation: EstimationConfig = EstimationConfig()
    shares: SharesConfig = SharesConfig()
    analysis: AnalysisConfig = AnalysisConfig()
    apparatus: ApparatusParams = ApparatusParams()
    recording: RecordingConfig = RecordingConfig()

    def __post_init__(self):
        n = self.nagent
        if self.shares.fixed and len(self.shares.fixed) != n:
            _fail("shares", "fixed", f"{n} shares (one per agent)", list(self.shares.fixed))
        if np.shape(self.shares.covariance) != (n, n):
            if self.shares.covariance == PAPER_SHARE_COVARIANCE:
                raise ConfigError(
                    f"shares.covariance: the default is the paper's 4x4 C_m, for 4 agents; "
                    f"agents.names has {n}: set shares.covariance to a {n}x{n} symmetric "
                    "positive-definite matrix")
            _fail("shares", "covariance", f"a {n}x{n} matrix", self.shares.covariance)
        if self.consensus.graph is Graph.ADJACENCY:
            adj = _matrix("consensus", "adjacency", self.consensus.adjacency, (n, n))
            if not np.array_equal(adj, adj.T) or np.any(adj < 0) or np.any(np.diag(adj) != 0):
                _fail("consensus", "adjacency",
                      "symmetric, >= 0, with a zero diagonal", self.consensus.adjacency)
        if self.consensus.graph is Graph.RING and n < 3:
            _fail("consensus", "graph", "complete, path or star for N < 3", "ring")
        if not graphs.is_connected(self.adjacency()):
            _fail("consensus", "adjacency", "a connected graph (the theorems need it)",
                  self.consensus.adjacency)
        if self.task.jacobian == task_space.FORCE_MOMENT and n != len(
                self.apparatus.pad_positions_m):
            _fail("task", "jacobian", f"'total' or a file for {n} agents ('force_moment' takes "
                  "its lever arms from the apparatus's 4 pads)", self.task.jacobian)
        problem = task_space.defect(self.task_jacobian(), n)
        if problem:
            _fail("task", "jacobian", problem, self.task.jacobian)
        bad = feasible.defect(self.task_jacobian(), self.task_targets(), self.task.target_force_n,
                              np.array(self.shares.fixed), SHARE_SUM_TOLERANCE)
        if bad:
            key = bad[0] if "." in bad[0] else f"task.{bad[0]}"
            got = self.shares.fixed if key == "shares.fixed" else self.task.targets
            raise ConfigError(f"{key}: must be {bad[1]}, got {list(got)!r}")

    @property
    def nagent(self) -> int:
        """Number of agents N."""
        return len(self.agents.names)

    def task_jacobian(self) -> np.ndarray:
        """(k, N) task Jacobian J of `task.jacobian` (checked in __post_init__)."""
        name = self.task.jacobian
        if name == task_space.TOTAL:
            return task_space.total(self.nagent)
        if name == task_space.FORCE_MOMENT:
            return task_space.force_moment(np.array(self.apparatus.pad_positions_m))
        return _read_matrix(Path(name))

    def task_targets(self) -> np.ndarray:
        """(k,) targets r_t of the task variables (`task.targets`, or their default)."""
        if self.task.targets:
            return np.array(self.task.targets, dtype=float)
        return task_space.default_targets(self.task_jacobian(), self.task.jacobian,
                                          self.task.target_force_n)

    def share_constraints(self) -> feasible.ShareConstraints | None:
        """The shares consistent with the task targets; None for J = 1^T (any s summing to 1)."""
        cons = feasible.constraints(self.task_jacobian(), self.task_targets(),
                                    self.task.target_force_n)
        return None if cons is None or cons.only_sum else cons

    def adjacency(self) -> np.ndarray:
        """(N, N) adjacency matrix of the interaction graph."""
        n, graph = self.nagent, self.consensus.graph
        if graph is Graph.ADJACENCY:
            return np.array(self.consensus.adjacency, dtype=float)
        return {Graph.COMPLETE: graphs.complete, Graph.RING: graphs.ring,
                Graph.PATH: graphs.path, Graph.STAR: graphs.star}[graph](n)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Plain nested dict (enums as their values, tuples as lists)."""
        return {name: {f.name: _plain(getattr(getattr(self, name), f.name))
                       for f in dataclasses.fields(getattr(self, name))}
                for name in _SECTIONS}

    def to_toml(self) -> str:
        """TOML text that `from_toml` reads back to an equal Config."""
        lines = []
        for section, values in self.to_dict().items():
            lines.append(f"[{section}]")
            lines.extend(f"{key} = {toml_value(value)}" for key, value in values.items())
            lines.append("")
        return "\n".join(lines)


def _read_matrix(path: Path) -> np.ndarray:
    """A 2-D float matrix from a .npy or a comma/blank separated text file."""
    try:
        if path.suffix == ".npy":
            mat = np.load(path, allow_pickle=False)
        else:
            text = path.read_text(encoding="utf-8")
            mat = np.loadtxt(text.splitlines(), delimiter="," if "," in text else None, ndmin=2)
        return np.asarray(mat, dtype=float)
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise ConfigError(f"task.jacobian: cannot read a matrix from {path}: {err}") from None


def _plain(value: Any) -> Any:
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def toml_value(value: Any) -> str:
    """`value` (a plain value of `Config.to_dict`) as TOML text."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else
                                                         ("inf" if value > 0 else "-inf"))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _scalar(hint: Any, value: Any) -> Any:
    """The scalar `value` as type `hint`; TypeError (or ValueError for enums) otherwise."""
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return hint(value)
    allowed = {bool: (bool,), int: (int,), float: (int, float), str: (str,)}[hint]
    if not isinstance(value, allowed) or (hint is not bool and isinstance(value, bool)):
        raise TypeError
    return float(value) if hint is float else value


def _coerce(section: str, name: str, hint: Any, value: Any) -> Any:
    """Convert a TOML/--set value to the field's type, or fail naming the key."""
    try:
        if typing.get_origin(hint) is tuple:
            if not isinstance(value, (list, tuple)):
                raise TypeError
            inner = typing.get_args(hint)[0]
            return tuple(_coerce(section, name, inner, v) for v in value)
        return _scalar(hint, value)
    except TypeError:
        _fail(section, name, f"of type {_type_name(hint)}", value)
    except ValueError:
        allowed = ", ".join(repr(m.value) for m in hint)
        _fail(section, name, f"one of {allowed}", value)


def _type_name(hint: Any) -> str:
    if typing.get_origin(hint) is tuple:
        return f"list of {_type_name(typing.get_args(hint)[0])}"
    return getattr(hint, "__name__", str(hint))


def from_dict(data: Mapping[str, Mapping[str, Any]], base: Config | None = None) -> Config:
    """Apply nested overrides `data` on `base` (defaults if None) and validate.

    Raises:
      ConfigError: for an unknown section or key, a value of the wrong type,
        or a value out of range.
    """
    base = base or Config()
    sections = {}
    for section, cls in _SECTIONS.items():
        current = getattr(base, section)
        overrides = dict(data.get(section, {}))
        hints = typing.get_type_hints(cls, globalns=vars(sys.modules[cls.__module__]))
        names = [f.name for f in dataclasses.fields(cls)]
        for key in overrides:
            if key not in names:
                raise ConfigError(f"{section}.{key}: unknown key; {section} has "
                                  + ", ".join(names))
        values = {k: _coerce(section, k, hints[k], v) for k, v in overrides.items()}
        try:
            sections[section] = dataclasses.replace(current, **values)
        except ConfigError:
            raise
        except ValueError as err:  # ApparatusParams' own checks: "field must be ..., got ..."
            raise ConfigError(f"{section}.{str(err).replace(' must be', ': must be', 1)}") from None
    for section in data:
        if section not in _SECTIONS:
            raise ConfigError(f"{section}: unknown section; sections are "
                              + ", ".join(_SECTIONS))
    return Config(**sections)


def from_toml(text: str, base: Config | None = None, *, source: str = "<toml>") -> Config:
    """Read TOML overrides on `base`. Errors name `source`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source}: not valid TOML: {err}") from None
    for section, values in data.items():
        if not isinstance(values, dict):
            raise ConfigError(f"{source}: {section}: expected a [section] table, got {values!r}")
    return from_dict(data, base)


def load(path: str | Path, base: Config | None = None) -> Config:
    """Read a TOML config file (overrides on `base`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"{path}: cannot read config: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: not a TOML file: TOML is UTF-8 text, byte {err.start} "
                          f"is {err.object[err.start:err.start + 1]!r}") from None
    return from_toml(text, base, source=str(path))


def parse_set(assignments: list[str]) -> dict[str, dict[str, Any]]:
    """Parse ``KEY=VALUE`` strings into nested overrides.

    VALUE is read as a TOML value (``7.41``, ``true``, ``[0.3, 0.2, 0.2, 0.3]``,
    ``"ring"``); a bare word that is not TOML is taken as a string (``ring``).

    Raises:
      ConfigError: if an assignment has no ``=`` or its key is not ``section.field``.
    """
    out: dict[str, dict[str, Any]] = {}
    for item in assignments:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or key.count(".") != 1:
            raise ConfigError(f"--set {item!r}: expected section.key=value, e.g. consensus.eta=6")
        section, name = key.split(".")
        try:
            value = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        out.setdefault(section, {})[name] = value
    return out
