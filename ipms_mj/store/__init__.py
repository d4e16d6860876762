"""A run's trials on disk: ``trials.zarr`` (chunked, compressed, resumable) or ``trials.npz``.

Modules, one job each:

- `layout`: what a plant returns per trial (`plant_signals`), ``--signals``, ``--dtype``.
- `zarrstore`: `TrialStore`, the Zarr v3 store: create, write a chunk and mark
  it done, check a resume, stream chunks, read back, consolidate.
- `cf`: the CF attributes (``units``, ``long_name``) of its arrays.
- `budget`: the memory and disk a run needs, checked before it starts.
- `reader`: `load_trials` (either format), `load_forces` (for ``analyze``).
"""

from ipms_mj.store.budget import Needs, check_fits, estimate, in_memory_needs
from ipms_mj.store.layout import DTYPES, SignalSpec, choose_signals, plant_signals
from ipms_mj.store.reader import NPZ_NAME, ZARR_NAME, load_forces, load_trials, open_store
from ipms_mj.store.zarrstore import StoreMismatch, TrialStore, run_attrs

__all__ = ["DTYPES", "NPZ_NAME", "ZARR_NAME", "Needs", "SignalSpec", "StoreMismatch",
           "TrialStore", "check_fits", "choose_signals", "estimate", "in_memory_needs",
           "load_forces", "load_trials", "open_store", "plant_signals", "run_attrs"]
