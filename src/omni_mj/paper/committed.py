"""Where the committed numbers live, and how a check of them reports.

The report (``claims.json``, REPORT.md) and the claim map (``map.json``, MAP.md) are committed
in :func:`report_dir`; ``omni-mj reproduce --check`` and ``--map --check`` recompute them and
report their differences as a :class:`Check`, printed by :func:`print_check` with the
environments when they differ.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from omni_mj import resources
from omni_mj.fingerprint import differences, fingerprint, summary

__all__ = ["Check", "print_check", "report_dir"]


def report_dir() -> Path:
    """Where the report goes by default: ``docs/reproduction`` of the checkout this package
    runs from, else ``reproduction/`` under the current directory (an installed wheel)."""
    root = resources.checkout_root()
    return (root / "docs" if root is not None else Path.cwd()) / "reproduction"


class Check(list[str]):
    """The differences ``--check`` found (a list of lines; empty: reproduced), with the
    fingerprint the committed numbers were made in (``committed``)."""

    def __init__(self, lines: list[str], committed: dict[str, Any] | None) -> None:
        super().__init__(lines)
        self.committed = committed

    @property
    def environment(self) -> list[str]:
        """How the committed fingerprint differs from this machine's, a line per field."""
        return differences(self.committed, fingerprint())


def print_check(diffs: Check, what: str) -> None:
    """Print a check's differences (``what``: "report numbers", "map numbers"), then, when
    there are any and the environments differ, the committed fingerprint against this one."""
    for line in diffs:
        print(f"  differs: {line}")
    if not diffs:
        print(f"{what} reproduced")
        return
    print(f"{len(diffs)} {what} differ beyond their tolerances and noise floors")
    env = diffs.environment
    if env:
        print("the committed numbers were made in another environment:")
        print(f"  committed: {summary(diffs.committed)}")
        print(f"  here:      {summary(fingerprint())}")
        for line in env:
            print(f"  {line}")
