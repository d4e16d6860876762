"""ipms-mj: inter-personal motor synergy simulator.

The front door: `load_trials` reads a run's trials (``trials.npz``,
``trials.zarr`` or the run directory); `open_store` opens a ``trials.zarr``
to stream its chunks. Both are imported on first use (the store imports Zarr
and the plants).
"""

from __future__ import annotations

from typing import Any

__all__ = ["load_trials", "open_store"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from ipms_mj import store  # noqa: PLC0415 (lazy: `import ipms_mj.x` stays light)

        return getattr(store, name)
    raise AttributeError(f"module 'ipms_mj' has no attribute {name!r}")
