"""The benchmark's standard suite: trajectories × conditions × seeds, and its fast subset.

A **cell** of a scorecard is one trajectory under one condition; every contender runs it on
the same seeds. A condition is a column of the claim map (``experiments/map/claim_map.toml``),
named by its id there and built by :func:`omni_mj.paper.map.spec.condition_document` on the
map's scenario A (the nominal model is the plant's: the model known exactly) or, for the
model mismatch F → 1.5F, on its scenario B (the plant 1.5F against the nominal robot's model).
So a condition here is exactly the experiment fields the map sets for it, and a seed is the
map's scatter (start pose ± 0.1 m, m, rad; plant parameters ± 5 %) and the experiment's noise
seed, the same for every contender: comparisons are paired.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

from omni_mj.paper.map.spec import OPERATING_POINT

__all__ = [
    "CONDITIONS",
    "FAMILIES",
    "FAST",
    "FULL",
    "MAX_SEEDS",
    "MIN_SEEDS",
    "TRAJECTORIES",
    "Condition",
    "Family",
    "Suite",
]

Family = Literal["operating point", "model mismatch", "contact", "actuation", "sensing and timing"]
"""The condition families: one leaderboard table each."""
FAMILIES: tuple[Family, ...] = (
    "operating point",
    "model mismatch",
    "contact",
    "actuation",
    "sensing and timing",
)

TRAJECTORIES: dict[str, dict[str, Any]] = {
    # The paper's circle (DESIGN §6): R = 1 m at 0.5 rad/s (0.5 m/s), heading fixed.
    "circle": {"kind": "circle", "radius": 1.0, "rate": 0.5, "heading_mode": "fixed"},
    # A lemniscate through the origin: peak speed 0.57 m/s (the wheels' 5.7 rad/s stays below
    # the 1.5F plant's no-load 6.8 rad/s), its curvature changes sign.
    "figure8": {"kind": "figure8", "size": 1.0, "rate": 0.4, "heading_mode": "fixed"},
    # A straight line from the circle's start, the heading turning at 0.5 rad/s: x, y and θ
    # all move, so the coupling of translation and rotation through B(θ) is exercised.
    "spin_line": {
        "kind": "line",
        "start": [1.0, 0.0],
        "velocity": [0.0, 0.25],
        "heading_mode": "spin",
        "spin_rate": 0.5,
    },
    # The square around the circle at its speed: a 0.71 m/s velocity step at each corner,
    # which no robot can follow (the feasibility check refuses it; the cells run it anyway,
    # as the claim map's do): how a controller takes the steps is what it measures.
    "square": {"kind": "square", "size": 2.0, "speed": 0.5, "heading_mode": "fixed"},
}
"""Name → the experiment's ``[reference]`` table. Each starts at [1, 0] or the origin, within
about 0.7 m of the start pose [0.5, 0.5, 0.5]. Every smooth one is feasible under every
condition (the exact no-slip check of :mod:`omni_mj.experiment.feasibility`)."""


@dataclasses.dataclass(frozen=True)
class Condition:
    """A condition of the suite: a claim-map condition of one of the map's scenarios.

    Attributes:
        name: The scorecard's short name (``"1.5F"``).
        family: The leaderboard table it belongs to.
        scenario: The map's scenario key: ``"A"`` (model known exactly) or ``"B"`` (1.5F).
        map_condition: The map's condition id (its settings are this condition's fields).
    """

    name: str
    family: Family
    scenario: Literal["A", "B"]
    map_condition: str


CONDITIONS: tuple[Condition, ...] = (
    Condition("operating point", "operating point", "A", OPERATING_POINT),
    Condition("1.5F", "model mismatch", "B", OPERATING_POINT),
    Condition("μ = 0.6", "contact", "A", "floor friction μ = 0.6"),
    Condition("36 V", "actuation", "A", "supply [V] = 36"),
    Condition("1 mH", "actuation", "A", "motor inductance [mH] = 1"),
    Condition("noise 3×", "sensing and timing", "A", "measurement noise [× sensor] = 3"),
    Condition("delay 1 period", "sensing and timing", "A", "delay [control periods] = 1"),
    Condition("2 ms period", "sensing and timing", "A", "control period [ms] = 2"),
)
"""Every condition of the full suite, the operating point first."""

MIN_SEEDS = 9
"""The fewest seeds ``--seeds`` accepts: the fewest at which every comparison can be decided
without resting on one seed (the claim map's rule: a verdict that leaving out one seed undoes
is "undecided (one seed)"). The sign-flip test of n paired differences cannot reach 5 % below
n = 6 (2^(1−n)), so a paired verdict needs 7; the censored settling test needs 9 (8 of 9
seeds one way: two-sided exact p = 2·10/512 = 0.039)."""
MAX_SEEDS = 256
"""The most seeds ``--seeds`` accepts (a full scorecard of 256 seeds is about 16 of 16)."""


@dataclasses.dataclass(frozen=True)
class Suite:
    """What a scorecard runs.

    Attributes:
        name: ``"full"`` or ``"fast"``.
        trajectories: Keys of :data:`TRAJECTORIES`.
        conditions: The conditions, in table order.
        seeds: Seeds 0 … seeds − 1, paired across contenders.
        duration: Each run's length [s].
        settle_time: Start of the "after settling" window of the metrics [s].
    """

    name: Literal["full", "fast"]
    trajectories: tuple[str, ...]
    conditions: tuple[Condition, ...]
    seeds: int
    duration: float
    settle_time: float

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Suite:
        """The suite as :func:`dataclasses.asdict` wrote it (a result file's ``suite``)."""
        return cls(d["name"], tuple(d["trajectories"]),
                   tuple(Condition(**c) for c in d["conditions"]), int(d["seeds"]),
                   float(d["duration"]), float(d["settle_time"]))  # fmt: skip

    def with_seeds(self, seeds: int | None) -> Suite:
        """This suite on ``seeds`` seeds (None: its own)."""
        return self if seeds is None else dataclasses.replace(self, seeds=seeds)

    def describe(self) -> str:
        """One sentence: what the suite runs."""
        return (
            f"{len(self.trajectories)} trajectories × {len(self.conditions)} conditions × "
            f"{self.seeds} seeds, {self.duration:g} s runs, metrics after t = "
            f"{self.settle_time:g} s"
        )


FULL = Suite("full", tuple(TRAJECTORIES), CONDITIONS, 16, 20.0, 5.0)
"""The standard suite: the paper's 20 s runs and its 5 s settling window, 16 seeds."""
FAST = Suite("fast", ("circle", "square"), CONDITIONS[:2], MIN_SEEDS, 3.0, 1.0)
"""``--fast``: the paper's circle and the square (its first corner at 2 s) at the operating
point and under 1.5F (the paper's two scenarios), 9 seeds (the fewest that can decide), 3 s
runs with metrics after 1 s (the claim map's fast windows)."""
