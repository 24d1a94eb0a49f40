"""The committed lock is what the tests run on: every install path installs it, and this
environment holds exactly its versions (the committed numbers were made with them)."""

from __future__ import annotations

import re
import sysconfig
import tomllib
from importlib import metadata

from omni_mj import resources

ROOT = resources.checkout_root()
assert ROOT is not None, "the tests run from a checkout"
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)")
INSTALLER = {"pip", "setuptools", "wheel"}
"""The venv's own tools: pinned in the lock too, but ``pip freeze`` leaves them out."""


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _lock(name: str) -> dict[str, str]:
    pins = {}
    for line in (ROOT / name).read_text(encoding="utf-8").splitlines():
        m = PIN.match(line)
        if m:
            pins[_norm(m.group(1))] = m.group(2)
    return pins


def _installed() -> dict[str, str]:
    """The distributions installed in this environment's own site-packages (what ``pip freeze``
    lists), not whatever else a test may have put on ``sys.path``."""
    paths = sorted({sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]})
    return {
        _norm(d.metadata["Name"]): d.version
        for d in metadata.distributions(path=paths)
        if d.metadata.get("Name") and _norm(d.metadata["Name"]) != "omni-mj"
    }


def test_every_pin_carries_hashes():
    for name in ("requirements.lock", "requirements-dev.lock"):
        text = (ROOT / name).read_text(encoding="utf-8")
        blocks = re.split(r"\n(?=[A-Za-z0-9])", text.split("\n", 1)[1])
        pinned = [b for b in blocks if PIN.match(b)]
        assert pinned and all("--hash=sha256:" in b for b in pinned), name


def test_the_base_lock_is_the_dev_lock_restricted():
    base, dev = _lock("requirements.lock"), _lock("requirements-dev.lock")
    assert base and all(dev.get(k) == v for k, v in base.items())


def test_the_locks_cover_pyprojects_dependencies():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    base, dev = _lock("requirements.lock"), _lock("requirements-dev.lock")
    for requirement in project["dependencies"]:
        assert _norm(re.split(r"[<>=!\[ ;]", requirement)[0]) in base, requirement
    for requirement in project["optional-dependencies"]["dev"]:
        assert _norm(re.split(r"[<>=!\[ ;]", requirement)[0]) in dev, requirement


def test_this_environment_is_the_dev_lock():
    """``make test`` installs requirements-dev.lock into a fresh venv: ``pip freeze`` there is
    the lock, less the installer's own tools, and nothing else."""
    lock, installed = _lock("requirements-dev.lock"), _installed()
    assert {k: v for k, v in installed.items() if k not in INSTALLER} == {
        k: v for k, v in lock.items() if k not in INSTALLER
    }
