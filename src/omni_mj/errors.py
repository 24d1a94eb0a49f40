"""Exceptions shared by every user-facing entry point."""

from __future__ import annotations


class ConfigError(ValueError):
    """A user-facing input (experiment file, CLI flag, parameter) is invalid.

    The message names the field and the allowed values; the CLI prints it without a traceback
    and exits with status 2.
    """


class WriteError(ConfigError):
    """An output file could not be written (a full disk, a read-only folder, ...).

    A ConfigError so that every entry point reports it as one line with exit status 2: the
    remedy is the user's (free space, or choose another ``--out``).
    """


class InfeasibleReferenceError(ConfigError):
    """The reference demands more than the robot's motors or traction can give."""


def check_positive(field: str, value: object, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float if it is finite and > 0 (or ≥ 0), else raise ConfigError.

    Args:
        field: Dotted name of the field, used in the message (e.g. ``"plant.mass_scale"``).
        value: The value to check.
        allow_zero: Accept 0 as well.

    Raises:
        ConfigError: ``"<field> must be a finite number > 0, got <value>"``.
    """
    bound = "≥ 0" if allow_zero else "> 0"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{field} must be a finite number {bound}, got {value!r}")
    v = float(value)
    if not (v == v and abs(v) != float("inf")) or v < 0 or (v == 0 and not allow_zero):
        raise ConfigError(f"{field} must be a finite number {bound}, got {value!r}")
    return v


def check_finite(field: str, value: object) -> float:
    """Return ``value`` as a float if it is a finite number, else raise ConfigError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{field} must be a finite number, got {value!r}")
    v = float(value)
    if not (v == v and abs(v) != float("inf")):
        raise ConfigError(f"{field} must be a finite number, got {value!r}")
    return v
