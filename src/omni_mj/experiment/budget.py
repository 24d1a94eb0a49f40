"""How much storage a run preallocates, checked before anything is allocated.

The runner preallocates every per-step signal of a run (:class:`omni_mj.experiment.runner`'s
recorder) so that its memory is fixed before the loop starts. A huge ``timing.duration`` (or a
tiny ``timing.control_period``) would otherwise end in numpy's allocation error; this module
says so first, with the number and what to change. ``check`` and ``run`` both call it.
"""

from __future__ import annotations

import math

from omni_mj.errors import ConfigError
from omni_mj.experiment.config import ExperimentConfig

MAX_RUN_BYTES = 4 * 1024**3
"""Upper bound on the storage one controller's run may preallocate [bytes] (4 GiB: a one-hour
run at a 1 ms control period needs about 2 GB)."""

STEP_SIGNALS = 1 + 5 * 3 + 6 * 4 + 3
"""Floats the recorder keeps per control step: t; q, q̇, q_d, q̇_d, q̈_d (3 each); wheel speed,
voltage, torque, current, slip, wheel contact (4 each); compute time, supply voltage, tilt."""

DIAGNOSTIC_SIGNALS = 32
"""Upper bound on the diagnostic values a controller reports per step (the shipped ones: 24–30)."""

BYTES_PER_VALUE = 8  # float64


def frame_stride(frame_rate: float, control_period: float, n_steps: int) -> int:
    """Control steps between two recorded qpos frames (≥ 1; never more than the run has)."""
    per_frame = 1.0 / (frame_rate * control_period)  # may be inf for a vanishing frame rate
    return max(1, round(min(per_frame, n_steps + 1.0)))


def run_storage_bytes(cfg: ExperimentConfig, nq: int) -> float:
    """Storage one controller's run preallocates [bytes] (a float: it may exceed any int64).

    Args:
        cfg: The experiment.
        nq: Generalized-position size of the plant model (``model.nq``; a qpos frame holds it
            and its time).
    """
    steps = cfg.timing.duration / cfg.timing.control_period
    if not math.isfinite(steps):
        return math.inf
    n = round(steps)
    frames = n // frame_stride(cfg.outputs.frame_rate, cfg.timing.control_period, n) + 1
    return float(BYTES_PER_VALUE * (n * (STEP_SIGNALS + DIAGNOSTIC_SIGNALS) + frames * (nq + 1)))


def check_run_storage(cfg: ExperimentConfig, nq: int) -> None:
    """Refuse a run whose storage would exceed :data:`MAX_RUN_BYTES`, before allocating it.

    Raises:
        ConfigError: Naming ``timing.duration``, ``timing.control_period`` and
            ``outputs.frame_rate`` with the number of steps and bytes.
    """
    need = run_storage_bytes(cfg, nq)
    if need <= MAX_RUN_BYTES:
        return
    t = cfg.timing
    steps = t.duration / t.control_period
    raise ConfigError(
        f"timing.duration = {t.duration:g} s at timing.control_period = {t.control_period:g} s "
        f"is {steps:.3g} control steps: a run would preallocate {need / 1e9:.3g} GB (every "
        "signal at every step, and qpos frames at outputs.frame_rate = "
        f"{cfg.outputs.frame_rate:g}/s), "
        f"more than the limit of {MAX_RUN_BYTES / 1e9:.3g} GB; shorten timing.duration, "
        "lengthen timing.control_period or lower outputs.frame_rate"
    )
