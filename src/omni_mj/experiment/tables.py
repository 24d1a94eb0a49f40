"""Reading a TOML table field by field, with one clear error per bad field.

Shared by experiment files (:mod:`omni_mj.experiment.config`) and sweep files
(:mod:`omni_mj.sweep.spec`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from omni_mj.errors import ConfigError, check_finite, check_positive


class Table:
    """A TOML table being read: tracks the keys used so that leftovers are reported."""

    def __init__(self, data: Any, path: str) -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(f"{path} must be a table, got {type(data).__name__}")
        self.data, self.path, self.used = dict(data), path, set()

    def get(self, key: str, default: Any = None) -> Any:
        self.used.add(key)
        return self.data.get(key, default)

    def has(self, key: str) -> bool:
        return key in self.data

    def finish(self, allowed: list[str] | None = None) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            keys = sorted(allowed or self.used)
            raise ConfigError(f"{self.path}: unknown key {unknown[0]!r}; allowed keys: {keys}")

    def positive(self, key: str, default: Any, *, allow_zero: bool = False) -> float:
        return check_positive(f"{self.path}.{key}", self.get(key, default), allow_zero=allow_zero)

    def number(self, key: str, default: Any) -> float:
        return check_finite(f"{self.path}.{key}", self.get(key, default))

    def choice(self, key: str, default: str, allowed: tuple[str, ...]) -> str:
        value = self.get(key, default)
        if value not in allowed:
            raise ConfigError(f"{self.path}.{key} must be one of {list(allowed)}, got {value!r}")
        return value

    def boolean(self, key: str, default: bool) -> bool:
        value = self.get(key, default)
        if not isinstance(value, bool):
            raise ConfigError(f"{self.path}.{key} must be true or false, got {value!r}")
        return value

    def vector(self, key: str, default: Any, n: int) -> tuple[float, ...]:
        value = self.get(key, default)
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise ConfigError(
                f"{self.path}.{key} must be a list of {n} finite numbers, got {value!r}"
            )
        return tuple(check_finite(f"{self.path}.{key}[{i}]", v) for i, v in enumerate(value))
