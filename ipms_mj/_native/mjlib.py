"""The MuJoCo library under the bindings: its C functions, its timer, and its control callback.

MuJoCo's control callback (``mjcb_control``) and timer (``mjcb_time``) are
process-wide C globals; `installed` sets the one and clears the other for the
duration of a batch, one batch at a time per process.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import glob
import os
import threading
from collections.abc import Iterator

import mujoco


@functools.cache
def library() -> ctypes.CDLL:
    """The MuJoCo library the bindings use (the mj_* functions compiled code calls)."""
    found = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    if not found:
        raise RuntimeError(f"libmujoco not found beside {mujoco.__file__}")
    return ctypes.CDLL(found[0])


def function_address(name: str) -> int:
    """Address of the library's C function `name`."""
    return ctypes.cast(getattr(library(), name), ctypes.c_void_p).value


@contextlib.contextmanager
def timers_off() -> Iterator[None]:
    """MuJoCo's profiling timers off meanwhile (the C global mjcb_time NULL); restored after.

    The Python bindings install a timer (two clock_gettime calls at each of
    MuJoCo's ~15 timer points per step) when they make their first MjData.
    Nothing here reads ``data.timer``, and the timer made this model's open
    loop 1.19 times slower (scripts/bench.py: apparatus_timers_slowdown).
    """
    timer = ctypes.c_void_p.in_dll(library(), "mjcb_time")
    previous = timer.value
    timer.value = None
    try:
        yield
    finally:
        timer.value = previous


_installed = threading.Lock()


@contextlib.contextmanager
def installed(control: ctypes._CFuncPtr) -> Iterator[None]:
    """`control` as MuJoCo's (process-wide) mjcb_control, with `timers_off`; restored after.

    One batch at a time per process: a second one waits here.

    Args:
      control: a C function void(const mjModel*, mjData*), kept alive meanwhile.
    """
    with _installed, timers_off():
        previous = mujoco.get_mjcb_control()
        mujoco.set_mjcb_control(control)
        try:
            yield
        finally:
            mujoco.set_mjcb_control(previous)
