"""The seesaw as two task variables: force and moment UCMs, and the covariance between persons.

On a seesaw with signed lever arms l (N,), m, the team controls two task
variables of the finger forces F: the total force 1^T F (N) and the moment
about the fulcrum l^T F (N m). Person A presses on the side with l_i < 0,
person B on the side with l_i > 0. From the steady window's finger-force
covariances C (N^2) of `accumulate.Totals`, in each deviation mode
(docs/analysis.md section 4):

- between persons: var_A = a^T C a, var_B = b^T C b, cov_AB = a^T C b
  (a, b the 0/1 indicators of each person's fingers) and their correlation;
  cov_AB < 0 means var(F_A + F_B) < var_A + var_B (the total stabilised),
  cov_AB > 0 the reverse (for equal arms, var(l^T F) < a^2 (var_A + var_B):
  the moment stabilised);
- the UCM (`ucm.ucm_from_covariance`) of three Jacobians: "force" 1_N^T,
  "moment" l^T, "force_moment" [1_N^T; l^T] (2-D ORT, N - 2 UCM).

Everything is a function of covariances the summary already sums chunk by
chunk, so it streams with the rest of `summarize_chunks` at no extra pass.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ipms_mj.analysis.accumulate import Totals
from ipms_mj.analysis.errors import AnalysisError
from ipms_mj.analysis.summary import _ucm_dict
from ipms_mj.analysis.ucm import Subspaces, subspaces, ucm_from_covariance

MODES = ("across_trials", "pooled", "trial_means")
"""Deviation modes, as the keys of the summary's ``ucm``."""

TASKS = ("force", "moment", "force_moment")
"""The task Jacobians of `task_jacobians`, by name."""


def task_jacobians(lever_arms_m: Sequence[float]) -> dict[str, np.ndarray]:
    """`TASKS` name -> its (k, N) Jacobian: 1^T (N/N), l^T (N m/N), [1^T; l^T]."""
    arms = np.asarray(lever_arms_m, dtype=np.float64)
    force, moment = np.ones((1, arms.size)), arms[np.newaxis, :]
    return {"force": force, "moment": moment, "force_moment": np.vstack([force, moment])}


def persons(lever_arms_m: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """(a, b): (N,) 0/1 indicators of person A's fingers (l_i < 0) and person B's (l_i > 0).

    Raises:
      AnalysisError: if a side has no finger or a finger sits on the fulcrum.
    """
    arms = np.asarray(lever_arms_m, dtype=np.float64)
    a, b = (arms < 0).astype(np.float64), (arms > 0).astype(np.float64)
    if not a.any() or not b.any() or np.any(arms == 0):
        raise AnalysisError("lever_arms_m must put each finger on one side of the fulcrum "
                            f"(l < 0: person A, l > 0: person B), got {arms.tolist()}")
    return a, b


def between_persons(cov: np.ndarray, a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """The persons' force (co)variances from a finger-force covariance (N, N), N^2.

    Returns:
      ``cov_ab_n2``, ``var_a_n2``, ``var_b_n2`` (N^2) and ``corr_ab`` (None
      when a person's force has no variance).
    """
    var_a, var_b, cov_ab = float(a @ cov @ a), float(b @ cov @ b), float(a @ cov @ b)
    corr = cov_ab / np.sqrt(var_a * var_b) if var_a > 0 and var_b > 0 else None
    return {"cov_ab_n2": cov_ab, "var_a_n2": var_a, "var_b_n2": var_b,
            "corr_ab": None if corr is None else float(corr)}


def _covariances(tot: Totals) -> dict[str, np.ndarray | None]:
    """`MODES` name -> the steady window's (N, N) covariance, N^2 (None with one trial)."""
    return {"across_trials": tot.across, "pooled": tot.pooled, "trial_means": tot.trial_means}


def ucm_of(tot: Totals, sub: Subspaces) -> dict[str, dict]:
    """The summary's ``ucm`` dict (three modes, `ucm` keys) for another Jacobian's subspaces.

    The across-trials V_UCM and V_ORT are traces of the window-averaged
    across-trials covariance, equal to the mean over samples of the
    per-sample ones that ``ucm.across_trials`` averages.
    """
    return {mode: _ucm_dict(None if cov is None else ucm_from_covariance(cov, sub))
            for mode, cov in _covariances(tot).items()}


def two_task_keys(tot: Totals, lever_arms_m: Sequence[float], agent_names: Sequence[str],
                     *, force_moment: bool, persons_block: bool) -> dict:
    """Extra summary keys of a seesaw's two tasks, from a summary's totals.

    Args:
      tot: the steady-window totals of `summarize_chunks`.
      lever_arms_m: (N,) signed lever arms of the fingers, m.
      agent_names: (N,) finger names.
      force_moment: add ``ucm_force_moment`` (the `ucm` schema, J = [1^T; l^T]).
      persons_block: add ``between_persons``: ``persons`` {a, b: finger names},
        ``lever_arms_m``, per mode {cov_ab_n2, var_a_n2, var_b_n2, corr_ab},
        ``dv`` {force, moment, force_moment: {mode: dV}} and ``dv_bounds``
        {task: [lower, upper]}.

    Returns:
      The keys asked for (JSON-ready; None where a mode needs 2 trials).

    Raises:
      AnalysisError: for lever arms of the wrong length or that leave a side empty.
    """
    nagent = tot.means.shape[1]
    if len(lever_arms_m) != nagent:
        raise AnalysisError(f"lever_arms_m must have {nagent} entries (one per finger), "
                            f"got {len(lever_arms_m)}")
    subs = {name: subspaces(nagent, jac) for name, jac in task_jacobians(lever_arms_m).items()}
    out: dict = {}
    if force_moment:
        out["ucm_force_moment"] = ucm_of(tot, subs["force_moment"])
    if persons_block:
        a, b = persons(lever_arms_m)
        names = list(agent_names)
        block: dict = {"persons": {"a": [n for n, x in zip(names, a, strict=True) if x],
                                   "b": [n for n, x in zip(names, b, strict=True) if x]},
                       "lever_arms_m": [float(x) for x in lever_arms_m]}
        for mode, cov in _covariances(tot).items():
            block[mode] = None if cov is None else between_persons(cov, a, b)
        block["dv"] = {name: {mode: ucm["dv"] for mode, ucm in ucm_of(tot, sub).items()}
                       for name, sub in subs.items()}
        block["dv_bounds"] = {name: list(sub.dv_bounds) for name, sub in subs.items()}
        out["between_persons"] = block
    return out


def two_task_extra(lever_arms_m: Sequence[float], agent_names: Sequence[str], *,
                   moment_is_a_task: bool,
                   between_persons: bool = False) -> Callable[[Totals], dict] | None:
    """The `summarize_chunks` ``extra`` of a batch (None: no extra keys).

    ``ucm_force_moment`` and ``between_persons`` are added when the moment is a
    task of the run (`Config.moment_is_a_task`: the beam is free, or the law
    holds the moment); ``between_persons`` also when the caller asks for it
    (`compare`, `reproduce`: both conditions side by side). The lever arms are
    the apparatus's pad positions on both plants (the ideal plant has no beam;
    its moment is the same linear function of the forces). Runs whose agents
    are not the apparatus's four get neither key.

    Args:
      lever_arms_m: (N,) the pads' signed lever arms, m.
      agent_names: (N,) the finger names.
      moment_is_a_task: whether the run's moment about the fulcrum is a task.
      between_persons: add ``between_persons`` even if the moment is not a task.
    """
    arms = tuple(lever_arms_m)
    if len(agent_names) != len(arms) or not (moment_is_a_task or between_persons):
        return None
    return lambda tot: two_task_keys(tot, arms, agent_names, force_moment=moment_is_a_task,
                                     persons_block=True)
