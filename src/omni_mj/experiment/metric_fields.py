"""A metrics document's entry read back into typed fields: the inverse of
:meth:`~omni_mj.experiment.metrics.RunMetrics.as_dict`, for any dataclass whose fields are
floats, optional floats, tuples of floats and strings.

JSON has no NaN (:func:`~omni_mj.experiment.storage.write_json` writes it as null), and a
document may keep only some of the fields (``claims.json`` keeps the report's metrics). So null
reads as NaN in a float field (and in a tuple's entry) and as None in an optional field; a field
the entry leaves out reads as undefined: NaN, None, a tuple of NaN (``()`` where its length
varies), ``""`` for a string. A ``Literal`` field has no undefined value: it must be given.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from omni_mj.errors import ConfigError

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

__all__ = ["field_values", "float_value"]

_MISSING = object()
"""The value of a field the entry leaves out."""


@functools.cache
def _hints(cls: type[DataclassInstance]) -> tuple[tuple[str, object], ...]:
    """``cls``'s fields with their resolved types, in order."""
    hints = typing.get_type_hints(cls)
    return tuple((f.name, hints[f.name]) for f in dataclasses.fields(cls))


def float_value(name: str, value: object) -> float:
    """``value`` as a float: NaN for null (or left out).

    Raises:
        ConfigError: ``value`` is not a number (a bool is not one), naming ``name``.
    """
    if value is None or value is _MISSING:
        return math.nan
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    raise ConfigError(f"{name} must be a number or null, got {value!r}")


def _floats(name: str, args: tuple[object, ...], value: object) -> tuple[float, ...]:
    """A ``tuple[float, ...]`` (``args[-1]`` is ``...``) or ``tuple[float, float, float]``."""
    n = None if args[-1] is Ellipsis else len(args)
    if value is _MISSING:
        return () if n is None else (math.nan,) * n
    if not isinstance(value, list | tuple) or (n is not None and len(value) != n):
        size = "" if n is None else f"{n} "
        raise ConfigError(f"{name} must be a list of {size}numbers, got {value!r}")
    return tuple(float_value(f"{name}[{i}]", v) for i, v in enumerate(value))


def _text(name: str, hint: object, value: object) -> str:
    """A ``str`` (``""`` if missing) or one of a ``Literal``'s values (which must be given)."""
    if hint is str:
        if isinstance(value, str):
            return value
        if value is _MISSING:
            return ""
        raise ConfigError(f"{name} must be a string, got {value!r}")
    allowed = typing.get_args(hint)
    if isinstance(value, str) and value in allowed:
        return value
    got = "it is missing" if value is _MISSING else f"got {value!r}"
    raise ConfigError(f"{name} must be one of {list(allowed)}, {got}")


def _value(name: str, hint: object, value: object) -> object:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is float:
        return float_value(name, value)
    if origin in (types.UnionType, typing.Union) and args == (float, type(None)):
        return None if value is None or value is _MISSING else float_value(name, value)
    if origin is tuple:
        return _floats(name, args, value)
    if hint is str or origin is typing.Literal:
        return _text(name, hint, value)
    raise TypeError(f"{name}: no reader for a field of type {hint}")


def field_values(cls: type[DataclassInstance], entry: Mapping[str, object]) -> dict[str, Any]:
    """The keyword arguments of ``cls`` read from a document's ``entry`` (see the module).

    Returns:
        One value per field of ``cls``, each of its field's type (so ``Any``: they differ).

    Raises:
        ConfigError: A key that is not a field, or a value of another type than its field's.
    """
    hints = _hints(cls)
    unknown = sorted(set(entry) - {name for name, _ in hints})
    if unknown:
        raise ConfigError(f"not fields of {cls.__name__}: {unknown}")
    return {name: _value(name, hint, entry.get(name, _MISSING)) for name, hint in hints}
