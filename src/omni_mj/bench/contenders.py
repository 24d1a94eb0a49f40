"""The controllers a scorecard compares: names resolved, checked, and given a stable identity.

A contender is named like an experiment file's ``type`` (:mod:`omni_mj.controllers.registry`):
a bundled controller, an installed plugin's entry-point name, or ``"package.module:Class"``;
or by one of the paper's named variants (:data:`omni_mj.paper.report.settings.VARIANTS`: a bundled
controller with some gains changed). A bad name is an :class:`~omni_mj.errors.ArgumentError`
naming the argument it came from (``controller`` or ``against``) and what is allowed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

from omni_mj.controllers import available, controller_class, default_label
from omni_mj.errors import ArgumentError, ConfigError
from omni_mj.paper.report.settings import VARIANTS

__all__ = [
    "AS_PRINTED",
    "Contender",
    "Origin",
    "allowed_names",
    "default_against",
    "leaderboard_contenders",
    "parse_against",
    "resolve",
    "resolve_all",
]

AS_PRINTED = ("spac", "tsmc", "rbf_smc", "ctc", "pid_ff", "lqr", "mpc")
"""The bundled controllers with their published or documented default gains: the default
``--against`` set and the leaderboard's rows (with :data:`VARIANTS`)."""

Origin = Literal["bundled", "named variant", "plugin", "module:Class"]


@dataclasses.dataclass(frozen=True)
class Contender:
    """One controller of a scorecard.

    Attributes:
        label: Its name in the scorecard (and its label in the cells' experiments).
        type: The experiment file's ``type`` (registry name or ``module:Class``).
        gains: Gain overrides (a named variant's; empty otherwise).
        origin: Where it comes from.
        code: A hash of its source when it lives outside omni_mj ("" otherwise): a cell of a
            plugin whose code changed is another experiment (its cells are recomputed).
    """

    label: str
    type: str
    gains: Mapping[str, Any]
    origin: Origin
    code: str = ""

    def controller_table(self) -> dict[str, Any]:
        """The experiment document's ``[[controllers]]`` entry."""
        table: dict[str, Any] = {"type": self.type, "label": self.label}
        return table | ({"gains": dict(self.gains)} if self.gains else {})


def allowed_names() -> str:
    """What a contender may be named, for the error messages."""
    return (
        f"{', '.join(available())}, a named variant ({', '.join(VARIANTS)}) "
        "or 'package.module:Class'"
    )


def _source_hash(cls: type) -> str:
    """SHA-256 (12 hex digits) of the source files of ``cls``'s top-level package (or of its
    module alone, when that is not a package)."""
    top = sys.modules.get(cls.__module__.partition(".")[0])
    where = inspect.getsourcefile(top) if top is not None else inspect.getsourcefile(cls)
    if where is None:
        return "unknown"
    path = Path(where)
    files = sorted(path.parent.rglob("*.py")) if path.name == "__init__.py" else [path]
    digest = hashlib.sha256()
    for f in files:
        digest.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return digest.hexdigest()[:12]


def resolve(name: str, argument: str) -> Contender:
    """The contender called ``name``.

    Args:
        name: A controller name (bundled, entry point, ``module:Class``) or a named variant.
        argument: The argument it came from (``"controller"``, ``"against"``): named by the
            error.

    Raises:
        ArgumentError: An unknown name (with the allowed ones), or a plugin that cannot be
            imported or is no controller (the registry's one line).
    """
    if name in VARIANTS:
        variant = VARIANTS[name]
        return Contender(name, variant.kind, dict(variant.gains), "named variant")
    if ":" not in name and name not in available():
        raise ArgumentError(argument, f"unknown controller {name!r}; allowed: {allowed_names()}")
    try:
        cls = controller_class(name)
    except ConfigError as exc:
        raise ArgumentError(argument, str(exc)) from None
    if cls.__module__.startswith("omni_mj."):
        return Contender(default_label(name), name, {}, "bundled")
    origin: Origin = "module:Class" if ":" in name else "plugin"
    return Contender(default_label(name), name, {}, origin, _source_hash(cls))


def parse_against(text: str) -> tuple[str, ...]:
    """``"ctc, lqr"`` → ``("ctc", "lqr")``.

    Raises:
        ArgumentError: (``against``) an empty list or an empty entry.
    """
    names = tuple(part.strip() for part in text.split(","))
    if not names or any(not n for n in names):
        raise ArgumentError(
            "against",
            f"must be a comma-separated list of controller names ({allowed_names()}), got {text!r}",
        )
    return names


def default_against(controller: Contender) -> tuple[str, ...]:
    """The bundled as-printed set, without ``controller`` itself."""
    return tuple(n for n in AS_PRINTED if n != controller.type or controller.gains)


def resolve_all(
    controller: str, against: Sequence[str] | None
) -> tuple[Contender, tuple[Contender, ...]]:
    """The scorecard's controller and the contenders it is compared against (default:
    :func:`default_against`). ``against`` may name the controller itself: that comparison is
    of its runs with themselves (every paired difference 0).

    Raises:
        ArgumentError: A bad name, or ``against`` naming one contender twice.
    """
    me = resolve(controller, "controller")
    names = default_against(me) if against is None else tuple(against)
    others = tuple(me if _same(c, me) else c for c in (resolve(n, "against") for n in names))
    labels = [c.label.lower() for c in others]
    twice = sorted({n for n in labels if labels.count(n) > 1})
    if twice:
        raise ArgumentError("against", f"names {', '.join(twice)} twice; name each once")
    clash = [c.label for c in others if c.label.lower() == me.label.lower() and c is not me]
    if clash:
        raise ArgumentError(
            "against",
            f"{clash[0]!r} and the controller {controller!r} share the label {me.label!r} "
            "(labels are compared ignoring case); compare them by their 'package.module:Class' "
            "names from two modules of different names",
        )
    return me, others


def _same(a: Contender, b: Contender) -> bool:
    """The same controller with the same gains (a self-comparison)."""
    return a.type == b.type and dict(a.gains) == dict(b.gains)


def leaderboard_contenders() -> tuple[Contender, ...]:
    """Every bundled controller as printed, then every named variant."""
    return tuple(resolve(n, "controller") for n in (*AS_PRINTED, *VARIANTS))
