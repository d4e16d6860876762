"""The agents' whole law: Kalman update, task-level and consensus commands, prediction.

`LawParams` holds what the law needs of a configuration; `TeamController`
sets up a batch of trials (each trial's share bias, the command matrix, the
prior estimates). The arithmetic is in `controllers.kernels`, which knows
nothing of how forces arise: both plants run those same functions on the
`TeamController`'s arrays inside their own compiled loops (the ideal plant's
`kernels.ideal_steps`, the apparatus's MuJoCo control callback), trial by
trial. `TeamController.step` and `predict` run the same law one step at a time
from Python, on the time-major `Record` (what the tests check it against).

Layout: an estimate or state is (2, ntrial, N): row 0 force (N), row 1 rate
(N/s).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers import consensus, estimation, graphs, kernels
from controllers.task_level import TaskLaw


@dataclasses.dataclass(frozen=True)
class LawParams:
    """Everything the law needs, precomputed once per configuration.

    Attributes:
      dt_s: control period, s.
      nstep: number of control steps.
      gains: (nstep, 2) Kalman gain of each step.
      task: the task-level law.
      laplacian: (N, N) graph Laplacian.
      eta: rate gain, 1/s.
      target_force_n: per-finger target y_t, N.
    """

    dt_s: float
    nstep: int
    gains: np.ndarray
    task: TaskLaw
    laplacian: np.ndarray
    eta: float
    target_force_n: float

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
    ) -> LawParams:
        """Solve the Riccati equation, run the gain recursion, build the Laplacian."""
        seq = estimation.gain_sequence(dt_s, q_d, measurement_var, p0, nstep)
        task = TaskLaw.build(a_d, b_d, q_task, target_force_n=target_force_n, dt_s=dt_s,
                             nstep=nstep)
        return cls(dt_s, nstep, seq.table(nstep), task, graphs.laplacian(adjacency), eta,
                   target_force_n)

    @property
    def nagent(self) -> int:
        """Number of agents N."""
        return self.laplacian.shape[0]

    def command_matrix(self) -> np.ndarray:
        """(2, N, N + 1) map from [yhat, ydothat] to [u_perp - bias, a_task - offset_k].

        Columns 0..N-1: -(1/N) L (yhat + eta ydothat) (`consensus.rows_block`);
        column N: the task-level feedback on the averages (mean yhat, mean ydothat).
        """
        n = self.nagent
        average = np.full((n, 1), 1.0 / n)
        task_column = np.vstack([self.task.feedback[0] * average, self.task.feedback[1] * average])
        mat = np.hstack([consensus.rows_block(self.laplacian, self.eta), task_column])
        return mat.reshape(2, n, n + 1)


@dataclasses.dataclass(frozen=True)
class Record:
    """Time-major arrays `TeamController.step` fills, row k at control step k.

    Attributes:
      estimate: (nstep, 2, ntrial, N) posterior [yhat (N), ydothat (N/s)].
      u: (nstep, ntrial, N) command, N/s^2.
      a_task: (nstep, ntrial) task-level command, N/s^2 (u_par = a_task 1).
      u_perp: (nstep, ntrial, N) inter-agent command, N/s^2.
    """

    estimate: np.ndarray
    u: np.ndarray
    a_task: np.ndarray
    u_perp: np.ndarray

    @classmethod
    def empty(cls, nstep: int, ntrial: int, nagent: int) -> Record:
        """Uninitialised arrays for nstep steps."""
        return cls(np.empty((nstep, 2, ntrial, nagent)), np.empty((nstep, ntrial, nagent)),
                   np.empty((nstep, ntrial)), np.empty((nstep, ntrial, nagent)))


class TeamController:
    """The N agents' estimators and commands for a batch of trials.

    The plants' compiled loops advance `prior` with `bias` and `matrix`
    themselves (module docstring). From Python, per control step k:
    `step(k, measured, rec)` runs the measurement update and writes the
    posterior and the commands into row k of `rec`; the caller applies
    ``rec.u[k]``; `predict(k, rec)` then advances the estimates to step k + 1
    (from the posterior of the last `step`). Estimates start at zhat(0) = 0.

    The arithmetic runs in `controllers.kernels`, trial by trial in a fixed
    order (no BLAS, whose matmul changed its result with the number of rows
    here), so a trial's numbers do not depend on the other trials in the batch.

    Attributes:
      prior: (2, ntrial, N) the prior estimates of the next step.
      bias: (ntrial, N) (1/N) y_t L s, N/s^2.
      matrix: (2, N, N + 1) `LawParams.command_matrix`.
    """

    def __init__(self, params: LawParams, shares: np.ndarray):
        """Set up the controllers of a batch.

        Args:
          params: the law.
          shares: (ntrial, N) sharing ratios.
        """
        self.params = params
        self.prior = np.zeros((2, shares.shape[0], params.nagent))
        self.bias = consensus.share_bias(params.laplacian, shares, params.target_force_n)
        self.matrix = params.command_matrix()

    def step(self, k: int, measured: np.ndarray, rec: Record) -> None:
        """Measurement update with step k's forces, then the commands.

            zhat+ = zhat- + K_k (m - yhat-)
            u_perp = (1/N)(y_t L s - L (yhat + eta ydothat)),
            a_task = feedback . zbar + offset_k,  u = a_task 1 + u_perp

        Args:
          k: control step.
          measured: (ntrial, N) measured forces, N.
          rec: where row k of the posterior and the commands go.
        """
        p = self.params
        kernels.update_and_command(measured, self.prior, p.gains[k, 0], p.gains[k, 1],
                                   self.matrix, self.bias, p.task.offset[k], rec.estimate[k],
                                   rec.u[k], rec.a_task[k], rec.u_perp[k])

    def predict(self, k: int, rec: Record) -> None:
        """Time update zhat- <- F zhat+ + B u of step k (the agent knows its own command)."""
        kernels.propagate(rec.estimate[k], rec.u[k], self.params.dt_s, self.prior)
