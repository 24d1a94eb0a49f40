"""Per-step compute time of each contender, measured apart from the simulation.

The cells' numbers are deterministic (same document and seed, same bits), so clock times stay
out of them. The compute time is measured here instead, in the calling process after the cells
ran, the way ``make bench`` and the report's real-time claim measure it
(:func:`omni_mj.paper.cost.time_controller`): each ``compute`` call timed on its own, on the
converging, noisy circle of :func:`omni_mj.paper.cost.make_inputs`, with the nominal robot's
derived model, at the operating point's control period. Each call's time is the thread's CPU
time (``time.thread_time_ns``), not the wall clock: on a shared machine the wall clock of a
call includes whatever the OS gave other processes meanwhile (tens of ms for a low-priority
process beside a busy one), which says nothing of the controller; on a core of its own the
two agree.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from omni_mj.bench.contenders import Contender
from omni_mj.controllers import make_controller
from omni_mj.paper.cost import make_inputs, time_controller
from omni_mj.robot.dynamics import make_nominal
from omni_mj.robot.params import Params

__all__ = ["PERIOD_S", "STEPS", "compute_times"]

PERIOD_S = 0.001
"""The control period the times are measured at and judged against [s] (the operating
point's; the suite's 2 ms condition has twice as much)."""
STEPS = 2000
"""Timed calls per contender (after a 500-call warm-up)."""


def _one(contender: Contender, inputs: Sequence[Any], steps: int) -> dict[str, Any]:
    nominal = make_nominal("derived", Params.table1())
    try:
        ctl = make_controller(contender.type, nominal, PERIOD_S, dict(contender.gains))
        us = time_controller(ctl, inputs[:steps], PERIOD_S, clock=time.thread_time_ns)
    except (Exception, SystemExit) as exc:  # a plugin's fault is its own row
        return {"error": f"{type(exc).__name__}: {exc}"}
    p50, p99 = (float(v) for v in np.percentile(us, [50, 99]))
    return {
        "p50_us": p50,
        "p99_us": p99,
        "max_us": float(np.max(us)),
        "steps": int(us.size),
        "p99_of_period": p99 / (PERIOD_S * 1e6),
    }


def compute_times(contenders: Sequence[Contender], steps: int = STEPS) -> dict[str, dict[str, Any]]:
    """Per contender label: P50, P99 and max of its per-step compute time [µs], the timed
    steps, and P99 as a fraction of :data:`PERIOD_S` (or ``error``: why it could not be
    timed)."""
    inputs = make_inputs(steps, PERIOD_S)
    return {c.label: _one(c, inputs, steps) for c in contenders}
