"""Provenance of a run: code and dependency versions, the source checkout's commit, a run id."""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import platform
import subprocess
import uuid
from pathlib import Path

SOURCE_ROOT = Path(__file__).resolve().parents[2]
"""The directory holding the package ``ipms_mj`` (this file is ipms_mj/store/provenance.py):
a git checkout's root when installed with ``pip -e``."""


def versions() -> dict[str, str]:
    """Python and package versions ("missing" where not installed)."""
    out = {"python": platform.python_version()}
    for dist in ("ipms-mj", "numpy", "scipy", "filterpy", "numba", "mujoco", "rerun-sdk",
                 "rerun-loader-mjcf", "matplotlib"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "missing"
    return out


def package_version() -> str:
    """The installed version of ipms-mj ("unknown" when it is not installed)."""
    try:
        return importlib.metadata.version("ipms-mj")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(SOURCE_ROOT), *args], capture_output=True,
                              text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def git_state() -> dict[str, str | bool | None]:
    """The source checkout's ``commit`` (``git rev-parse HEAD``) and whether it is ``dirty``.

    Both are None when the package is not installed from a git checkout (no
    ``.git`` at `SOURCE_ROOT`) or git is missing. Dirty means tracked files
    differ from the commit (untracked files are not counted).
    """
    if not (SOURCE_ROOT / ".git").exists():
        return {"commit": None, "dirty": None}
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    return {"commit": commit, "dirty": None if status is None else bool(status)}


def version_string() -> str:
    """What --version prints: ``ipms-mj VERSION``, from a checkout ``(git COMMIT[, dirty])``."""
    git = git_state()
    text = f"ipms-mj {package_version()}"
    if git["commit"]:
        text += f" (git {git['commit']}{', dirty' if git['dirty'] else ''})"
    return text


def new_run_id() -> str:
    """A fresh run id: a random UUID (every file of a run carries it)."""
    return str(uuid.uuid4())


def file_sha256(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of the file at `path`."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
