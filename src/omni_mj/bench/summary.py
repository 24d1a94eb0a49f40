"""One contender's numbers in one cell of a suite (a trajectory under a condition), over seeds.

Each metric is a :class:`~omni_mj.experiment.metrics.RunMetrics` field of the cells' records;
its summary is the median and the quartiles over the seeds whose run completed (a run that
stopped early has no comparable tracking numbers: it counts as a failure instead). Settling is
a censored outcome (:mod:`omni_mj.paper.stats.settling`): how many seeds settle within the run, and
the median time with "never" as the longest. A seed **fails** when its run did not complete
(diverged, failed, or its cell was refused) or lost the path (:data:`LOST_PATH`); the failure
rate comes with its exact Clopper–Pearson interval.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from omni_mj.paper.stats.exact import clopper_pearson

__all__ = [
    "LOST_PATH",
    "METRICS",
    "Metric",
    "failed",
    "metric_value",
    "summarize_cell",
]

LOST_PATH = 0.5
"""Max ‖e_xy‖ for t ≥ settle [m] at which a run has lost the path: the claim map's §IV.B
threshold (half the circle's radius)."""


@dataclasses.dataclass(frozen=True)
class Metric:
    """A summarized metric: its ``RunMetrics`` field, how it is shown, and its unit.

    Attributes:
        key: The scorecard's name of it.
        field: The ``RunMetrics`` field.
        title: Column title.
        unit: The unit shown, after ``scale``.
        scale: Shown value = scale × value.
        components: For a per-axis field, the axes summed (x and y of T).
    """

    key: str
    field: str
    title: str
    unit: str
    scale: float = 1.0
    components: tuple[int, ...] = ()


METRICS = (
    Metric("rmse", "position_rmse_after_settle", "RMSE", "mm", 1e3),
    Metric("max_error", "position_max_error_after_settle", "max ‖e‖", "mm", 1e3),
    Metric("iae", "iae", "IAE (whole run)", "mm·s", 1e3),
    Metric("saturation", "saturation_fraction_after_settle", "saturated", "%", 100.0),
    Metric("chatter_v", "chattering_v_hp_rms", "V RMS > 5 Hz", "V"),
    Metric("chatter_t", "chattering_T_hp_rms", "T_xy RMS > 5 Hz", "N", 1.0, (0, 1)),
    Metric("off_floor", "wheel_off_floor_fraction_after_settle", "wheel off floor", "%", 100.0),
    Metric("slip", "slip_fraction_after_settle", "slipping", "%", 100.0),
)
"""The scorecard's metric columns ("after settling" windows unless the title says otherwise;
the chattering amplitudes are of the applied inputs, high-passed at 5 Hz)."""


def metric_value(run: Mapping[str, Any], field: str, components: Sequence[int] = ()) -> float:
    """A run's metric (a per-axis one summed over ``components``); NaN if undefined."""
    value = run.get(field)
    if isinstance(value, list):
        parts = [value[i] for i in components] if components else value
        if any(not isinstance(p, (int, float)) for p in parts):
            return math.nan
        value = float(sum(parts))
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return math.nan
    return float(value)


def failed(run: Mapping[str, Any]) -> bool:
    """The run did not complete, or lost the path (max ‖e‖ ≥ :data:`LOST_PATH` after settling,
    or undefined)."""
    if run.get("status") != "completed":
        return True
    worst = metric_value(run, "position_max_error_after_settle")
    return not (worst < LOST_PATH)


def _quartiles(values: np.ndarray) -> dict[str, float | None]:
    ok = values[np.isfinite(values)]
    if not ok.size:
        return {"median": None, "q1": None, "q3": None, "n": 0}
    q1, med, q3 = np.percentile(ok, [25, 50, 75])
    return {"median": float(med), "q1": float(q1), "q3": float(q3), "n": int(ok.size)}


def _settling(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Seeds that settle (within the 5 cm band, to the run's end) and the censored median."""
    times = np.array(
        [
            metric_value(r, "convergence_time") if r.get("status") == "completed" else math.nan
            for r in runs
        ]
    )
    settled = np.isfinite(times)
    ordered = np.sort(np.where(settled, times, np.inf))
    median = float(ordered[(len(ordered) - 1) // 2]) if len(ordered) else math.inf
    return {
        "settled": int(settled.sum()),
        "n": len(runs),
        "median_s": median if math.isfinite(median) else None,
    }


def summarize_cell(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """A contender's summary over the seeds of one cell.

    Args:
        runs: Per seed, the run's metrics document (the cell record's ``runs[label]``).

    Returns:
        ``metrics`` (per :data:`METRICS` key: median, quartiles and the completed seeds),
        ``settling`` (seeds that settle, the censored median [s]: None for "never"),
        ``failures`` (k of n, the exact interval, and the statuses that are not completed).
    """
    completed = [r for r in runs if r.get("status") == "completed"]
    metrics = {
        m.key: _quartiles(np.array([metric_value(r, m.field, m.components) for r in completed]))
        for m in METRICS
    }
    fails = [failed(r) for r in runs]
    k, n = sum(fails), len(runs)
    statuses = sorted({str(r.get("status")) for r in runs} - {"completed"})
    reasons = sorted({str(r.get("reason")) for r in runs if r.get("status") == "failed"})
    return {
        "metrics": metrics,
        "settling": _settling(runs),
        "failures": {
            "k": k,
            "n": n,
            "interval": list(clopper_pearson(k, n)) if n else [None, None],
            "lost_path": sum(
                f and r.get("status") == "completed" for f, r in zip(fails, runs, strict=True)
            ),
            "statuses": statuses,
            "reasons": reasons[:3],
        },
    }
