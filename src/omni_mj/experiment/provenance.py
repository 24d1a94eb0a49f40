"""Where a run folder's numbers come from: ``meta.json``'s provenance (omni_mj's version, the
checkout's commit, the environment's fingerprint)."""

from __future__ import annotations

import subprocess
import sys
from typing import NotRequired, TypedDict

from omni_mj import resources
from omni_mj.fingerprint import Fingerprint, fingerprint

__all__ = ["Provenance", "provenance"]


def _git_commit() -> str | None:
    """The checkout's commit (``-dirty`` with uncommitted changes); ``None`` for an installed
    wheel, or where git is missing or the folder is not a repository."""
    root = resources.checkout_root()
    if root is None:
        return None

    def git(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            ["git", *args], cwd=root, capture_output=True, text=True, timeout=5, check=True
        )

    try:
        commit = git("rev-parse", "HEAD").stdout.strip()
        dirty = git("status", "--porcelain", "--untracked-files=no").stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return commit + ("-dirty" if dirty else "") if commit else None


class Provenance(TypedDict):
    """Where a run folder's numbers come from (``meta.json``, with the run's own keys)."""

    omni_mj_version: str
    git_commit: NotRequired[str]
    """The checkout's commit, ``-dirty`` if it has changes (absent outside a checkout)."""
    argv: list[str]
    fingerprint: Fingerprint


def provenance() -> Provenance:
    """omni_mj's version, the git commit (only in a checkout), the command line and the
    environment's :func:`~omni_mj.fingerprint.fingerprint` (Python, every package's version,
    OS, CPU, numpy's SIMD dispatch)."""
    meta: Provenance = {
        "omni_mj_version": resources.version(),
        "argv": sys.argv,
        "fingerprint": fingerprint(),
    }
    commit = _git_commit()
    if commit is not None:
        meta["git_commit"] = commit
    return meta
