"""Where the arm descriptions live: the processed URDFs in the package, and installed sources."""

from __future__ import annotations

import importlib.util
from pathlib import Path

DESCRIPTIONS = Path(__file__).parent / "descriptions"
"""The committed descriptions, one folder per arm: URDF (and SRDF), meshes, LICENSE."""


def urdf_path(arm: str) -> Path:
    """The committed URDF of ``arm`` (a short name: ``uf850``, ``kuka``, ``panda``, ``kinova``)."""
    return DESCRIPTIONS / arm / f"{arm}_suction.urdf"


def package_dir(package: str) -> Path:
    """The folder of an installed package, found without importing it; raises ModuleNotFoundError."""
    spec = importlib.util.find_spec(package)
    if spec is None or spec.origin is None:
        raise ModuleNotFoundError(package)
    return Path(spec.origin).parent
