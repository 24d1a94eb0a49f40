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


class ArgumentError(ConfigError):
    """An argument given to a library function (not a field of a file) is invalid.

    The message says what is wrong with the value; :attr:`argument` names the function's
    parameter (``"out"``, ``"only"``, ``"backend"``, …) so that a front end can name its own
    option for it (the CLI prefixes ``--out``, ``--controller``, …).
    """

    def __init__(self, argument: str, message: str) -> None:
        super().__init__(message)
        self.argument = argument
