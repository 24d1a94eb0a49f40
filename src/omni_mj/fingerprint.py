"""The environment a number was computed in: Python, every package, the OS, the CPU, its SIMD.

A chaotic closed loop (SPAC's bang-bang law) turns a last-bit difference into another
trajectory, and the last bits depend on more than omni_mj's code: numpy dispatches its
ufuncs to the widest SIMD extension the CPU has (AVX2 here, AVX-512 elsewhere), BLAS picks a
kernel per CPU, libm and MuJoCo change between releases. Every run folder's ``meta.json``,
``claims.json`` and ``map.json`` therefore carry :func:`fingerprint`, and ``--check`` prints the
committed one beside this machine's when numbers differ (:func:`differences`).
"""

from __future__ import annotations

import functools
import importlib
import os
import platform
import sys
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any, TypedDict

import numpy as np

__all__ = ["Fingerprint", "NumpySimd", "differences", "fingerprint", "summary"]


class NumpySimd(TypedDict):
    """numpy's SIMD build and dispatch on this CPU, and its BLAS (``"openblas 0.3.27"``)."""

    baseline: list[str]
    dispatch: list[str]
    dispatched: list[str]
    features: list[str]
    blas: str


class Fingerprint(TypedDict):
    """One environment, as :func:`fingerprint` gives it (and ``meta.json`` keeps it)."""

    python: str
    os: str
    machine: str
    cpu: str
    cores: int
    numpy_simd: NumpySimd
    packages: dict[str, str]
    """Every installed distribution's version, by normalised name."""
    executable: str


def _cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else what :mod:`platform` knows)."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.lower().startswith(("model name", "hardware", "cpu model")):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def _numpy_simd() -> NumpySimd:
    """The SIMD extensions numpy was built for and dispatches to on this CPU, and its BLAS."""
    try:
        umath = importlib.import_module("numpy._core._multiarray_umath")
    except ImportError:  # numpy < 2
        umath = importlib.import_module("numpy.core._multiarray_umath")
    features = getattr(umath, "__cpu_features__", {})
    dispatch = list(getattr(umath, "__cpu_dispatch__", []))
    config = np.show_config(mode="dicts") or {}
    blas = config.get("Build Dependencies", {}).get("blas", {})
    return {
        "baseline": list(getattr(umath, "__cpu_baseline__", [])),
        "dispatch": dispatch,
        "dispatched": [f for f in dispatch if features.get(f)],
        "features": sorted(name for name, on in features.items() if on),
        "blas": f"{blas.get('name', '?')} {blas.get('version', '?')}",
    }


@functools.cache
def fingerprint() -> Fingerprint:
    """This process's environment (computed once): ``python``, ``packages`` (every installed
    distribution's version, by name), ``os``, ``machine``, ``cpu``, ``cores`` and ``numpy_simd``."""
    packages = {}
    for dist in metadata.distributions():
        name = dist.name
        if name:
            packages[name.lower().replace("_", "-")] = dist.version
    return {
        "python": f"{platform.python_implementation()} {platform.python_version()}",
        "os": platform.platform(),
        "machine": platform.machine(),
        "cpu": _cpu_model(),
        "cores": os.cpu_count() or 1,
        "numpy_simd": _numpy_simd(),
        "packages": dict(sorted(packages.items())),
        "executable": sys.executable,
    }


def differences(committed: Mapping[str, Any] | None, now: Fingerprint) -> list[str]:
    """One line per field of two fingerprints that differ (packages by name), for ``--check``.

    ``committed`` is read back from a file (it may predate a field), or None (results made
    before fingerprints were kept): one line says so.
    The interpreter's path is not compared (a venv's location says nothing about its bits).
    """
    if committed is None:
        return ["the committed results carry no fingerprint"]
    lines = []
    for key in ("python", "os", "machine", "cpu", "cores"):
        if committed.get(key) != now.get(key):
            lines.append(f"{key}: committed {committed.get(key)!r}, here {now.get(key)!r}")
    old_simd, new_simd = committed.get("numpy_simd", {}), now.get("numpy_simd", {})
    for key in ("dispatched", "blas"):
        if old_simd.get(key) != new_simd.get(key):
            lines.append(
                f"numpy {key}: committed {old_simd.get(key)!r}, here {new_simd.get(key)!r}"
            )
    old_pk, new_pk = committed.get("packages", {}), now.get("packages", {})
    for name in sorted(set(old_pk) | set(new_pk)):
        if old_pk.get(name) != new_pk.get(name):
            lines.append(
                f"package {name}: committed {old_pk.get(name, 'absent')}, "
                f"here {new_pk.get(name, 'absent')}"
            )
    return lines


def summary(env: Mapping[str, Any] | None) -> str:
    """One line: Python, MuJoCo, NumPy, CPU, numpy's SIMD dispatch and BLAS, OS."""
    if not env:
        return "no fingerprint"
    pk, simd = env.get("packages", {}), env.get("numpy_simd", {})
    return (
        f"{env.get('python', '?')}, mujoco {pk.get('mujoco', '?')}, numpy {pk.get('numpy', '?')}"
        f" ({', '.join(simd.get('dispatched', [])) or 'baseline'} SIMD, {simd.get('blas', '?')}),"
        f" {env.get('cpu', '?')} × {env.get('cores', '?')}, {env.get('os', '?')}"
    )
