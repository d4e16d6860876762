"""The law protocol: what a law declares, and how the plants' compiled loops run it.

A law is one module that defines a `Law`: its settings (a frozen,
self-checking dataclass, `controllers.checks` style), its named output
signals with their widths, the size of its per-trial state, a ``build`` that
turns a configuration's `LawParams` (and what the plant offers it, `Offer`)
into the flat arrays its step reads, and one step, with this signature:

    step(k, measured, beam, const, state, u, out)

- k: the control step (int);
- measured: (N,) this trial's measured finger forces at step k, N;
- beam: (2,) the measured beam angle (rad) and rate (rad/s) at step k
  (zeros where the plant measures no beam: `Offer.beam`);
- const: (m,) float64, the law's read-only numbers (`Built.const`);
- state: (nstate,) float64, this trial's state, in and out (all N fingers'
  at once, so a law with one joint state across fingers fits);
- u: (N,) out: the fingers' commands held over [t_k, t_k+1), N/s^2;
- out: (sum of the signals' widths,) out: the declared signals at step k, in
  their order.

The step is a ``numba.njit`` function (compiled into both plants' loops), or
plain Python (a prototype: the loops call it through numba's object mode,
slowly). A trial's step sees that trial only, so results never depend on the
chunking. `specialise` gives a plant loop compiled around a law; the loops
themselves are the plants' (`controllers.ideal_loop`, the apparatus's
callback).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import inspect
import os
import sys
import tempfile
import zlib
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from controllers.law import LawParams

LAW_LINE = "from controllers.law_consensus import step as law_step  # the law (protocol.specialise)"
"""The line of a plant loop's module that names its law; `specialise` replaces it."""

CACHE_LINE = "CACHE = True  # numba's disk cache (protocol.specialise: off for a Python step)"
"""The line of a plant loop's module that turns numba's disk cache on."""


@dataclasses.dataclass(frozen=True)
class Signal:
    """A named output of a law (or plant), recorded at every control step.

    Attributes:
      name: the array's name in a run (``estimate``).
      width: values per step: "N" one per finger, or a fixed count (1: a
        (ntrial, nstep) array).
      doc: what it is, with its unit.
    """

    name: str
    width: str | int
    doc: str

    def size(self, nagent: int) -> int:
        """Values per step for `nagent` fingers."""
        return nagent if self.width == "N" else int(self.width)


@dataclasses.dataclass(frozen=True)
class Offer:
    """What a plant offers a law at build time.

    Attributes:
      beam: whether the plant measures the beam (angle and rate) for the law.
      observer: (21 + N,) the packed beam observer built on the plant's
        model (`controllers.beam_observer.Observer.packed`), or None.
    """

    beam: bool = False
    observer: np.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class Built:
    """A law built for a configuration and a plant.

    Attributes:
      const: (m,) float64, C-contiguous: the step's ``const``.
      nstate: per-trial state size.
      initial: (shares (ntrial, N)) -> (ntrial, nstate) float64: each trial's state at t = 0.
      signals: the signals its step writes into ``out``, in order.
    """

    const: np.ndarray
    nstate: int
    initial: Callable[[np.ndarray], np.ndarray]
    signals: tuple[Signal, ...]


@dataclasses.dataclass(frozen=True)
class Law:
    """A law, as its module declares it (`controllers.laws` registers it).

    Attributes:
      name: its ``law.kind``.
      settings: its settings type (frozen, self-checking; defaults valid).
      signals: every signal its step may write (those of `Built` are among them).
      build: (params, settings, offer) -> `Built`.
      step: the step (module docstring), compiled or plain Python.
      doc: one line: what the law is.
      linear: (params, settings) -> `controllers.linear.Linear`, the law's
        closed-loop matrices for predict; None: not linear (predict refuses it).
    """

    name: str
    settings: type
    signals: tuple[Signal, ...]
    build: Callable[[LawParams, Any, Offer], Built]
    step: Callable[..., None]
    doc: str
    linear: Callable[[LawParams, Any], Any] | None = None


def compiled(step: Callable[..., None]) -> bool:
    """Whether `step` is a numba dispatcher (else: plain Python, run through object mode)."""
    return hasattr(step, "py_func")


def _folder() -> Path:
    """Where the plant loops compiled around other laws are written (and numba caches them)."""
    folder = Path(os.environ.get("IPMS_MJ_LAW_DIR")
                  or Path(tempfile.gettempdir()) / f"ipms_mj_laws_{os.getuid()}")
    folder.mkdir(parents=True, exist_ok=True)
    return folder


_OWN_CRC = zlib.crc32(Path(__file__).read_bytes())
"""This module's source in every specialised file's name (it writes them)."""

_SPECIALISED: dict[tuple[str, int], ModuleType] = {}


def specialise(loop: ModuleType, law: Law) -> ModuleType:
    """The plant loop module `loop` with `law`'s step as its ``law_step``.

    `loop` names the paper's law on its `LAW_LINE`; for any other law its
    source is written, with that line naming the law's step, to a file whose
    name holds a CRC of both sources (an edit makes a new file, so numba's
    disk cache never serves code of an old source), and imported from there.
    A plain Python step is wrapped in an object-mode call, uncached.
    """
    if getattr(law.step, "__module__", None) == "controllers.law_consensus" and compiled(law.step):
        return loop
    module = inspect.getmodule(law.step.py_func if compiled(law.step) else law.step)
    source = inspect.getsource(loop)
    law_source = inspect.getsource(module)
    if LAW_LINE not in source or CACHE_LINE not in source:
        raise ValueError(f"{loop.__name__} lacks the law or cache line of controllers.protocol")
    name = law.step.__name__
    if compiled(law.step):
        lines = f"from {module.__name__} import {name} as law_step"
        cache = CACHE_LINE
    else:
        lines = (f"from {module.__name__} import {name} as _python_step\n\n\n"
                 "@numba.njit\n"
                 "def law_step(k, measured, beam, const, state, u, out):  # noqa: PLR0917\n"
                 "    with numba.objmode():\n"
                 "        _python_step(k, measured, beam, const, state, u, out)")
        cache = "CACHE = False"
    text = source.replace(LAW_LINE, lines).replace(CACHE_LINE, cache)
    crc = zlib.crc32(law_source.encode(), zlib.crc32(text.encode(), _OWN_CRC))
    key = (loop.__name__, crc)
    if key not in _SPECIALISED:
        path = _folder() / f"{loop.__name__.rsplit('.', 1)[-1]}_{law.name}_{crc:08x}.py"
        if not path.exists():
            partial = path.with_suffix(f".{os.getpid()}.tmp")
            partial.write_text(text, encoding="utf-8")
            partial.replace(path)  # atomic: another process may write the same file
        spec = importlib.util.spec_from_file_location(f"_ipms_law_{path.stem}", path)
        specialised = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = specialised  # numba's object mode looks its globals up there
        spec.loader.exec_module(specialised)
        _SPECIALISED[key] = specialised
    return _SPECIALISED[key]
