"""Compile the engine's kernels, or load them from numba's on-disk cache, before work starts.

A process pool's workers would otherwise each compile the same kernels on their first cell,
at once (concurrent first compiles of one cache can race, and each costs seconds of CPU).
:func:`warm` runs a two-period batch of every bundled compiled law (SPAC, TSMC, RBF-SMC, CTC:
their variants share the kernels) and of one law stepped from Python, in the calling process,
which compiles the kernels with the argument types the engine and the laws use and writes them
to the cache; workers started afterwards load them.
"""

from __future__ import annotations

import dataclasses
import time

from omni_mj import resources
from omni_mj.experiment import batched, config, runner
from omni_mj.experiment.config import ControllerConfig

COMPILED_LAWS = ("spac", "tsmc", "rbf_smc", "ctc")
"""The bundled laws that run as kernels (:mod:`omni_mj.controllers.kernels.laws`), in the
engine's compiled loop (:mod:`omni_mj.experiment.engine_loop`)."""
PYTHON_LAW = "pid_ff"
"""A bundled law written in numpy: its rows are stepped by the engine's Python loop, whose
glue kernels it compiles (a plugin's and the other baselines' path)."""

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
    kinds = (*COMPILED_LAWS, PYTHON_LAW)
    controllers = tuple(ControllerConfig(kind, kind, {}) for kind in kinds)
    cfg = dataclasses.replace(cfg, timing=timing)
    compiled = runner.prepare(dataclasses.replace(cfg, controllers=controllers[:-1]))
    batched.run_batched([compiled] * 2)  # the compiled loop, N > 1 …
    runner.run_controller(compiled, controllers[0])  # … and N = 1
    python = runner.prepare(dataclasses.replace(cfg, controllers=controllers[-1:]))
    batched.run_batched([python] * 2)  # the Python loop, N > 1 …
    runner.run_controller(python, controllers[-1])  # … and N = 1
    _warm = True
    return time.perf_counter() - t0
