"""The benchmark: ``omni-mj evaluate`` scores a controller against the others on a standard
suite (:mod:`omni_mj.bench.scorecard`), and ``omni-mj evaluate --all`` ranks every bundled
controller (:mod:`omni_mj.bench.leaderboard`).

The suite (:mod:`omni_mj.bench.suite`) is the paper's circle, a figure-8, a line with a
spinning heading and a square (velocity steps at its corners), under the claim map's
conditions around the operating point; its cells run through the sweep machinery
(:mod:`omni_mj.bench.cells`) and are judged with the claim map's statistics
(:mod:`omni_mj.bench.compare`, :mod:`omni_mj.bench.ranking`). Results are data first: a
:class:`~omni_mj.bench.scorecard.Scorecard` (or the leaderboard's dict) becomes Markdown, JSON
and figures afterwards.
"""

from __future__ import annotations

from omni_mj.bench.card import Scorecard
from omni_mj.bench.contenders import AS_PRINTED, Contender, allowed_names
from omni_mj.bench.run import CELLS_DIR
from omni_mj.bench.scorecard import evaluate, write_scorecard
from omni_mj.bench.suite import FAST, FULL, Suite

__all__ = [
    "AS_PRINTED",
    "CELLS_DIR",
    "FAST",
    "FULL",
    "Contender",
    "Scorecard",
    "Suite",
    "allowed_names",
    "evaluate",
    "write_scorecard",
]
