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


def _loaded_after(imports: str, bad: str) -> str:
    """Modules matching the expression `bad` (of m) loaded by a fresh ``import <imports>``."""
    code = (f"import sys, {imports}; "
            f"print(sorted(m for m in sys.modules if {bad}))")
    result = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                            text=True)
    return result.stdout.strip()


def test_controllers_import_neither_mujoco_nor_ipms_mj():
    loaded = _loaded_after("controllers.law, controllers.graphs, controllers.consensus, "
                           "controllers.estimation, controllers.task_level, controllers.checks, "
                           "controllers.settings, controllers.shares, controllers.task_space, "
                           "controllers.feasible, controllers.beam, controllers.beam_observer, "
                           "controllers.protocol, controllers.laws, controllers.law_consensus, "
                           "controllers.law_independent, controllers.ideal_loop, "
                           "controllers.law_central, controllers.linear",
                           "m.split('.')[0] in ('mujoco', 'ipms_mj')")
    assert loaded == "[]", loaded


def test_the_config_holds_the_apparatus_params_without_mujoco():
    """config composes plants/params.py; plants/__init__ must stay light for that."""
    loaded = _loaded_after("ipms_mj.config", "m.split('.')[0] == 'mujoco' or m in "
                           "('ipms_mj.plants.apparatus', 'ipms_mj.plants.mjcf')")
    assert loaded == "[]", loaded


def test_only_record_imports_rerun():
    users = _importing(r"^\s*(import|from)\s+rerun")
    assert users and all(u.startswith("ipms_mj/record/") for u in users), users


def test_only_figures_imports_matplotlib():
    assert _importing(r"^\s*(import|from)\s+matplotlib") == {"ipms_mj/figures/__init__.py"}


def test_only_the_cli_prints():
    users = _importing(r"^\s*print\(")
    cli = ("ipms_mj/cli/", "ipms_mj/entry.py")  # entry.py: the console script's light start
    assert users and all(u.startswith(cli) for u in users), users


def test_only_the_plants_reach_into_the_compiled_layer():
    users = _importing(r"^\s*(import|from)\s+ipms_mj\._native")
    outside = {u for u in users if not u.startswith(("ipms_mj/_native/", "ipms_mj/plants/"))}
    assert users and not outside, outside



FLOORS = {
    "controllers": 1, "ipms_mj._native": 1, "ipms_mj.trials": 1, "ipms_mj.atomic": 1,
    "ipms_mj.config": 2, "ipms_mj.analysis": 2, "ipms_mj.figures": 2,
    "ipms_mj.plants": 3, "ipms_mj.theory": 3,
    "ipms_mj.runner": 4, "ipms_mj.store": 4, "ipms_mj.record": 4,
    "ipms_mj.compare": 5, "ipms_mj.fit": 5,
    "ipms_mj.cli": 6, "ipms_mj.entry": 6,
}
"""The floors of README's layout: a module imports only its own floor or lower ones."""

SETTINGS = {"ipms_mj.plants.params"}
"""Sections the config (floor 2) composes from packages above it: leaves on floor 1."""

_IMPORT = re.compile(r"^\s*(?:from\s+((?:ipms_mj|controllers)[\w.]*)\s+import\s+([\w, ()]+)"
                     r"|import\s+((?:ipms_mj|controllers)[\w.]*))", re.M)


def _floor(module: str) -> int | None:
    if module in SETTINGS:
        return 1
    homes = [k for k in FLOORS if module == k or module.startswith(k + ".")]
    return FLOORS[max(homes, key=len)] if homes else None


def _imports(path: Path) -> set[str]:
    """Project modules `path` imports anywhere in its text (lazy imports included)."""
    out = set()
    for m in _IMPORT.finditer(path.read_text()):
        target = m.group(1) or m.group(3)
        if target != "ipms_mj":
            out.add(target)
            continue
        names = m.group(2).replace("(", "").replace(")", "").split(",")
        out |= {f"ipms_mj.{n.split(' as ')[0].strip()}" for n in names if n.strip()}
    return out


def test_imports_run_down_the_floors_only():
    files = [*PACKAGE_FILES, *sorted((ROOT / "controllers").glob("*.py"))]
    upward = []
    for path in files:
        module = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        if module == "ipms_mj":  # the front door names the public API of every floor
            continue
        own = _floor(module)
        assert own is not None, f"{module} is on no floor: add its package to FLOORS"
        upward += [f"{module} -> {t}" for t in _imports(path) if (_floor(t) or 0) > own]
    assert not upward, upward
