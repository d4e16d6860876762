"""The wheel built from this checkout carries models/ and data/, and builds the apparatus."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "setup.py", "README.md", "ipms_mj", "controllers", "models")
"""What a wheel is built from (copied: an in-tree build would leave build/ in the checkout)."""

BUILD_APPARATUS = """
import json
import ipms_mj
from ipms_mj.compare.published import published
from ipms_mj.plants import mjcf
from ipms_mj.plants.params import ApparatusParams

model = mjcf.build_model(ApparatusParams())
print(json.dumps({"package": ipms_mj.__file__, "models": str(mjcf.MODELS_DIR), "nu": model.nu,
                  "published": sorted(published())}))
"""


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel of a copy of this checkout (pip, offline: no index, no build isolation)."""
    src = tmp_path_factory.mktemp("src")
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(ROOT / name, src / name)
    dist = tmp_path_factory.mktemp("dist")
    result = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-index",
                             "--no-build-isolation", "--quiet", "--wheel-dir", str(dist),
                             str(src)], check=False, capture_output=True, text=True, cwd=src)
    assert result.returncode == 0, result.stderr
    (built,) = dist.glob("ipms_mj-*.whl")
    return built


def test_the_wheel_holds_every_module_the_mjcf_files_and_data(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {f"ipms_mj/models/{p.name}" for p in (ROOT / "models").glob("*.xml")}
    expected |= {str(p.relative_to(ROOT)) for p in (ROOT / "ipms_mj" / "data").glob("*.toml")}
    expected |= {str(p.relative_to(ROOT)) for package in ("ipms_mj", "controllers")
                 for p in (ROOT / package).rglob("*.py")}
    assert {"ipms_mj/models/scene.xml", "ipms_mj/models/seesaw.xml",
            "ipms_mj/data/published.toml"} <= expected
    assert expected - names == set()


def test_the_unpacked_wheel_builds_the_apparatus_from_another_directory(wheel, tmp_path):
    unpacked, elsewhere = tmp_path / "site", tmp_path / "elsewhere"
    zipfile.ZipFile(wheel).extractall(unpacked)
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(unpacked)}
    result = subprocess.run([sys.executable, "-c", BUILD_APPARATUS], check=False,
                            capture_output=True, text=True, cwd=elsewhere, env=env)
    assert result.returncode == 0, result.stderr
    found = json.loads(result.stdout)
    assert Path(found["package"]).is_relative_to(unpacked)  # not this checkout's ipms_mj
    assert Path(found["models"]) == unpacked / "ipms_mj" / "models"
    assert found["nu"] == 4  # the four fingers' actuators
    assert "table1" in found["published"]  # data/published.toml, read as package data
