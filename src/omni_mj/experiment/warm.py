"""Compile the engine's kernels, or load them from numba's on-disk cache, before work starts.

A process pool's workers would otherwise each compile the same kernels on their first cell,
at once (concurrent first compiles of one cache can race, and each costs seconds of CPU).
:func:`warm` runs a two-period batch of every bundled compiled law (SPAC, TSMC, RBF-SMC, CTC:
their variants share the kernels) in the calling process, which compiles the kernels with the
argument types the engine and the laws use and writes them to the cache; workers started
afterwards load them.
"""

from __future__ import annotations

import dataclasses
import time

from omni_mj import resources
from omni_mj.experiment import batched, config, runner
from omni_mj.experiment.config import ControllerConfig

COMPILED_LAWS = ("spac", "tsmc", "rbf_smc", "ctc")
"""The bundled laws that run as kernels (:mod:`omni_mj.controllers.kernels.laws`)."""

_warm = False


def warm() -> float:
    """Compile (or load) every kernel once per process; returns the seconds it took (0 when
    this process already did)."""
    global _warm
    if _warm:
        return 0.0
    t0 = time.perf_counter()
    cfg = config.load(resources.experiments_dir() / "paper_a_exact.toml")
    timing = dataclasses.replace(cfg.timing, duration=2 * cfg.timing.control_period)
    controllers = tuple(ControllerConfig(kind, kind, {}) for kind in COMPILED_LAWS)
    cfg = dataclasses.replace(cfg, timing=timing, controllers=controllers)
    prepared = runner.prepare(cfg)
    batched.run_batched([prepared, prepared])  # the engine's kernels with N > 1 …
    runner.run_controller(prepared, controllers[0])  # … and with N = 1
    _warm = True
    return time.perf_counter() - t0
