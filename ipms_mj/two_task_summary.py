"""Which batches' summaries carry the seesaw's two tasks (`analysis.two_task`), from a config.

``ucm_force_moment`` and ``between_persons`` are added to a batch's summary
when the moment is a task of the run: the beam is free (``apparatus.condition
= "moving"``) or the law holds the moment (``task.jacobian =
"force_moment"``); ``between_persons`` also when the caller asks for it
(`compare`, `reproduce`: both conditions side by side). The lever arms are
``apparatus.pad_positions_m`` on both plants (the ideal plant has no beam;
its moment is the same linear function of the forces). Runs whose agents are
not the apparatus's four get neither key.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from controllers import task_space
from ipms_mj.analysis.accumulate import Totals
from ipms_mj.analysis.two_task import two_task_keys
from ipms_mj.apparatus_params import Condition
from ipms_mj.config import Config


def moment_is_a_task(config: Config) -> bool:
    """Whether the run's moment about the fulcrum is a task: MOVING, or the force_moment law."""
    return (config.apparatus.condition is Condition.MOVING
            or config.task.jacobian == task_space.FORCE_MOMENT)


def two_task_extra(config: Config, agent_names: Sequence[str], *,
                   between_persons: bool = False) -> Callable[[Totals], dict] | None:
    """The `summarize_chunks` ``extra`` of a batch of `config` (None: no extra keys).

    Args:
      config: the batch's configuration.
      agent_names: (N,) its finger names.
      between_persons: add ``between_persons`` even if the moment is not a task.
    """
    arms = tuple(config.apparatus.pad_positions_m)
    moving = moment_is_a_task(config)
    if len(agent_names) != len(arms) or not (moving or between_persons):
        return None
    return lambda tot: two_task_keys(tot, arms, agent_names, force_moment=moving,
                                        persons_block=True)
