"""The agents' whole law: Kalman update, task-level and consensus commands, prediction.

With a task Jacobian J (k, N) (`controllers.task_space`), task variables r = J y:

    u = u_task + u_cons,  u_task = J^+ a_r  (in range(J^T)),
    a_r = alpha_d zr + gamma_d r_t - (1/2) B_c^T P_c (zr - zd)    per task variable,
    u_cons = (1/N) (y_t L_J s - L_J yhat - eta L_J ydothat),  L_J = P L P  (in null(J)),

zr = [J_r yhat, J_r ydothat] the row's estimate, P = I - J^+ J. With J J^+ = I
each task variable obeys r'' = a_r, the paper's task-level law on its own
target; J u_cons = 0, so the consensus moves only null(J). For J = 1_N^T
(the paper's) this is model.md section 5, with the paper's arithmetic kept
(`task_space.law_rows`, `task_space.consensus_laplacian`).

`LawParams` holds what the law needs of a configuration. The arithmetic is
in `controllers.kernels`, which knows nothing of how forces arise; the
paper's law on the law protocol (`controllers.law_consensus`) runs it in
both plants' compiled loops, trial by trial. `TeamController` is the same
law one step at a time from Python, on the time-major `StepLog`: the
reference the tests check the compiled law and the theorems with.

Layout: an estimate or state is (2, ntrial, N): row 0 force (N), row 1 rate
(N/s).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers import consensus, estimation, graphs, kernels, task_space
from controllers.beam import BeamFeedback
from controllers.task_level import TaskLaw


@dataclasses.dataclass(frozen=True)
class LawParams:
    """Everything the law needs, precomputed once per configuration.

    Attributes:
      dt_s: control period, s.
      nstep: number of control steps.
      gains: (nstep, 2) Kalman gain of each step.
      task: the first task variable's law (for a total row the average's).
      laplacian: (N, N) graph Laplacian L.
      eta: rate gain, 1/s.
      target_force_n: per-finger target y_t, N.
      jacobian: (k, N) task Jacobian J, rows in physical units.
      targets: (k,) targets r_t of r = J y (N, N m).
      rows: (k, N) the task variables as the law uses them (`task_space.law_rows`).
      spread: (N, k) rows^+ (u_task = spread a_r).
      tasks: each row's task law (tasks[0] is `task`).
      consensus_laplacian: (N, N) L_J = P L P (L for J = 1^T).
      beam: the beam feedback onto the moment's target (used by the
        apparatus in MOVING), or None.
    """

    dt_s: float
    nstep: int
    gains: np.ndarray
    task: TaskLaw
    laplacian: np.ndarray
    eta: float
    target_force_n: float
    jacobian: np.ndarray
    targets: np.ndarray
    rows: np.ndarray
    spread: np.ndarray
    tasks: tuple[TaskLaw, ...]
    consensus_laplacian: np.ndarray
    beam: BeamFeedback | None = None

    @classmethod
    def build(
        cls,
        *,
        dt_s: float,
        nstep: int,
        a_d: np.ndarray,
        b_d: np.ndarray,
        q_task: np.ndarray,
        target_force_n: float,
        eta: float,
        adjacency: np.ndarray,
        q_d: np.ndarray,
        measurement_var: float,
        p0: np.ndarray,
        jacobian: np.ndarray | None = None,
        targets: np.ndarray | None = None,
        moment_bandwidth_ratio: float = 1.0,
        beam: dict | None = None,
    ) -> LawParams:
        """Solve the Riccati equations, run the gain recursion, build the Laplacian.

        Args:
          dt_s: control period, s.
          nstep: number of control steps.
          a_d: (2, 2) desired A_d of the total (first task variable).
          b_d: (2,) desired B_d.
          q_task: (2, 2) Q_task of every task variable's Riccati equation.
          target_force_n: per-finger target y_t, N.
          eta: rate gain, 1/s.
          adjacency: (N, N) interaction graph.
          q_d: (2, 2) per-step process-noise covariance.
          measurement_var: R, N^2.
          p0: (2, 2) initial estimate covariance.
          jacobian: (k, N) J; None: the paper's 1_N^T.
          targets: (k,) r_t; None: `task_space.default_targets` of a named J.
          moment_bandwidth_ratio: the desired response of every row after the
            first runs this many times faster (`task_space.scaled_response`).
          beam: None, or the keyword arguments of `BeamFeedback.build` but the
            row's law and response (kp, kd, angle_sd_rad, rate_sd_rad_s, row).
        """
        adjacency = np.asarray(adjacency, dtype=float)
        n = adjacency.shape[0]
        jac = task_space.total(n) if jacobian is None else np.asarray(jacobian, dtype=float)
        goals = (task_space.default_targets(jac, "", target_force_n) if targets is None
                 else np.asarray(targets, dtype=float))
        rows, law_targets, spread = task_space.law_rows(jac, goals, target_force_n)
        seq = estimation.gain_sequence(dt_s, q_d, measurement_var, p0, nstep)
        responses = [task_space.scaled_response(a_d, b_d, 1.0 if r == 0 else
                                                moment_bandwidth_ratio) for r in range(len(rows))]
        tasks = tuple(TaskLaw.build(a, b, q_task, target_force_n=float(goal), dt_s=dt_s,
                                    nstep=nstep)
                      for (a, b), goal in zip(responses, law_targets, strict=True))
        lap = graphs.laplacian(adjacency)
        feedback = None
        if beam is not None:
            row = beam["row"]
            feedback = BeamFeedback.build(row, tasks[row], *responses[row], dt_s,
                                          target=float(law_targets[row]),
                                          **{key: v for key, v in beam.items() if key != "row"})
        return cls(dt_s, nstep, seq.table(nstep), tasks[0], lap, eta, target_force_n, jac, goals,
                   rows, spread, tasks, task_space.consensus_laplacian(lap, jac), feedback)

    @property
    def nagent(self) -> int:
        """Number of agents N."""
        return self.laplacian.shape[0]

    @property
    def ntask(self) -> int:
        """Number of task variables k."""
        return self.rows.shape[0]

    def command_matrix(self) -> np.ndarray:
        """(2, N, N + k) map from [yhat, ydothat] to [u_cons - bias, a_r - offset_k].

        Columns 0..N-1: -(1/N) L_J (yhat + eta ydothat) (`consensus.rows_block`);
        column N + r: task variable r's feedback on its estimate
        [rows_r yhat, rows_r ydothat].
        """
        n = self.nagent
        task_columns = [np.vstack([law.feedback[0] * row[:, None],
                                   law.feedback[1] * row[:, None]])
                        for law, row in zip(self.tasks, self.rows, strict=True)]
        mat = np.hstack([consensus.rows_block(self.consensus_laplacian, self.eta), *task_columns])
        return mat.reshape(2, n, n + self.ntask)

    def offsets(self) -> np.ndarray:
        """(nstep, k) each task variable's offset at each step (C-contiguous), N/s^2 per unit."""
        return np.ascontiguousarray(np.stack([law.offset for law in self.tasks], axis=1))

    def share_bias(self, shares: np.ndarray) -> np.ndarray:
        """(ntrial, N) (1/N) y_t L_J s of shares (ntrial, N), N/s^2."""
        return consensus.share_bias(self.consensus_laplacian, shares, self.target_force_n)


@dataclasses.dataclass(frozen=True)
class StepLog:
    """Time-major arrays `TeamController.step` fills, row k at control step k.

    Attributes:
      estimate: (nstep, 2, ntrial, N) posterior [yhat (N), ydothat (N/s)].
      u: (nstep, ntrial, N) command, N/s^2.
      a_task: (nstep, ntrial) first task variable's command, N/s^2.
      u_perp: (nstep, ntrial, N) consensus command u_cons, N/s^2 (u_task = u - u_perp).
    """

    estimate: np.ndarray
    u: np.ndarray
    a_task: np.ndarray
    u_perp: np.ndarray

    @classmethod
    def empty(cls, nstep: int, ntrial: int, nagent: int) -> StepLog:
        """Uninitialised arrays for nstep steps."""
        return cls(np.empty((nstep, 2, ntrial, nagent)), np.empty((nstep, ntrial, nagent)),
                   np.empty((nstep, ntrial)), np.empty((nstep, ntrial, nagent)))


class TeamController:
    """The N agents' estimators and commands for a batch of trials (the test-facing reference).

    The plants' compiled loops take `prior`, `bias`, `matrix` and `offsets`
    and run the kernels themselves (module docstring). Here, per control step
    k: `step(k, measured, log)` runs the measurement update, writes the
    posterior and the commands into row k of `log`, and advances the
    estimates to step k + 1 (the agent knows its own command). Estimates
    start at zhat(0) = 0.

    Attributes:
      prior: (2, ntrial, N) the prior estimates of the next step.
      bias: (ntrial, N) (1/N) y_t L_J s, N/s^2.
      matrix: (2, N, N + k) `LawParams.command_matrix`.
      offsets: (nstep, k) `LawParams.offsets`.
    """

    def __init__(self, params: LawParams, shares: np.ndarray):
        """Set up the controllers of a batch.

        Args:
          params: the law.
          shares: (ntrial, N) sharing ratios.
        """
        self.params = params
        self.prior = np.zeros((2, shares.shape[0], params.nagent))
        self.bias = params.share_bias(shares)
        self.matrix = params.command_matrix()
        self.offsets = params.offsets()

    def step(self, k: int, measured: np.ndarray, log: StepLog) -> None:
        """Measurement update with step k's forces, the commands, then the time update.

        Args:
          k: control step.
          measured: (ntrial, N) measured forces, N.
          log: where row k of the posterior and the commands go.
        """
        p = self.params
        kernels.update_and_command(measured, self.prior, p.gains[k, 0], p.gains[k, 1],
                                   self.matrix, self.bias, self.offsets[k], p.spread,
                                   log.estimate[k], log.u[k], log.a_task[k], log.u_perp[k])
        kernels.propagate(log.estimate[k], log.u[k], p.dt_s, self.prior)
