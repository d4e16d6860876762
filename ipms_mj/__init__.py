"""ipms-mj: inter-personal motor synergy, simulated.

The public API (docs/api.md), imported lazily so that ``import ipms_mj`` stays
light (MuJoCo, numba and SciPy load only when a name that needs them is used):

- `Config`, `ConfigError`, `load_config` (a TOML file), `from_dict` (nested
  overrides), `parse_set` (``--set`` strings), `preset` (a named parameter set);
- `run` (simulate trials), `Plant` (``IDEAL`` or ``APPARATUS``), `Trials` (the
  result, with ``.save``);
- `summarize` (the analyses on plain arrays) and `summarize_trials` (a run's
  ``summary.json`` dict);
- `load_trials` (a run's trials back: ``trials.npz``, ``trials.zarr`` or the run
  directory) and `open_store` (a ``trials.zarr``, to stream its chunks);
- `predict` (the expected summary numbers of an ideal batch, exact moments).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Config": ("ipms_mj.config", "Config"),
    "ConfigError": ("ipms_mj.config", "ConfigError"),
    "load_config": ("ipms_mj.config", "load"),
    "from_dict": ("ipms_mj.config", "from_dict"),
    "parse_set": ("ipms_mj.config", "parse_set"),
    "preset": ("ipms_mj.config.presets", "preset"),
    "run": ("ipms_mj.runner", "run"),
    "Plant": ("ipms_mj.runner", "Plant"),
    "Trials": ("ipms_mj.trials", "Trials"),
    "summarize": ("ipms_mj.analysis", "summarize"),
    "summarize_trials": ("ipms_mj.analysis.batch", "summarize_trials"),
    "load_trials": ("ipms_mj.store", "load_trials"),
    "open_store": ("ipms_mj.store", "open_store"),
    "predict": ("ipms_mj.theory", "predict"),
}

__all__ = ["Config", "ConfigError", "Plant", "Trials", "__version__", "from_dict", "load_config",
           "load_trials", "open_store", "parse_set", "predict", "preset", "run", "summarize",
           "summarize_trials"]


def __getattr__(name: str) -> Any:
    """Import a public name on first use (PEP 562)."""
    if name == "__version__":
        from ipms_mj.store.provenance import package_version  # noqa: PLC0415 (lazy by design)

        return package_version()
    if name not in _EXPORTS:
        raise AttributeError(f"module 'ipms_mj' has no attribute {name!r}")
    module, attr = _EXPORTS[name]
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names and the lazy public ones."""
    return sorted([*globals(), *_EXPORTS, "__version__"])
