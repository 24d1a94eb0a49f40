"""Where the bundled resources are: the MJCF models and the shipped experiment files.

The top-level ``models/`` and ``experiments/`` folders of the repository are the single source.
An installed wheel carries copies of them inside the package (``omni_mj/_data/``); a checkout
(editable install or ``PYTHONPATH=src``) reads the folders themselves. Both are found from this
module's location, never from the current directory. ``OMNI_MJ_MODELS`` overrides the models'
folder (a user's own robot variant).
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

__all__ = ["checkout_root", "experiments_dir", "models_dir", "scene_path"]


def checkout_root() -> Path | None:
    """The repository this package runs from, or ``None`` for an installed wheel."""
    root = Path(__file__).resolve().parents[2]
    if (root / "pyproject.toml").is_file() and (root / "models").is_dir():
        return root
    return None


def _bundled(name: str) -> Path:
    data = Path(str(resources.files("omni_mj"))) / "_data" / name
    if data.is_dir():
        return data
    root = checkout_root()
    if root is not None:
        return root / name
    return data  # missing: the caller's "file not found" message names this path


def models_dir() -> Path:
    """The folder holding ``omni4/scene.xml`` (``OMNI_MJ_MODELS`` if set)."""
    override = os.environ.get("OMNI_MJ_MODELS")
    return Path(override) if override else _bundled("models")


def scene_path() -> Path:
    """The robot on a floor, with light and the ``home`` keyframe."""
    return models_dir() / "omni4" / "scene.xml"


def experiments_dir() -> Path:
    """The shipped experiment files (``*.toml``, sweeps under ``sweeps/``)."""
    return _bundled("experiments")
