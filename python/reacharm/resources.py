"""Where reacharm finds its Modelica and C sources, and where it builds its FMUs.

Two layouts are supported:

* a source checkout (the repository, installed editable or run with ``PYTHONPATH=python``):
  the sources are the repository's ``modelica/`` and ``fmu/src``, ``fmu/include``, and the
  FMUs are built into ``fmu/build/``;
* an installed wheel (``pip install .``): the same sources ship inside the package as
  ``reacharm/_data/{modelica,fmu/src,fmu/include}`` (copied there by ``setup.py``), and the
  FMUs are built into the user cache, ``$XDG_CACHE_HOME/reacharm/<version>/fmu`` (default
  ``~/.cache/reacharm/<version>/fmu``).

``REACHARM_FMU_DIR`` (or ``--fmu-dir`` on the command line) chooses another build directory
in either layout.
"""

from __future__ import annotations

import os
from pathlib import Path

from ._version import __version__

__all__ = ["source_root", "modelica_dir", "fmi_src_dir", "fmi_include_dir", "default_fmu_dir",
           "scenarios_dir", "FMU_DIR_ENV"]

FMU_DIR_ENV = "REACHARM_FMU_DIR"
_PACKAGE = Path(__file__).resolve().parent
_DATA = _PACKAGE / "_data"


def _checkout() -> Path | None:
    """The repository root when this package runs from a source checkout, else None."""
    root = _PACKAGE.parents[1]
    if (root / "modelica" / "ReachingArm" / "package.mo").is_file() and (root / "fmu" / "src").is_dir():
        return root
    return None


def source_root() -> Path:
    """The directory that holds ``modelica/`` and ``fmu/`` (the checkout, or the packaged data)."""
    root = _checkout()
    if root is not None:
        return root
    if (_DATA / "modelica").is_dir():
        return _DATA
    raise FileNotFoundError(f"reacharm's Modelica and FMI sources are missing: neither a source checkout "
                            f"around {_PACKAGE} nor packaged data in {_DATA}; reinstall reacharm")


def modelica_dir() -> Path:
    """The Modelica source directory (holds the package ``ReachingArm``)."""
    return source_root() / "modelica"


def fmi_src_dir() -> Path:
    """The generic FMI 2.0 layer in C and the model contract ``model_interface.h``."""
    return source_root() / "fmu" / "src"


def fmi_include_dir() -> Path:
    """The standard FMI 2.0 headers."""
    return source_root() / "fmu" / "include"


def scenarios_dir() -> Path | None:
    """The shipped scenario files (``scenarios/`` of the checkout or of the packaged data)."""
    d = source_root() / "scenarios"
    return d if d.is_dir() else None


def default_fmu_dir() -> Path:
    """Where FMUs are built: ``$REACHARM_FMU_DIR``, else ``fmu/build`` of a checkout, else the user cache."""
    env = os.environ.get(FMU_DIR_ENV)
    if env:
        return Path(env).expanduser()
    root = _checkout()
    if root is not None:
        return root / "fmu" / "build"
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "reacharm" / __version__ / "fmu"
