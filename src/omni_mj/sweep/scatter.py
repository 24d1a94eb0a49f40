"""Scatter of a sweep's cells: the start pose and the plant's parameters, drawn from the seed.

A sweep file's optional ``[scatter]`` table (see :mod:`omni_mj.sweep.spec`)::

    [scatter]
    pose = [0.1, 0.1, 0.1]    # ± m, m, rad added to initial.q
    params = 0.05             # ± fraction: each of the four plant scales × (1 + u)
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from omni_mj import checks
from omni_mj.errors import ConfigError
from omni_mj.experiment import config
from omni_mj.experiment.tables import Table
from omni_mj.sim.plant import variant as plant_variant

__all__ = ["SCATTER_STREAM", "UNCERTAINTY_FIELDS", "Scatter", "scatter_from_table"]

UNCERTAINTY_FIELDS = (
    "base_mass_scale",
    "wheel_mass_scale",
    "armature_scale",
    "axle_friction_scale",
)
"""The plant fields of the paper's F → kF (DESIGN §6), scattered by ``params``."""
SCATTER_STREAM = 0x5CA7
"""First word of the scatter Generator's seed, ``[SCATTER_STREAM, seed]``: a stream apart from
the measurement noise's (which the runner seeds with ``seed`` alone)."""
MAX_SCATTER_POSE = (1.0, 1.0, math.pi)
"""Largest pose scatter half-widths [m, m, rad]."""
MAX_SCATTER_PARAMS = 0.5
"""Largest relative parameter scatter (a scale must stay > 0)."""


@dataclasses.dataclass(frozen=True)
class Scatter:
    """Initial-pose and plant-parameter scatter, drawn from the seed alone.

    Every seed draws, from ``numpy.random.default_rng([SCATTER_STREAM, seed])`` and in this
    order, three uniforms u ∈ [−1, 1] for the pose (``initial.q += pose · u``) and four for the
    plant (``plant.<f>_scale *= 1 + params · u`` for f in base_mass, wheel_mass, armature,
    axle_friction). The draws do not depend on the cell's axis values, so a seed is the same
    scatter in every cell and for every controller of a cell: comparisons are paired (and
    conditions see common random numbers). Zero widths still draw, so the stream stays aligned.

    Attributes:
        pose: Half-widths [m, m, rad] of the start-pose scatter (each ≥ 0).
        params: Relative half-width of the parameter scatter (0 ≤ params ≤ 0.5).
    """

    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    params: float = 0.0

    def __post_init__(self) -> None:
        pose = checks.vector("scatter.pose", self.pose, 3)
        for value, limit in zip(pose, MAX_SCATTER_POSE, strict=True):
            if not 0 <= value <= limit:
                raise ConfigError(
                    f"scatter.pose half-widths must be within [0, {list(MAX_SCATTER_POSE)}] "
                    f"(m, m, rad), got {list(pose)}"
                )
        params = checks.nonnegative("scatter.params", self.params)
        if params > MAX_SCATTER_PARAMS:
            raise ConfigError(
                f"scatter.params must be ≤ {MAX_SCATTER_PARAMS:g} (a relative half-width), "
                f"got {params}"
            )
        object.__setattr__(self, "pose", pose)
        object.__setattr__(self, "params", params)

    def apply(self, doc: dict[str, Any], seed: int) -> None:
        """Draw this seed's scatter and write it into the experiment document ``doc``."""
        rng = np.random.default_rng([SCATTER_STREAM, seed])
        u_pose, u_params = rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.0, 1.0, 4)
        initial = doc.setdefault("initial", {})
        q0 = initial.get("q", list(config.InitialConfig.q))
        initial["q"] = [float(q + w * u) for q, w, u in zip(q0, self.pose, u_pose, strict=True)]
        plant = doc.setdefault("plant", {})
        preset = plant.get("variant", "nominal")  # its scales where the document sets none
        base = plant_variant(preset, **{f: plant[f] for f in UNCERTAINTY_FIELDS if f in plant})
        for field, u in zip(UNCERTAINTY_FIELDS, u_params, strict=True):
            plant[field] = float(getattr(base, field) * (1.0 + self.params * u))


def scatter_from_table(value: object) -> Scatter | None:
    """The sweep file's ``[scatter]`` table (None when absent)."""
    if value is None:
        return None
    t = Table(value, "scatter")
    out = Scatter(t.vector("pose", (0.0, 0.0, 0.0), 3), t.number("params", 0.0))
    t.finish()
    return out
