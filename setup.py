"""The one packaging fact pyproject.toml cannot declare: models/ ships as ipms_mj/models.

The repository keeps its MJCF files in the top-level models/ (models/README.md
documents them); a wheel carries them as package data of ``ipms_mj.models``,
where `ipms_mj.plants.mjcf` finds them (a checkout, editable install
included, reads models/ itself). Everything else is in pyproject.toml.
"""

from setuptools import find_namespace_packages, setup

setup(packages=[*find_namespace_packages(include=["ipms_mj*", "controllers*"]), "ipms_mj.models"],
      package_dir={"ipms_mj.models": "models"})
