"""What a run stores: the per-trial arrays of a plant, their dims, the signals chosen.

Every array of a run's `Trials` whose first axis is the trial is one store
array. Its per-trial shape is what the plant and its law declare
(`runner.signal_shapes`): nothing is simulated to learn it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ipms_mj.config import Config
from ipms_mj.runner import Plant, signal_shapes

DTYPES = ("float64", "float32")
"""Allowed dtypes of the stored signals (``--dtype``)."""

PER_TRIAL_META = ("shares", "trial_index", "failed")
"""Per-trial arrays stored whatever the signals chosen (always in their own dtype)."""

OWN_AXIS = {"qpos": "qpos_component", "task": "task_variable"}
"""Signals whose third axis is not the fingers but their own, and its dimension name
(``qpos``: the joint positions, ``task``: the task variables; not the signal's name, which
xarray would read as a coordinate)."""


@dataclasses.dataclass(frozen=True)
class SignalSpec:
    """One per-trial time series of a plant.

    Attributes:
      name: its `Trials` name (``force``, ``qpos``, ...).
      dims: axis names, ``("trial", "time", ...)``.
      tail: the shape after the time axis: () or (nagent,) or (nq,).
    """

    name: str
    dims: tuple[str, ...]
    tail: tuple[int, ...]

    def values_per_step(self) -> int:
        """Numbers stored per trial and time sample."""
        return int(np.prod(self.tail, dtype=np.int64))


def plant_signals(config: Config, plant: Plant) -> dict[str, SignalSpec]:
    """Every per-trial time series `plant` returns for `config`, by name (as declared)."""
    specs = {}
    for name, tail in signal_shapes(config, plant).items():
        if not tail:
            third = ()
        elif name in OWN_AXIS or tail != (config.nagent,):  # a law's signal of its own width
            third = (OWN_AXIS.get(name, f"{name}_component"),)
        else:
            third = ("finger",)
        specs[name] = SignalSpec(name=name, dims=("trial", "time", *third), tail=tail)
    return specs


def choose_signals(available: dict[str, SignalSpec], text: str | None) -> tuple[str, ...]:
    """The signals named in ``--signals a,b,...`` (None: all), in the plant's order.

    Raises:
      ValueError: naming an unknown signal and the allowed ones, or if ``force``
        (which summary.json analyses) is left out.
    """
    if text is None:
        return tuple(available)
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in available]
    if unknown or not names:
        raise ValueError(f"--signals: must be a comma-separated subset of "
                         f"{','.join(available)}, got {text!r}")
    if "force" not in names:
        raise ValueError(f"--signals: must include force (summary.json analyses it), got {text!r}")
    return tuple(n for n in available if n in names)
