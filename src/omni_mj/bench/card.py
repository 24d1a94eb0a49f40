"""A scorecard as data: what ``omni-mj evaluate`` found (:mod:`omni_mj.bench.scorecard` makes
it; :mod:`omni_mj.bench.render` and :mod:`omni_mj.bench.figures` draw it)."""

from __future__ import annotations

import dataclasses
from typing import Any

from omni_mj.bench.contenders import Contender
from omni_mj.bench.suite import Suite
from omni_mj.experiment import storage
from omni_mj.fingerprint import Fingerprint

__all__ = ["Scorecard"]


@dataclasses.dataclass(frozen=True)
class Scorecard:
    """A scorecard: what ran, every contender's cells, and the comparisons.

    Attributes:
        controller: The controller scored.
        against: What it is compared with (it may be among them: a self-comparison).
        suite: The suite run.
        summaries: label → trajectory → condition → :func:`~omni_mj.bench.summary.
            summarize_cell`.
        comparisons: One per other contender × trajectory × condition × comparison:
            ``against``, ``trajectory``, ``condition``, ``comparison`` and the judged numbers
            (``verdict`` after Benjamini–Hochberg over them all, ``unadjusted``, ...).
        timing: label → :func:`~omni_mj.bench.timing.compute_times`'s entry.
        run: How the cells ran: counts, times, the failed runs, the full suite's estimate.
        fingerprint: The environment (:func:`omni_mj.fingerprint.fingerprint`).
    """

    controller: Contender
    against: tuple[Contender, ...]
    suite: Suite
    summaries: dict[str, dict[str, dict[str, dict[str, Any]]]]
    comparisons: list[dict[str, Any]]
    timing: dict[str, dict[str, Any]]
    run: dict[str, Any]
    fingerprint: Fingerprint

    @property
    def contenders(self) -> tuple[Contender, ...]:
        """The controller, then every other contender once."""
        return (self.controller, *(c for c in self.against if c is not self.controller))

    def exit_status(self) -> int:
        """1 when a run broke its controller's contract or a cell was refused, else 0 (a run
        that diverged or lost the path is a result: it counts as a failure in the tables)."""
        return 1 if self.run["faults"] else 0

    def as_dict(self) -> dict[str, Any]:
        """``scorecard.json``."""
        return storage.jsonable(
            {
                "controller": dataclasses.asdict(self.controller),
                "against": [dataclasses.asdict(c) for c in self.against],
                "suite": dataclasses.asdict(self.suite),
                "summaries": self.summaries,
                "comparisons": self.comparisons,
                "timing": self.timing,
                "run": self.run,
                "fingerprint": self.fingerprint,
            }
        )
