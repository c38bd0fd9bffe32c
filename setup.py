"""Build hook: the package list, with the model files shipped inside the wheel.

Everything else is in pyproject.toml. ``models/`` (robots, objects, scenes and its package.xml)
is installed as the data-only package ``ipd_drake_models``, so ``package://ipd_drake_models/...``
URLs resolve from a regular (non-editable) install too (see ipd_drake/resources.py). A setup.py
is needed only because pyproject.toml cannot combine ``packages.find`` with a package mapped
from a folder of another name.
"""

from setuptools import find_packages, setup

setup(packages=[*find_packages(include=["ipd_drake", "ipd_drake.*"]), "ipd_drake_models"],
      package_dir={"ipd_drake_models": "models"})
