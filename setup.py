"""Packaging hook: the wheel carries the Modelica and C sources it builds its FMUs from.

The metadata lives in pyproject.toml. This only extends ``build_py`` so that a normal
install (``pip install .``, a wheel) holds ``modelica/``, ``fmu/src``, ``fmu/include`` and
``scenarios/`` under ``reacharm/_data`` (see python/reacharm/resources.py); an editable
install uses the checkout's own directories instead.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
DATA = ("modelica", "fmu/src", "fmu/include", "scenarios")


class BuildPyWithSources(build_py):
    def run(self):
        super().run()
        target = Path(self.build_lib) / "reacharm" / "_data"
        for name in DATA:
            shutil.copytree(ROOT / name, target / name, dirs_exist_ok=True,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))


setup(cmdclass={"build_py": BuildPyWithSources})
