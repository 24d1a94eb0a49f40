"""Validation helpers: one place for every check of a user-facing value.

Each helper returns the value converted (a float, a tuple, an array) or raises one
:class:`~omni_mj.errors.ConfigError` (a ``ValueError``) whose message names the field and what
is allowed, e.g. ``"timing.duration must be a finite number > 0, got -1.0"``. ``field`` is the
dotted name used in that message (``"plant.mass_scale"``, ``"SPACGains.gamma"``).

Array checks of internal signals (:func:`array`) raise a plain ``ValueError``: a wrong shape
there is a programming error, not a bad input file.

This is the bottom layer: it imports nothing of omni_mj but :mod:`omni_mj.errors`.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Mapping
from typing import Literal, TypeGuard, TypeVar, overload

import numpy as np
from numpy.typing import ArrayLike

from omni_mj.errors import ConfigError

NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")
"""Names of anything that becomes a file or folder (experiments, sweeps, controller labels)."""
NAME_MAX = 64
"""Longest such name [characters]."""
MAX_DEPTH = 32
"""Deepest nesting of tables and arrays accepted in an input document (the shipped files need 4)."""


def _shown(value: object) -> object:
    """``value`` for a message: numpy scalars as the Python number they hold."""
    return value.item() if isinstance(value, np.generic) else value


def _real(value: object) -> TypeGuard[numbers.Real]:
    """A real number that is not a bool (numpy scalars included)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def finite(field: str, value: object) -> float:
    """``value`` as a float if it is a finite number.

    Raises:
        ConfigError: ``"<field> must be a finite number, got <value>"``.
    """
    if not _real(value) or not math.isfinite(value):
        raise ConfigError(f"{field} must be a finite number, got {_shown(value)!r}")
    return float(value)


def positive(field: str, value: object, *, allow_zero: bool = False) -> float:
    """``value`` as a float if it is finite and > 0 (or ≥ 0 with ``allow_zero``).

    Raises:
        ConfigError: ``"<field> must be a finite number > 0, got <value>"`` (``≥ 0``).
    """
    bound = "≥ 0" if allow_zero else "> 0"
    x = float(value) if _real(value) else math.nan
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        raise ConfigError(f"{field} must be a finite number {bound}, got {_shown(value)!r}")
    return x


def nonnegative(field: str, value: object) -> float:
    """``value`` as a float if it is finite and ≥ 0 (see :func:`positive`)."""
    return positive(field, value, allow_zero=True)


def whole(field: str, value: object, *, minimum: int = 0) -> int:
    """``value`` if it is an int ≥ ``minimum`` (not a bool, not a float such as 2.0).

    Raises:
        ConfigError: ``"<field> must be a whole number ≥ <minimum>, got <value>"``.
    """
    if not isinstance(value, numbers.Integral) or isinstance(value, (bool, np.bool_)):
        raise ConfigError(f"{field} must be a whole number ≥ {minimum}, got {_shown(value)!r}")
    if value < minimum:
        raise ConfigError(f"{field} must be a whole number ≥ {minimum}, got {_shown(value)!r}")
    return int(value)


def boolean(field: str, value: object, *, what: str = "true or false") -> bool:
    """``value`` if it is a bool (``True``/``False`` only, not 0/1 nor ``"true"``).

    Args:
        what: How the message names the allowed values (``"a bool"`` for Python arguments).

    Raises:
        ConfigError: ``"<field> must be true or false, got <value>"``.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(f"{field} must be {what}, got {_shown(value)!r}")
    return bool(value)


S = TypeVar("S", bound=str)


def choice(field: str, value: object, allowed: tuple[S, ...] | list[S]) -> S:
    """``value`` if it is one of ``allowed``.

    Raises:
        ConfigError: ``"<field> must be one of [<allowed>], got <value>"``.
    """
    if not isinstance(value, str) or value not in allowed:
        raise ConfigError(f"{field} must be one of {list(allowed)}, got {value!r}")
    return next(a for a in allowed if a == value)  # the allowed value: typed as one of them


def text(field: str, value: object) -> str:
    """``value`` if it is a string.

    Raises:
        ConfigError: ``"<field> must be a string, got <value>"``.
    """
    if not isinstance(value, str):
        raise ConfigError(f"{field} must be a string, got {value!r}")
    return value


def table(field: str, value: object) -> Mapping[str, object]:
    """``value`` if it is a mapping (a TOML table).

    Raises:
        ConfigError: ``"<field> must be a table, got <type>"``.
    """
    if not isinstance(value, Mapping):
        raise ConfigError(f"{field} must be a table, got {type(value).__name__}")
    return value


@overload
def vector(field: str, value: object, n: Literal[2]) -> tuple[float, float]: ...
@overload
def vector(field: str, value: object, n: Literal[3]) -> tuple[float, float, float]: ...
@overload
def vector(field: str, value: object, n: int) -> tuple[float, ...]: ...
def vector(field: str, value: object, n: int) -> tuple[float, ...]:
    """``value`` as a tuple of ``n`` finite floats (a list or tuple of numbers).

    Raises:
        ConfigError: ``"<field> must be a list of <n> finite numbers, got <value>"``, or
            ``"<field>[i] must be a finite number, got <v>"`` for a bad element.
    """
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != n:
        raise ConfigError(f"{field} must be a list of {n} finite numbers, got {value!r}")
    return tuple(finite(f"{field}[{i}]", v) for i, v in enumerate(value))


def _diag(field: str, value: object, allow_zero: bool) -> tuple[float, ...]:
    bound = "≥ 0" if allow_zero else "> 0"
    msg = f"{field} must be a scalar or 3 finite numbers {bound}, got {_shown(value)!r}"
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    items = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value] * 3
    values = [float(v) if _real(v) else math.nan for v in items]
    ok = all(math.isfinite(v) and (v > 0 or (allow_zero and v == 0)) for v in values)
    if len(values) != 3 or not ok:
        raise ConfigError(msg)
    return tuple(values)


def positive_diag(field: str, value: object) -> tuple[float, ...]:
    """A diagonal gain given as a scalar or 3 entries, all finite and > 0, as 3 floats.

    Raises:
        ConfigError: ``"<field> must be a scalar or 3 finite numbers > 0, got <value>"``.
    """
    return _diag(field, value, allow_zero=False)


def nonnegative_diag(field: str, value: object) -> tuple[float, ...]:
    """A diagonal gain given as a scalar or 3 entries, all finite and ≥ 0, as 3 floats.

    Raises:
        ConfigError: ``"<field> must be a scalar or 3 finite numbers ≥ 0, got <value>"``.
    """
    return _diag(field, value, allow_zero=True)


def name(field: str, value: object) -> str:
    """``value`` if it may name a file or folder: the one rule for experiment and sweep names
    and controller labels.

    ASCII letters, digits, ``_``, ``-`` and ``.``, not starting with ``-`` or ``.`` (so never
    ``..``, a hidden file or a command-line option), at most :data:`NAME_MAX` characters.

    Raises:
        ConfigError: ``"<field> must be letters, digits, '_', '-' or '.' ..."``.
    """
    if not isinstance(value, str) or not NAME_PATTERN.fullmatch(value) or len(value) > NAME_MAX:
        raise ConfigError(
            f"{field} must be 1–{NAME_MAX} letters, digits, '_', '-' or '.' (not starting with "
            f"'-' or '.'): it names a file or folder; got {value!r}"
        )
    return value


def depth(document: object) -> int:
    """Nesting depth of tables and arrays in a parsed document (a scalar is 0), iteratively."""
    deepest, stack = 0, [(document, 0)]
    while stack:
        node, d = stack.pop()
        if isinstance(node, Mapping):
            node = list(node.values())
        if isinstance(node, (list, tuple)):
            deepest = max(deepest, d + 1)
            stack.extend((child, d + 1) for child in node)
    return deepest


def too_deep(field: str, limit: int = MAX_DEPTH) -> ConfigError:
    """The error for a document nested deeper than ``limit`` (see :func:`nesting`)."""
    return ConfigError(
        f"{field} is nested deeper than {limit} levels of tables and arrays "
        "(no valid file needs more than a few)"
    )


def nesting(field: str, document: object, limit: int = MAX_DEPTH) -> None:
    """Refuse a document nested deeper than ``limit`` tables and arrays.

    Raises:
        ConfigError: ``"<field> is nested deeper than <limit> levels of tables and arrays"``.
    """
    if depth(document) > limit:
        raise too_deep(field, limit)


def _what(size: int, finite: bool) -> str:
    return f"a finite array of shape ({size},)" if finite else f"an array of shape ({size},)"


def array(value: ArrayLike, field: str, size: int, *, finite: bool = True) -> np.ndarray:
    """``value`` as a float array of shape (size,), without a copy when it already is one.

    Args:
        value: Array-like of numbers.
        field: Name for the message (``"q"``, ``"Measurement.wheel_speed"``).
        size: Required length.
        finite: Also require every entry finite.

    Raises:
        ValueError: ``"<field> must be a finite array of shape (<size>,), got ..."``, or
            ``"<field> must have shape (<size>,), got <shape>"`` when ``finite`` is False.
    """
    try:
        x = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{field} must be {_what(size, finite)}, got {value!r}") from None
    if x.shape != (size,):
        if not finite:
            raise ValueError(f"{field} must have shape ({size},), got {x.shape}")
        raise ValueError(f"{field} must be {_what(size, finite)}, got shape {x.shape}")
    if finite and not math.isfinite(x.sum()) and not np.isfinite(x).all():
        raise ValueError(
            f"{field} must be {_what(size, finite)}, got non-finite values {x.tolist()}"
        )
    return x


def frozen(value: ArrayLike, field: str, size: int) -> np.ndarray:
    """A read-only float copy of ``value``, of shape (size,), for immutable records (a
    measurement, a reference sample); entries may be non-finite.

    Raises:
        ValueError: ``"<field> must have shape (<size>,), got <shape>"``.
    """
    try:
        x = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{field} must be {_what(size, False)}, got {value!r}") from None
    if x.shape != (size,):
        raise ValueError(f"{field} must have shape ({size},), got {x.shape}")
    x.flags.writeable = False
    return x


def _bounds(bound: ArrayLike | None) -> str:
    if bound is None:
        return ""
    b = np.unique(np.abs(np.asarray(bound, dtype=float)))
    shown = f"±{b[0]:g} V" if b.size == 1 else f"±{b.tolist()} V"
    return f" within {shown} (beyond it the plant clips to the battery)"


def voltages(
    field: str, value: object, shape: tuple[int, ...], *, bound: ArrayLike | None = None
) -> np.ndarray:
    """``value`` as a float array of ``shape`` if every entry is a finite real number: the
    motor voltages [V] an agent or a controller hands to the plant.

    Args:
        field: Name for the message (``"action"``, ``"ControlOutput.voltage"``).
        value: The voltages.
        shape: The shape required, e.g. ``(4,)``.
        bound: The battery ±Vs (a number, or one per motor), stated in the message only:
            values beyond it are legal and clipped by the plant.

    Raises:
        ValueError: ``"action must be 4 finite voltages [V] of shape (4,) within ±24 V
            (beyond it the plant clips to the battery), got shape (3,)"`` (or the dtype, or
            the non-finite values).
    """

    def what() -> str:  # the message, made only for one (every step of a loop checks)
        n = math.prod(shape)
        return f"{field} must be {n} finite voltages [V] of shape {shape}{_bounds(bound)}"

    try:
        x = value if isinstance(value, np.ndarray) else np.asarray(value)
    except Exception:  # a ragged list, an object whose __array__ fails: not voltages
        raise ValueError(f"{what()}, got {type(value).__name__}") from None
    if x.dtype.kind not in "fiu":
        raise ValueError(f"{what()}, got {type(value).__name__} of dtype {x.dtype}")
    if x.shape != shape:
        raise ValueError(f"{what()}, got shape {x.shape}")
    x = np.asarray(x, dtype=float)
    finite = all(map(math.isfinite, x.flat)) if x.size <= 16 else bool(np.isfinite(x).all())
    if not finite:  # (a handful of values is checked faster without a ufunc)
        raise ValueError(f"{what()}, got {np.array2string(x, precision=3)}")
    return x
