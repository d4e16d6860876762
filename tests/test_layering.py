"""The layering rules of architecture.md, checked on the source."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_FILES = sorted((ROOT / "ipms_mj").rglob("*.py"))


def _importing(pattern: str) -> set[str]:
    regex = re.compile(pattern, re.M)
    return {str(p.relative_to(ROOT)) for p in PACKAGE_FILES if regex.search(p.read_text())}


def test_controllers_import_neither_mujoco_nor_ipms_mj():
    code = ("import sys, controllers.law, controllers.graphs, controllers.consensus, "
            "controllers.estimation, controllers.task_level, controllers.checks, "
            "controllers.settings; "
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'ipms_mj')); "
            "print(bad); sys.exit(bool(bad))")
    result = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_config_holds_the_apparatus_params_without_mujoco():
    """config composes plants/params.py; plants/__init__ must stay light for that."""
    code = ("import sys, ipms_mj.config; "
            "bad = sorted(m for m in sys.modules if m.split('.')[0] == 'mujoco' "
            "or m in ('ipms_mj.plants.apparatus', 'ipms_mj.plants.mjcf')); "
            "print(bad); sys.exit(bool(bad))")
    result = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_only_record_imports_rerun():
    users = _importing(r"^\s*(import|from)\s+rerun")
    assert users and all(u.startswith("ipms_mj/record/") for u in users), users


def test_only_figures_imports_matplotlib():
    assert _importing(r"^\s*(import|from)\s+matplotlib") == {"ipms_mj/figures.py"}


def test_only_the_cli_prints():
    users = _importing(r"^\s*print\(")
    cli = ("ipms_mj/cli/", "ipms_mj/entry.py")  # entry.py: the console script's light start
    assert users and all(u.startswith(cli) for u in users), users


def test_only_the_plants_and_the_streams_reach_into_the_compiled_layer():
    users = _importing(r"^\s*(import|from)\s+ipms_mj\._native")
    outside = {u for u in users if not u.startswith(("ipms_mj/_native/", "ipms_mj/plants/"))}
    assert outside == {"ipms_mj/streams.py"}, outside

