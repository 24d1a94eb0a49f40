"""Which code computed a sweep cell: a cell file made by other code is recomputed on resume.

A cell's ``fingerprint`` covers its experiment document; :func:`code_version` covers what turns
the document into numbers: omni_mj's version and a hash of its source (every ``.py`` file of
the package except the layers above the sweep, :data:`NOT_IN_A_CELL`), a hash of the robot's
MJCF files, and the versions of MuJoCo and NumPy. Each cell
record carries the code version of the process that computed it (``code_version``); a resumed
sweep keeps a finished cell only when both match.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import mujoco
import numpy as np

from omni_mj import resources

__all__ = ["CODE_KEY", "code_version"]

CODE_KEY = "code_version"
"""The key of a cell record that holds :func:`code_version`."""

PACKAGE_DIR = Path(__file__).resolve().parents[1]
"""The ``omni_mj`` package folder whose ``.py`` files are hashed."""
NOT_IN_A_CELL = ("bench", "paper", "viz", "gym", "cli")
"""Subpackages no cell's computation imports, by the layer contract that ``make lint`` enforces
(pyproject.toml: they sit above ``sweep`` or beside it): editing how the map is judged or
drawn keeps its computed cells."""


def _hash_files(root: Path, pattern: str) -> str:
    """SHA-256 (16 hex digits) of the files under ``root`` matching ``pattern``, outside the
    subpackages :data:`NOT_IN_A_CELL`: their paths relative to ``root`` and their bytes, in
    sorted order."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob(pattern)):
        if path.relative_to(root).parts[0] in NOT_IN_A_CELL:
            continue
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


@functools.cache
def code_version() -> str:
    """This process's code, e.g. ``omni_mj 0.1.0 (source 1f0c…, models 9a3e…), mujoco 3.3.0,
    numpy 2.2.1``; computed once per process (a few milliseconds)."""
    source = _hash_files(PACKAGE_DIR, "*.py")
    models = _hash_files(resources.scene_path().parent, "*.xml")
    return (
        f"omni_mj {resources.version()} (source {source}, models {models}), "
        f"mujoco {mujoco.__version__}, numpy {np.__version__}"
    )
