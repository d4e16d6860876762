"""numba's on-disk cache for compiled functions that compile in other modules' code.

numba keys a cached function by its own source file (time stamp and size), so
a function that inlines or calls compiled functions of other modules keeps
their old code from the cache after only those modules change (checked with
numba 0.68: an edited dependency returned its old value). Each such function
here has a companion in its own file, cached with it, that returns the
fingerprint of its dependencies as they were when it was compiled;
`refresh` recompiles both when that differs from their current sources.
"""

from __future__ import annotations

import zlib
from pathlib import Path
from types import ModuleType
from typing import Any


def fingerprint(*modules: ModuleType) -> int:
    """CRC-32 of the modules' source files."""
    crc = 0
    for module in modules:
        crc = zlib.crc32(Path(module.__file__).read_bytes(), crc)
    return crc


def refresh(built_with: Any, current: tuple[int, ...], *dispatchers: Any) -> bool:
    """Recompile `built_with` and `dispatchers`, replacing their cache, if built for other code.

    Args:
      built_with: a cached ``numba.njit`` function of no arguments returning
        the tuple `current` was when it was compiled.
      current: the tuple now (fingerprints of the dependencies, or anything
        else the compiled code bakes in).
      dispatchers: the cached ``numba.njit`` functions that depend on it; one
        not compiled yet in this process compiles afresh on its first call.

    Returns:
      Whether they were stale.
    """
    if tuple(built_with()) == tuple(current):
        return False
    for dispatcher in (built_with, *dispatchers):
        dispatcher.recompile()  # flushes its cache index, then compiles and saves
    return True
