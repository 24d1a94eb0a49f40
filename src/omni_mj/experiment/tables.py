"""Reading TOML input files and their tables field by field, with one clear error per bad field.

Shared by experiment files (:mod:`omni_mj.experiment.config`) and sweep files
(:mod:`omni_mj.sweep.spec`). :func:`read_toml` refuses what is not a regular file (saying what
it is), files over :data:`MAX_FILE_BYTES`, and documents nested deeper than
:data:`omni_mj.checks.MAX_DEPTH`; :class:`Table` reads one table and reports unused keys. The
value checks themselves are :mod:`omni_mj.checks`.
"""

from __future__ import annotations

import stat
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar, overload

from omni_mj import checks
from omni_mj.errors import ConfigError

S = TypeVar("S", bound=str)
"""One of the allowed values of a choice (a Literal)."""

MAX_FILE_BYTES = 1 << 20
"""Largest input file read [bytes] (1 MiB; the shipped experiment files are ~2 kB)."""

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISSOCK, "a socket"),
)


def file_problem(path: Path) -> str:
    """Why ``path`` cannot be an input file ("it does not exist", "it is a directory, ..."), or
    "" if it is a regular file (symbolic links followed)."""
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        return "it does not exist"
    except OSError as exc:
        return exc.strerror or str(exc)
    for test, kind in _KINDS:
        if test(mode):
            return f"it is {kind}, not a regular file"
    return "" if stat.S_ISREG(mode) else "it is not a regular file"


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Read and parse the TOML file ``path``; ``what`` names it in messages ("sweep file").

    Never reads more than :data:`MAX_FILE_BYTES` + 1 bytes, so a device such as ``/dev/zero``
    given by mistake is refused, not read forever.

    Raises:
        ConfigError: ``"cannot read <what> <path>: it is a directory, not a regular file"`` (or
            missing, a device, unreadable, not UTF-8), over the size limit, not valid TOML, or
            nested too deeply.
    """
    path = Path(path)
    problem = file_problem(path)
    if problem:
        raise ConfigError(f"cannot read {what} {path}: {problem}")
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        size = max(path.stat().st_size, len(raw))
        raise ConfigError(
            f"{what} {path} is {size} bytes, over the limit of {MAX_FILE_BYTES} bytes (1 MiB) "
            "for input files"
        )
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"cannot read {what} {path}: not UTF-8 text ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None
    except RecursionError:  # tomllib recurses once per level: far deeper than MAX_DEPTH
        raise checks.too_deep(f"{what} {path}") from None
    checks.nesting(f"{what} {path}", data)
    return data


class Table:
    """A TOML table being read: tracks the keys used so that leftovers are reported."""

    def __init__(self, data: object, path: str) -> None:
        self.data, self.path = dict(checks.table(path, data)), path
        self.used: set[str] = set()

    def get(self, key: str, default: object = None) -> Any:
        """The value of ``key`` (``default`` if absent) as the file gives it, marked as used:
        any TOML value, which the caller checks (:mod:`omni_mj.checks`)."""
        self.used.add(key)
        return self.data.get(key, default)

    def has(self, key: str) -> bool:
        return key in self.data

    def finish(self, allowed: list[str] | None = None) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            keys = sorted(allowed or self.used)
            raise ConfigError(f"{self.path}: unknown key {unknown[0]!r}; allowed keys: {keys}")

    def unused_by(
        self,
        kind_key: str,
        kind: str,
        users: Mapping[str, tuple[str, ...]],
        keys: list[str] | None = None,
    ) -> None:
        """Refuse a key given although the table's ``kind_key`` = ``kind`` does not use it.

        Args:
            kind_key: The key that selects the kind (``"kind"``, ``"heading_mode"``).
            kind: Its value in this table.
            users: For each kind-specific key, the kinds that use it.
            keys: The keys this kind has, listed in the message (None: not listed).

        Raises:
            ConfigError: ``"<path>.<key> is only used with <kind_key> = 'a' or 'b', got
                <kind_key> '<kind>'"``, then ``" (the keys of <kind_key> '<kind>': [...])"``
                when ``keys`` is given.
        """
        for key, kinds in users.items():
            if self.has(key) and kind not in kinds:
                allowed = " or ".join(repr(k) for k in kinds)
                listed = "" if keys is None else f" (the keys of {kind_key} {kind!r}: {keys})"
                raise ConfigError(
                    f"{self.path}.{key} is only used with {kind_key} = {allowed}, "
                    f"got {kind_key} {kind!r}{listed}"
                )

    def positive(self, key: str, default: float | None, *, allow_zero: bool = False) -> float:
        return checks.positive(f"{self.path}.{key}", self.get(key, default), allow_zero=allow_zero)

    def number(self, key: str, default: float | None) -> float:
        return checks.finite(f"{self.path}.{key}", self.get(key, default))

    def whole(self, key: str, default: int, *, minimum: int = 0) -> int:
        return checks.whole(f"{self.path}.{key}", self.get(key, default), minimum=minimum)

    def choice(self, key: str, default: S, allowed: tuple[S, ...]) -> S:
        return checks.choice(f"{self.path}.{key}", self.get(key, default), allowed)

    def boolean(self, key: str, default: bool) -> bool:
        return checks.boolean(f"{self.path}.{key}", self.get(key, default))

    @overload
    def vector(self, key: str, default: object, n: Literal[2]) -> tuple[float, float]: ...
    @overload
    def vector(self, key: str, default: object, n: Literal[3]) -> tuple[float, float, float]: ...
    @overload
    def vector(self, key: str, default: object, n: int) -> tuple[float, ...]: ...
    def vector(self, key: str, default: object, n: int) -> tuple[float, ...]:
        return checks.vector(f"{self.path}.{key}", self.get(key, default), n)
