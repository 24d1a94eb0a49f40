"""The controller registry: name → controller class; each class declares its gains class.

An experiment file's ``type = "spac"`` is looked up here. The built-in controllers are
registered when this module is imported; :func:`register` adds another one (a class derived
from :class:`~omni_mj.controllers.base.Controller` with ``gains_type`` set to its frozen gains
dataclass). Every lookup goes through :func:`controller_class`, so that other sources of
classes (entry points, ``"package.module:Class"`` names) can be added there later without
changing a caller.
"""

from __future__ import annotations

import dataclasses

from omni_mj import checks
from omni_mj.controllers.base import Controller
from omni_mj.controllers.ctc import CTC
from omni_mj.controllers.rbf_smc import RBFSMC
from omni_mj.controllers.spac import SPAC
from omni_mj.controllers.tsmc import TSMC
from omni_mj.errors import ConfigError

__all__ = ["available", "controller_class", "register"]

_CLASSES: dict[str, type[Controller]] = {}


def register(name: str, cls: type[Controller]) -> None:
    """Make ``cls`` available as controller ``name`` (for ``type = name`` in experiment files).

    Args:
        name: The controller's name: letters, digits, ``_``, ``-`` or ``.`` (it ends up in
            file names).
        cls: A subclass of :class:`~omni_mj.controllers.base.Controller` whose ``gains_type``
            is a dataclass and whose constructor is ``cls(nominal, dt, gains)``.

    Raises:
        ConfigError: A bad name, a class that is not such a controller, or ``name`` taken by
            another class (registering the same class again is a no-op).
    """
    checks.name("controller name", name)
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ConfigError(f"controller {name!r} must be a Controller subclass, got {cls!r}")
    if not dataclasses.is_dataclass(cls.gains_type):
        raise ConfigError(
            f"controller {name!r}: {cls.__name__}.gains_type must be a dataclass of its gains, "
            f"got {cls.gains_type!r}"
        )
    if _CLASSES.get(name, cls) is not cls:
        raise ConfigError(
            f"controller name {name!r} is taken by {_CLASSES[name].__module__}."
            f"{_CLASSES[name].__name__}"
        )
    _CLASSES[name] = cls


def available() -> tuple[str, ...]:
    """The registered controller names, sorted."""
    return tuple(sorted(_CLASSES))


def controller_class(name: str) -> type[Controller]:
    """The controller class registered as ``name``.

    Raises:
        ConfigError: ``"unknown controller 'pid'; allowed: ctc, rbf_smc, spac, tsmc"``.
    """
    cls = _CLASSES.get(name) if isinstance(name, str) else None
    if cls is None:
        raise ConfigError(f"unknown controller {name!r}; allowed: {', '.join(available())}")
    return cls


for _cls in (SPAC, TSMC, RBFSMC, CTC):
    register(_cls.name, _cls)
