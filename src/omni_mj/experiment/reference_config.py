"""``[reference]`` of an experiment file: one frozen class per ``kind``
(:data:`~omni_mj.experiment.schema.REFERENCE_TYPES`), its keys, and their checks."""

from __future__ import annotations

import dataclasses
from typing import TypedDict, get_args

from omni_mj.errors import ConfigError
from omni_mj.experiment.schema import (
    REFERENCE_TYPES,
    CircleReference,
    Figure8Reference,
    LineReference,
    ReferenceConfig,
    SquareReference,
)
from omni_mj.experiment.tables import Table
from omni_mj.sim.references import HEADING_MODES, HeadingMode, PathKind

__all__ = [
    "HEADING_KEYS",
    "MAX_HEADING",
    "MAX_RATE",
    "REFERENCE_KEYS",
    "REFERENCE_KIND_KEYS",
    "reference_from_table",
]

REFERENCE_KINDS: tuple[PathKind, ...] = get_args(PathKind)
MAX_RATE = 1e3
"""Largest |rate| and |spin_rate| of a reference [rad/s]: about a thousand times what the
wheels' no-load speed allows on the paper's 1 m circle (~0.9 rad/s); values near 1e308 made the
feasibility check overflow."""
MAX_HEADING = 1e4
"""Largest |θ| [rad] accepted for the start pose and the reference heading: every heading is
equivalent to one in (−π, π], so more than ~1600 turns can only be a mistake."""
REFERENCE_KIND_KEYS: dict[PathKind, list[str]] = {
    kind: sorted(f.name for f in dataclasses.fields(cls)) for kind, cls in REFERENCE_TYPES.items()
}
"""The keys of ``[reference]`` for each kind: the fields of its class, ``kind`` included."""
_REFERENCE_USERS = {
    key: tuple(kind for kind, keys in REFERENCE_KIND_KEYS.items() if key in keys)
    for key in sorted({key for keys in REFERENCE_KIND_KEYS.values() for key in keys})
}
REFERENCE_KEYS: dict[str, tuple[PathKind, ...]] = {
    key: kinds for key, kinds in _REFERENCE_USERS.items() if len(kinds) < len(REFERENCE_KINDS)
}
"""The ``[reference]`` keys that only some kinds use, and those kinds (others are refused)."""
HEADING_KEYS = {"heading": ("fixed", "spin"), "spin_rate": ("spin",)}
"""The ``[reference]`` keys that only some heading modes use."""


class _HeadingLaw(TypedDict):
    """The heading keys of ``[reference]``, as its classes take them."""

    heading_mode: HeadingMode
    heading: float
    spin_rate: float


def _heading_law(t: Table) -> _HeadingLaw:
    """``heading_mode``, ``heading`` and ``spin_rate`` of ``[reference]``, read and checked."""
    mode = t.choice("heading_mode", "fixed", HEADING_MODES)
    t.unused_by("heading_mode", mode, HEADING_KEYS)
    heading, spin_rate = t.number("heading", 0.0), t.number("spin_rate", 0.0)
    if mode == "spin" and spin_rate == 0.0:
        raise ConfigError(
            "reference.spin_rate must be non-zero with heading_mode = 'spin' (0 is 'fixed'), got 0"
        )
    if abs(spin_rate) > MAX_RATE:
        raise ConfigError(
            f"reference.spin_rate must be within ±{MAX_RATE:g} rad/s, got {spin_rate}"
        )
    if abs(heading) > MAX_HEADING:
        raise ConfigError(f"reference.heading must be within ±{MAX_HEADING:g} rad, got {heading}")
    return {"heading_mode": mode, "heading": heading, "spin_rate": spin_rate}


def _rate(t: Table, kind: PathKind) -> float:
    """``rate`` of a closed path [rad/s]: non-zero, within ±:data:`MAX_RATE`."""
    rate = t.number("rate", CircleReference.rate)
    if rate == 0.0:
        raise ConfigError(f"reference.rate must be non-zero for a {kind}, got 0")
    if abs(rate) > MAX_RATE:
        raise ConfigError(f"reference.rate must be within ±{MAX_RATE:g} rad/s, got {rate}")
    return rate


def reference_from_table(t: Table) -> ReferenceConfig:
    """``[reference]``: the class of its ``kind`` (:data:`~omni_mj.experiment.schema.
    REFERENCE_TYPES`), from the keys that kind has; a key of another kind is refused, naming
    the kind's keys."""
    kind = t.choice("kind", "circle", REFERENCE_KINDS)
    keys = REFERENCE_KIND_KEYS[kind]
    t.unused_by("kind", kind, REFERENCE_KEYS, keys)
    law = _heading_law(t)
    ref: ReferenceConfig
    if kind == "circle":
        radius = t.positive("radius", CircleReference.radius)
        ref = CircleReference(radius=radius, rate=_rate(t, kind), center=_center(t), **law)
    elif kind == "figure8":
        size = t.positive("size", Figure8Reference.size)
        ref = Figure8Reference(size=size, rate=_rate(t, kind), center=_center(t), **law)
    elif kind == "square":
        size = t.positive("size", SquareReference.size)
        speed = t.positive("speed", SquareReference.speed)
        ref = SquareReference(size=size, speed=speed, center=_center(t), **law)
    else:
        start = t.vector("start", LineReference.start, 2)
        velocity = t.vector("velocity", LineReference.velocity, 2)
        ref = LineReference(start=start, velocity=velocity, **law)
    t.finish(keys)
    return ref


def _center(t: Table) -> tuple[float, float]:
    """``center`` of a closed path [m]."""
    return t.vector("center", CircleReference.center, 2)
