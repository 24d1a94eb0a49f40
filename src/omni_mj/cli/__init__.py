"""``omni-mj``: the command line (``omni_mj.cli:main``).

Every user error (bad file, bad field, bad flag) is reported as one line naming the field and
what is allowed, with exit status 2 and no traceback. The library raises errors; the CLI owns
every flag: :mod:`omni_mj.cli.parser` defines them, :mod:`omni_mj.cli.commands` runs them.
"""

from __future__ import annotations

import sys

from omni_mj.cli.commands import COMMANDS, DEMO_FILE, EXPERIMENTS_DIR
from omni_mj.cli.parser import build_parser
from omni_mj.errors import ArgumentError, ConfigError

__all__ = ["DEMO_FILE", "EXPERIMENTS_DIR", "FLAGS", "build_parser", "main"]

FLAGS = {
    "only": "--controller",
    "out": "--out",
    "backend": "--backend",
    "workers": "--workers",
    "address": "--address",
    "port": "--port",
    "batch": "--batch",
    "controller": "CONTROLLER",
    "against": "--against",
    "seeds": "--seeds",
    "all": "--all",
    "check": "--check",
    "cells": "--cells",
}
"""The option of each library argument that the CLI passes on (see ArgumentError)."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``omni-mj``; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except ArgumentError as exc:  # the library names its argument; the user typed a flag
        flag = FLAGS.get(exc.argument, exc.argument)
        print(f"omni-mj: error: {flag}: {exc}", file=sys.stderr)
        return 2
    except ConfigError as exc:
        print(f"omni-mj: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("omni-mj: interrupted", file=sys.stderr)
        return 130
