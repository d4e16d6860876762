"""numba's cache, refreshed when the compiled code a cached function inlines changes."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from ipms_mj._native import callback

_DEPENDENCY = """
import numba

@numba.njit(cache=True, inline="always")
def value():
    return {value}
"""

_USER = """
import functools
import numba
import dependency
from ipms_mj._native import jitcache

_BUILD = (jitcache.fingerprint(dependency),)

@numba.njit(cache=True)
def _built_with():
    return _BUILD

@numba.njit(cache=True)
def user():
    return dependency.value()

stale = jitcache.refresh(_built_with, _BUILD, user)
print(stale, user())
"""


def test_an_edited_dependency_is_recompiled(tmp_path):
    (tmp_path / "user.py").write_text(textwrap.dedent(_USER))

    def run(value):
        (tmp_path / "dependency.py").write_text(_DEPENDENCY.format(value=value))
        out = subprocess.run([sys.executable, "-c", "import user"], cwd=tmp_path, check=True,
                             capture_output=True, text=True,
                             env={"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PATH": ""})
        return out.stdout.split()

    assert run(1) == ["False", "1"]  # compiled afresh
    assert run(1) == ["False", "1"]  # both from the cache
    assert run(22) == ["True", "22"]  # numba alone would load the cached 1
    assert run(22) == ["False", "22"]  # the cache was replaced


def test_the_callback_is_rebuilt_when_its_build_changes(monkeypatch):
    real = callback._BUILD
    monkeypatch.setattr(callback, "_BUILD", (*real[:-1], real[-1] ^ 1))
    callback.control_function.cache_clear()
    try:
        callback.control_function()
        assert callback._built_with() == callback._BUILD  # recompiled for the new build
    finally:
        monkeypatch.undo()
        callback.control_function.cache_clear()
        callback.control_function()  # and back, replacing the cache again
    assert callback._built_with() == real
