"""The report's numbers (``claims.json``) as the verdict rules read them: typed.

A scenario of ``claims.json`` holds one entry per controller label (some of the fields of
:meth:`~omni_mj.experiment.metrics.RunMetrics.as_dict`, the medians of the perturbed runs) and,
under keys that start with ``_``, what the runs were made with. :class:`Scenario` reads the
entries as :class:`~omni_mj.experiment.metrics.RunMetrics` and keeps, of the rest, what the
rules and their sentences quote; :class:`Numbers` holds the scenarios beside the documents the
rules read as they are (the drift run, the validation, the timing, the claim map's ladder).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from omni_mj.experiment.metric_fields import float_value
from omni_mj.experiment.metrics import RunMetrics
from omni_mj.robot.params import Params

__all__ = ["Numbers", "Scenario"]


@dataclass(frozen=True)
class Scenario:
    """One scenario's numbers: each controller's metrics and the scenario's setting."""

    runs: Mapping[str, RunMetrics]
    """label → its metrics (the printed controllers and the named variants)."""
    settle_time: float
    """Start of the "after settling" window [s]."""
    duration: float
    """Length of a run [s]."""
    control_period: float
    """The control period [s]."""
    plant: Params
    """The plant's parameters (``Vs`` = ∞: no voltage limit, the paper's own world; JSON writes
    it as null)."""
    traction_limit: float
    """Traction limit of the wheel closest to slipping, μ N_k [N] (NaN: not in the numbers)."""
    uncertainty: tuple[float, ...]
    """The largest magnitude of ΔD q̈_d + ΔC q̇_d along the reference per axis (x, y, θ) [N, N,
    N m] (``()``: not in the numbers)."""

    @classmethod
    def from_json(cls, scenario: Mapping[str, Any]) -> Scenario:
        """A scenario of ``claims.json`` (``_setup`` and ``_params`` required; the rest may be
        missing from numbers written before it existed).

        Raises:
            ConfigError: An entry that is not a :class:`RunMetrics` document.
        """
        setup, timing = scenario["_setup"], scenario["_setup"]["timing"]
        feasibility, plant = scenario.get("_feasibility", {}), scenario["_params"]["plant"]
        return cls(
            runs={
                label: RunMetrics.from_dict(entry)
                for label, entry in scenario.items()
                if not label.startswith("_")
            },
            settle_time=float_value("_setup.settle_time", setup["settle_time"]),
            duration=float_value("_setup.timing.duration", timing["duration"]),
            control_period=float_value("_setup.timing.control_period", timing["control_period"]),
            plant=Params(**{**plant, "Vs": math.inf if plant["Vs"] is None else plant["Vs"]}),
            traction_limit=float_value("traction_limit", feasibility.get("traction_limit")),
            uncertainty=tuple(
                float_value("_uncertainty", v) for v in scenario.get("_uncertainty", [])
            ),
        )


@dataclass(frozen=True)
class Numbers:
    """What the verdict rules read of the report's numbers."""

    scenarios: Mapping[str, Scenario]
    """``"A"``, ``"B"`` → the scenario."""
    drift: Mapping[str, Mapping[str, object]]
    """The drift run per label: ``t_half``, ``t_end``, ``phi_hat_at_60s``, ``phi_hat_final``,
    ``growth_last_half``, ``position_rmse_after_settle`` (empty: no drift run)."""
    validation: Mapping[str, Any]
    """The nominal models against MuJoCo (:mod:`omni_mj.paper.validation.models`' document)."""
    cost: Mapping[str, Mapping[str, object]]
    """The controllers timed apart from the simulation: label → ``median_us``, ``p90_us``."""
    ladder: list[dict[str, Any]]
    """The claim map's ladder evidence
    (:func:`~omni_mj.paper.report.ladder_evidence.ladder_evidence`; empty: no map)."""

    @classmethod
    def from_json(cls, numbers: Mapping[str, Any]) -> Numbers:
        """The numbers of ``claims.json`` (``scenarios``, ``validation`` and ``cost`` required).

        Raises:
            ConfigError: A controller's entry that is not a :class:`RunMetrics` document.
        """
        return cls(
            scenarios={k: Scenario.from_json(s) for k, s in numbers["scenarios"].items()},
            drift=numbers.get("drift", {}),
            validation=numbers["validation"],
            cost=numbers["cost"],
            ladder=numbers.get("map_ladder") or [],
        )
