"""The controller registry: name → controller class; each class declares its gains class.

An experiment file's ``type`` is looked up here, by :func:`controller_class`, in this order:

1. a name given to :func:`register`: the built-in controllers (``spac``, ``tsmc``, ``rbf_smc``,
   ``ctc``, and the baselines ``pid_ff``, ``lqr``, ``mpc``) are registered when this module is
   imported;
2. a name in the entry-point group :data:`ENTRY_POINT_GROUP` (``omni_mj.controllers``) of an
   installed distribution, e.g. in the plugin's ``pyproject.toml``::

       [project.entry-points."omni_mj.controllers"]
       sta = "omni_mj_sta:SuperTwisting"

   The group is read once, on the first lookup of a name that is not registered, and an entry
   point is imported only when its name is looked up (a broken plugin breaks only itself);
3. ``"package.module:Class"``: the class is imported from an importable module.

Every process resolves names by itself (sweep workers included), so a plugin must be installed
(or importable) where the cells run; a :func:`register` call made at run time is not seen by
other processes. Every class is checked the same way: a subclass of
:class:`~omni_mj.controllers.base.Controller` whose ``gains_type`` is a dataclass, built as
``cls(nominal, dt, gains)``; anything else fails with one line naming the class and its source.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
from importlib import metadata

from omni_mj import checks, resources
from omni_mj.controllers.base import Controller
from omni_mj.controllers.ctc import CTC
from omni_mj.controllers.lqr import LQR
from omni_mj.controllers.mpc import MPC
from omni_mj.controllers.pid_ff import PIDFF
from omni_mj.controllers.rbf_smc import RBFSMC
from omni_mj.controllers.spac import SPAC
from omni_mj.controllers.tsmc import TSMC
from omni_mj.errors import ConfigError

__all__ = [
    "ENTRY_POINT_GROUP",
    "available",
    "controller_class",
    "default_label",
    "refresh_plugins",
    "register",
    "source",
]

ENTRY_POINT_GROUP = "omni_mj.controllers"
"""The entry-point group of controller plugins: entry-point name → ``module:Class``."""

_CLASSES: dict[str, type[Controller]] = {}
"""Classes given to :func:`register` (the built-in ones first)."""
_LOADED: dict[str, type[Controller]] = {}
"""Entry points and ``module:Class`` paths already imported and checked."""


def _checked(what: str, cls: object) -> type[Controller]:
    """``cls`` if it is a Controller subclass with a gains dataclass; ``what`` names it."""
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ConfigError(f"{what} must be a Controller subclass, got {cls!r}")
    if not dataclasses.is_dataclass(cls.gains_type):
        missing = " (it declares none)" if cls.gains_type is object else ""
        raise ConfigError(
            f"{what}: {cls.__name__}.gains_type must be a dataclass of its gains{missing}, "
            f"got {cls.gains_type!r}"
        )
    return cls


def register(name: str, cls: type[Controller]) -> None:
    """Make ``cls`` available as controller ``name`` in this process (``type = name``).

    For a controller that other processes (sweep workers) must find too, declare an entry point
    or name it ``"package.module:Class"`` instead (see the module docstring).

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
    _checked(f"controller {name!r}", cls)
    if _CLASSES.get(name, cls) is not cls:
        raise ConfigError(
            f"controller name {name!r} is taken by {_CLASSES[name].__module__}."
            f"{_CLASSES[name].__name__}"
        )
    _CLASSES[name] = cls


@functools.cache
def _entry_points() -> dict[str, tuple[metadata.EntryPoint, ...]]:
    """The group's entry points by name, read once (nothing is imported here)."""
    found: dict[str, tuple[metadata.EntryPoint, ...]] = {}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        found[ep.name] = (*found.get(ep.name, ()), ep)
    return found


def refresh_plugins() -> None:
    """Forget the entry points read and the classes imported (after installing a plugin into
    a running interpreter, and for tests); the next lookup reads the group again."""
    _entry_points.cache_clear()
    _LOADED.clear()


def available() -> tuple[str, ...]:
    """The registered and the installed (entry-point) controller names, sorted."""
    return tuple(sorted(set(_CLASSES) | set(_entry_points())))


def _distribution(ep: metadata.EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    return f"distribution {dist.name} {dist.version}" if dist else "an unnamed distribution"


def _from_entry_point(name: str) -> type[Controller]:
    eps = _entry_points()[name]
    if len(eps) > 1:
        raise ConfigError(
            f"controller {name!r} is declared by several installed distributions "
            f"({', '.join(_distribution(ep) for ep in eps)}); uninstall all but one"
        )
    ep = eps[0]
    what = f"controller {name!r} (entry point {ep.value!r} of {_distribution(ep)})"
    try:
        obj = ep.load()
    except Exception as exc:  # any failure of the plugin's import is the plugin's
        raise ConfigError(f"{what} failed to import: {type(exc).__name__}: {exc}") from None
    return _checked(what, obj)


def _from_path(path: str) -> type[Controller]:
    """``"package.module:Class"`` imported and checked."""
    module_name, _, attr = path.partition(":")
    dotted = [*module_name.split("."), *attr.split(".")]
    if not all(part.isidentifier() for part in dotted):
        raise ConfigError(
            f"controller {path!r} must be a registered name or 'package.module:Class'"
        )
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and module_name.startswith(exc.name):
            raise ConfigError(
                f"controller {path!r}: no module named {exc.name!r} (is its package installed?)"
            ) from None
        raise ConfigError(f"controller {path!r}: importing {module_name} failed: {exc}") from None
    except Exception as exc:  # the module's own code failed
        raise ConfigError(
            f"controller {path!r}: importing {module_name} failed: {type(exc).__name__}: {exc}"
        ) from None
    obj: object = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ConfigError(f"controller {path!r}: module {module_name} has no {attr!r}")
        obj = getattr(obj, part)
    return _checked(f"controller {path!r}", obj)


def controller_class(name: str) -> type[Controller]:
    """The controller class named ``name`` (registered, an entry point, or ``module:Class``).

    Raises:
        ConfigError: ``"unknown controller 'pid'; allowed: ctc, lqr, mpc, pid_ff, rbf_smc,
            spac, tsmc or 'package.module:Class'"``, or one line saying why a plugin cannot be used.
    """
    if not isinstance(name, str):
        raise ConfigError(f"a controller name must be a string, got {name!r}")
    if name in _CLASSES:
        return _CLASSES[name]
    if name not in _LOADED:
        if ":" in name:
            _LOADED[name] = _from_path(name)
        elif name in _entry_points():
            _LOADED[name] = _from_entry_point(name)
        else:
            raise ConfigError(
                f"unknown controller {name!r}; allowed: {', '.join(available())} "
                "or 'package.module:Class'"
            )
    return _LOADED[name]


def source(name: str) -> dict[str, str | None]:
    """Where controller ``name``'s class comes from, for a run's provenance: ``{"class":
    "package.module.Class", "distribution": …, "version": …}`` (the installed distribution that
    holds its top-level package; both ``None`` for a module that is only on ``sys.path``)."""
    cls = controller_class(name)
    top = cls.__module__.partition(".")[0]
    dist: str | None
    version: str | None
    if top == "omni_mj":
        dist, version = "omni_mj", resources.version()
    else:
        dists = metadata.packages_distributions().get(top, [])
        dist = dists[0] if len(dists) == 1 else None
        try:
            version = metadata.version(dist) if dist else None
        except metadata.PackageNotFoundError:
            dist = version = None
    where = f"{cls.__module__}.{cls.__qualname__}"
    return {"class": where, "distribution": dist, "version": version}


def default_label(name: str) -> str:
    """The label of a controller whose experiment file gives none: its name, or for
    ``"package.module:Class"`` the class's name (a label names files: no ``:``)."""
    return name.rpartition(":")[2].rpartition(".")[2] if ":" in name else name


for _cls in (SPAC, TSMC, RBFSMC, CTC, PIDFF, LQR, MPC):
    register(_cls.name, _cls)
