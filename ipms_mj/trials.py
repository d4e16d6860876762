"""The one result type of every plant: arrays of a batch of trials, and its npz I/O.

Array names in ``trials.npz`` are an interface (users' scripts read them):

=================  =========================  =====================================
name               shape                      meaning
=================  =========================  =====================================
``t``              (nstep,)                   time, s (t[0] = 0, uniform)
``force``          (ntrial, nstep, nagent)    true finger force y_i, N
``rate``           (ntrial, nstep, nagent)    true rate of force ydot_i, N/s
``measured``       (ntrial, nstep, nagent)    measured force m_i = y_i + v_i, N
``estimate``       (ntrial, nstep, nagent)    Kalman estimate yhat_i (posterior), N
``u``              (ntrial, nstep, nagent)    command u_i (second derivative of force), N/s^2
``u_par``          (ntrial, nstep, nagent)    task-level part, in range(J^T) (1^T: a_task 1), N/s^2
``u_perp``         (ntrial, nstep, nagent)    inter-agent part, in null(J), N/s^2
``shares``         (ntrial, nagent)           sharing ratios s, sum 1
``desired``        (nstep,)                   desired average force y_d, N
``desired_rate``   (nstep,)                   desired average rate, N/s
``target_force_n`` ()                         per-finger target y_t, N
``agent_names``    (nagent,)                  finger names
``trial_index``    (ntrial,)                  index of each trial in its batch (its seed stream)
``failed``         (ntrial,)                  True where the trial stopped early
``estimate_rate``  (ntrial, nstep, nagent)    Kalman estimate ydothat_i (posterior), N/s
``task``           (ntrial, nstep, k)         task variables J y of ``force`` (run's J)
``moment``         (ntrial, nstep)            moment l^T y of ``force``, N m (4 agents)
=================  =========================  =====================================

Plants may add their own signals (``beam_angle``, ``actuator_force``, ...) in
`Trials.extra`; they are saved under their own names. Sample k of every signal
is at time t[k]: the measurement taken then, the estimate after it, and the
command applied from t[k] to t[k+1].
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from ipms_mj.atomic import atomic_open

AGENT_SIGNALS = (
    "force",
    "rate",
    "measured",
    "estimate",
    "u",
    "u_par",
    "u_perp",
)
"""Names of the (ntrial, nstep, nagent) arrays every plant returns."""


@dataclasses.dataclass(frozen=True)
class Trials:
    """A batch of simulated trials.

    Attributes:
      t: (nstep,) time, s.
      signals: the `AGENT_SIGNALS` arrays, each (ntrial, nstep, nagent).
      shares: (ntrial, nagent) sharing ratios.
      desired: (nstep,) desired average force, N.
      desired_rate: (nstep,) desired average rate, N/s.
      target_force_n: per-finger target y_t, N.
      agent_names: finger names, nagent of them.
      trial_index: (ntrial,) index of each trial in its batch.
      failed: (ntrial,) True where the trial stopped early (its samples after
        the failure are NaN).
      failures: a message per failed trial, keyed by trial index.
      extra: plant-specific arrays whose first axis is the trial.
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    shares: np.ndarray
    desired: np.ndarray
    desired_rate: np.ndarray
    target_force_n: float
    agent_names: tuple[str, ...]
    trial_index: np.ndarray
    failed: np.ndarray
    failures: dict[int, str] = dataclasses.field(default_factory=dict)
    extra: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        missing = set(AGENT_SIGNALS) - set(self.signals)
        if missing:
            raise ValueError(f"Trials.signals lacks {sorted(missing)}")
        shape = (len(self.trial_index), len(self.t), len(self.agent_names))
        for name in AGENT_SIGNALS:
            if self.signals[name].shape != shape:
                raise ValueError(
                    f"Trials.signals[{name!r}] has shape {self.signals[name].shape}, "
                    f"expected (ntrial, nstep, nagent) = {shape}"
                )

    @property
    def ntrial(self) -> int:
        """Number of trials."""
        return len(self.trial_index)

    @property
    def nstep(self) -> int:
        """Number of samples per trial."""
        return len(self.t)

    @property
    def nagent(self) -> int:
        """Number of agents (fingers)."""
        return len(self.agent_names)

    def __getattr__(self, name: str) -> np.ndarray:
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        extra = self.__dict__.get("extra", {})
        if name in extra:
            return extra[name]
        raise AttributeError(name)

    def select(self, rows: np.ndarray) -> Trials:
        """The trials at positions `rows` (an index array or boolean mask)."""
        rows = np.asarray(rows)
        kept = set(self.trial_index[rows].tolist())
        return dataclasses.replace(
            self,
            signals={k: v[rows] for k, v in self.signals.items()},
            shares=self.shares[rows],
            trial_index=self.trial_index[rows],
            failed=self.failed[rows],
            failures={k: v for k, v in self.failures.items() if k in kept},
            extra={k: v[rows] for k, v in self.extra.items()},
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array under its ``trials.npz`` name."""
        out = {"t": self.t, **self.signals}
        out.update(
            shares=self.shares,
            desired=self.desired,
            desired_rate=self.desired_rate,
            target_force_n=np.float64(self.target_force_n),
            agent_names=np.array(self.agent_names),
            trial_index=self.trial_index,
            failed=self.failed,
        )
        out.update(self.extra)
        return out

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write ``trials.npz`` atomically (uncompressed, for speed)."""
        with atomic_open(path, "wb") as handle:
            np.savez(handle, **self.arrays())


_META = ("t", "shares", "desired", "desired_rate", "target_force_n", "agent_names",
         "trial_index", "failed")


def load(path: str | os.PathLike[str]) -> Trials:
    """Read a ``trials.npz`` written by `Trials.save`.

    Raises:
      ValueError: if an array is missing (names the file and the array).
    """
    path = Path(path)
    with np.load(path, allow_pickle=False) as npz:
        names = set(npz.files)
        missing = (set(AGENT_SIGNALS) | set(_META)) - names
        if missing:
            raise ValueError(f"{path}: not a trials.npz, missing arrays {sorted(missing)}")
        data = {k: npz[k] for k in npz.files}
    return Trials(
        t=data["t"],
        signals={k: data[k] for k in AGENT_SIGNALS},
        shares=data["shares"],
        desired=data["desired"],
        desired_rate=data["desired_rate"],
        target_force_n=float(data["target_force_n"]),
        agent_names=tuple(str(n) for n in data["agent_names"]),
        trial_index=data["trial_index"],
        failed=data["failed"],
        extra={k: v for k, v in data.items() if k not in set(AGENT_SIGNALS) | set(_META)},
    )
