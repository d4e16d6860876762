"""The law's settings: the task, consensus, noise and estimation sections of a config.

Owned here, beside the laws that use them, each a frozen dataclass that checks
itself (`controllers.checks`); `ipms_mj.config` composes them with the other
sections. `NoiseConfig` is here too: its Q and R are the Kalman filters'
design model (and the plants draw the same noises), and its discretisation is
`controllers.estimation.process_noise_cov`'s.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import warnings
from pathlib import Path
from typing import ClassVar

import numpy as np

from controllers import checks, graphs, task_level, task_space
from controllers.estimation import process_noise_cov

FORCE_LIMIT_N = 1e100
"""Largest force scale a config may set, N (task.target_force_n; noise.process_var up to its
square): the analyses sum squared forces over up to 1e7 steps x 1e7 trials, 1e214 N^2 at
this limit, well inside float64 (1.8e308)."""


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


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    """Target and desired team response (model.md section 4), task-level law design.

    Attributes:
      target_force_n: per-finger target y_t > 0, N, at most `FORCE_LIMIT_N`
        (1e100); the team's average should reach it (20 N combined for 4 fingers).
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
        source gives none, I_2 is the default. The equation must have a finite
        stabilising solution with the desired response (and the faster one of
        moment_bandwidth_ratio), or the config is refused.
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
        false, or any other plant, condition or Jacobian: the moment is held
        at its target from the forces alone.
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
      beam_observer: with beam feedback, the team runs a beam observer
        (`controllers.beam_observer`): from the measured angle and rate and
        its own estimated moment it estimates the beam's angle and rate and
        the moment its force estimates miss, d; the PD acts on the
        observer's angle and rate, and the moment's estimate becomes
        M_hat + d_hat (at a stop d is held). false: the PD on the raw
        measurements, the moment's estimate the forces' alone.
      beam_observer_intensity_n2_m2_per_s: intensity q of d's random walk in
        the observer, N^2 m^2 / s. Default (2 s^2)^2 / S_0 = 0.0619 of the
        moment of the agents' steady force-estimation errors (s = 0.064 N m,
        S_0 = 1.1e-3 N^2 m^2 s at the default noise, 1 kHz and arms 0.25 m:
        `beam_observer.moment_error_intensity`).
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
    beam_observer: bool = True
    beam_observer_intensity_n2_m2_per_s: float = 0.0619

    def __post_init__(self):
        s = self.SECTION
        checks.positive("moment_bandwidth_ratio", self.moment_bandwidth_ratio, section=s)
        checks.positive("beam_observer_intensity_n2_m2_per_s",
                        self.beam_observer_intensity_n2_m2_per_s, section=s)
        if self.beam_feedback and self.beam_observer:
            for name in ("beam_angle_noise_rad", "beam_rate_noise_rad_s"):
                if not getattr(self, name) > 0:
                    checks.fail(name, "> 0 with task.beam_observer (the observer's measurement "
                                "noise)", getattr(self, name), section=s)
        for name in ("beam_kp_n_m_per_rad", "beam_kd_n_m_s_per_rad", "beam_angle_noise_rad",
                     "beam_rate_noise_rad_s"):
            checks.nonnegative(name, getattr(self, name), section=s)
        if self.jacobian not in task_space.NAMED and not Path(self.jacobian).is_file():
            checks.fail("jacobian", f"{' or '.join(map(repr, task_space.NAMED))} or an existing "
                        "file holding a (k, N) matrix", self.jacobian, section=s)
        checks.positive("target_force_n", self.target_force_n, section=s, most=FORCE_LIMIT_N)
        a_d = checks.matrix("a_d", self.a_d, (2, 2), section=s)
        if a_d[0, 0] != 0.0 or a_d[0, 1] != 1.0:
            checks.fail("a_d", "companion form [[0, 1], [-a0, -a1]] (first row [0, 1])",
                        self.a_d, section=s)
        if self.desired_form is DesiredForm.MATRICES and np.linalg.eigvals(a_d).real.max() >= 0:
            checks.fail("a_d", "Hurwitz (a0 > 0 and a1 > 0)", self.a_d, section=s)
        b_d = np.array(self.b_d, dtype=float)
        if b_d.shape != (2,) or b_d[0] != 0.0 or not np.all(np.isfinite(b_d)):
            checks.fail("b_d", "[0, b] with b finite", self.b_d, section=s)
        checks.positive("zeta", self.zeta, section=s)
        checks.positive("omega_n_rad_s", self.omega_n_rad_s, section=s)
        checks.matrix("q_task", self.q_task, (2, 2), section=s)
        checks.spd("q_task", self.q_task, section=s)
        self._check_riccati()

    def _check_riccati(self) -> None:
        """Fail unless every task variable's Riccati equation has a finite stabilising solution.

        For the total's desired response, then for the other task variables' faster one
        (moment_bandwidth_ratio).
        """
        keys = ("task.a_d, task.b_d" if self.desired_form is DesiredForm.MATRICES
                else "task.zeta, task.omega_n_rad_s")
        a_d, b_d = self.desired_matrices()
        q_task = tuple(map(tuple, np.array(self.q_task, dtype=float).tolist()))  # hashable
        cases = [(1.0, "desired_form", self.desired_form.value, keys)]
        if self.moment_bandwidth_ratio != 1.0:
            cases.append((self.moment_bandwidth_ratio, "moment_bandwidth_ratio",
                          self.moment_bandwidth_ratio, f"{keys} and task.moment_bandwidth_ratio"))
        for ratio, key, got, what in cases:
            with np.errstate(over="ignore", invalid="ignore"):
                alpha_d, gamma_d = task_level.normal_form(
                    *task_space.scaled_response(a_d, b_d, ratio))
            if not np.all(np.isfinite([*alpha_d, gamma_d])):
                checks.fail(key, f"such that the desired response (set by {what}) has a "
                            "finite normal form", got, section=self.SECTION)
            if not _riccati_solvable(tuple(alpha_d.tolist()), q_task):
                checks.fail("q_task", "a Q_task whose task-level Riccati equation has a finite "
                            f"stabilising solution with the desired response of {what}",
                            self.q_task, section=self.SECTION)

    def desired_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A_d (2, 2), B_d (2,)) of the desired response, per `desired_form`."""
        if self.desired_form is DesiredForm.ZETA_WN:
            wn, zeta = self.omega_n_rad_s, self.zeta
            return (np.array([[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]]),
                    np.array([0.0, wn * wn]))
        return np.array(self.a_d, dtype=float), np.array(self.b_d, dtype=float)


@functools.lru_cache(maxsize=64)
def _riccati_solvable(alpha_d: tuple[float, ...], q_task: tuple[tuple[float, ...], ...]) -> bool:
    """Whether the task-level Riccati equation of `alpha_d` (2,) and `q_task` (2, 2) is solved.

    That is, has a finite stabilising solution. Cached: every construction of a TaskConfig
    asks. Overflow warnings are silenced; the answer is the result.
    """
    with np.errstate(over="ignore", invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            p_c = task_level.riccati(np.array(alpha_d), np.array(q_task))
        except (np.linalg.LinAlgError, ValueError):  # ValueError: scipy's own overflow
            return False
    return bool(np.all(np.isfinite(p_c)))


@dataclasses.dataclass(frozen=True)
class ConsensusConfig:
    """Inter-agent (consensus) law.

    Attributes:
      eta: rate gain eta = 1/tau > 0, 1/s; paper 7.41 (tau = 135 ms).
      graph: `Graph`: "complete" (the source's), "ring", "path", "star"
        (centre: agent 0) or "adjacency" (the matrix below).
      adjacency: weighted adjacency matrix (N x N, symmetric, >= 0, zero
        diagonal, connected), used when graph = "adjacency" (if given with
        another graph, still a finite matrix).
    """

    SECTION: ClassVar[str] = "consensus"
    eta: float = 7.41
    graph: Graph = Graph.COMPLETE
    adjacency: tuple[tuple[float, ...], ...] = ()

    def __post_init__(self):
        checks.positive("eta", self.eta, section=self.SECTION)
        if self.graph is Graph.ADJACENCY and not self.adjacency:
            checks.fail("adjacency", "an N x N matrix when graph = 'adjacency'", [],
                        section=self.SECTION)
        if self.adjacency:  # its N x N shape and weights are the config's (it knows N)
            checks.matrix("adjacency", self.adjacency, section=self.SECTION)

    def adjacency_matrix(self, nagent: int) -> np.ndarray:
        """(nagent, nagent) adjacency matrix of the interaction graph."""
        if self.graph is Graph.ADJACENCY:
            return np.array(self.adjacency, dtype=float)
        return {Graph.COMPLETE: graphs.complete, Graph.RING: graphs.ring,
                Graph.PATH: graphs.path, Graph.STAR: graphs.star}[self.graph](nagent)


@dataclasses.dataclass(frozen=True)
class NoiseConfig:
    """Process (motor) and measurement (sensory) noise, model.md section 2.

    The same Q and R are the Kalman filters' model.

    Attributes:
      enabled: draw the noises; false gives the noise-free runs of the
        theorems (the filters keep Q and R as their design model).
      process_var: q in Q = q I_2, the continuous-time covariance (intensity)
        of the process noise on [force, rate], paper 0.095; at most
        `FORCE_LIMIT_N` squared (1e200).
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
        checks.nonnegative("process_var", self.process_var, section=self.SECTION,
                           most=FORCE_LIMIT_N ** 2)
        checks.positive("measurement_var", self.measurement_var, section=self.SECTION)

    def process_cov(self, dt_s: float) -> np.ndarray:
        """Per-step process-noise covariance Q_d (2, 2) on [force, rate], for a period `dt_s` s."""
        return process_noise_cov(dt_s, self.process_var,
                                 van_loan=self.discretization is Discretization.VAN_LOAN)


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
        checks.matrix("p0", self.p0, (2, 2), section=self.SECTION)
        checks.spd("p0", self.p0, semi=True, section=self.SECTION)


