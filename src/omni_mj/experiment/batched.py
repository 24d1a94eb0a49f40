"""Experiments run together: every run of several prepared experiments in one batch.

:func:`run_batched` makes one row per (experiment, controller), orders the rows by controller
type so that each type's law steps a contiguous slice of rows, and runs them in one
:class:`~omni_mj.experiment.engine.Engine`, or two where some laws run in the engine's compiled
loop and others need Python every period (:func:`loops`: a Python law, the MPC say, would
otherwise take every row of the batch into the Python loop). The experiments must share the plant's
structure and timing (:func:`batch_key`); they may differ in everything else the rows carry
(plant masses, damping and friction, nominal model, gains, noise and seed, battery,
disturbances, delay, reference). Each run's :class:`~omni_mj.experiment.results.RunResult` is
the one :func:`~omni_mj.experiment.runner.run_controller` gives alone, bit for bit.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence

import numpy as np

from omni_mj.controllers import controller_class
from omni_mj.controllers.batch import BatchLaw
from omni_mj.controllers.batching import make_law
from omni_mj.controllers.contract import controller_name
from omni_mj.experiment import engine_loop
from omni_mj.experiment.budget import frame_stride
from omni_mj.experiment.config import ControllerConfig
from omni_mj.experiment.engine import Engine
from omni_mj.experiment.engine_rows import Row
from omni_mj.experiment.results import RunResult
from omni_mj.experiment.runaway import LoopLimits
from omni_mj.experiment.runner import ExperimentResult, Prepared, make_plant
from omni_mj.experiment.trace import BatchTrace, PlantFacts
from omni_mj.robot.motor import max_wheel_speed

LAYOUT_SIZES = ("nq", "nv", "nu", "na", "nbody", "ngeom", "nsensordata", "njnt", "neq", "nmocap")
"""Model sizes that must agree for runs to share a batch (mjData's layout)."""


def batchable(prepared: Prepared) -> bool:
    """Whether the experiment can run in a batch: every plant can (a MuJoCo plant in a
    ``mujoco.batch.Batch``, an ``ode`` plant in an :class:`~omni_mj.sim.ode_batch.OdeBatch`)."""
    return prepared.backend.batchable


def batch_key(prepared: Prepared) -> tuple:
    """What runs of one batch must share: the plant's backend (for ``ode``: its model, so
    that the batch evaluates its rows in one pass: :attr:`~omni_mj.experiment.plants.
    PlantBackend.batch_group`), mjData's layout, the physics step, the control steps and the
    frame stride."""
    cfg, model = prepared.config, prepared.model
    n = len(prepared.samples.time)
    stride = frame_stride(cfg.outputs.frame_rate, cfg.timing.control_period, n)
    layout = tuple(int(getattr(model, s)) for s in LAYOUT_SIZES)
    backend = prepared.backend.batch_group
    timing = (cfg.timing.physics_step, cfg.timing.substeps, cfg.timing.control_period)
    return (backend, layout, n, *timing, stride)


def _row(prepared: Prepared, ctrl: ControllerConfig) -> Row:
    cfg = prepared.config
    dist = cfg.disturbances
    model, data, plant = make_plant(prepared)
    return Row(
        model=model,
        data=data,
        plant=plant,
        limits=LoopLimits.of(model, max_wheel_speed(prepared.plant_params)),
        noise_std=dist.noise_std(),
        rng=np.random.default_rng(cfg.seed),
        delay=dist.delay_steps,
        samples=prepared.samples,
        name=controller_name(ctrl.label, ctrl.type),
    )


def run_batched(
    prepareds: Sequence[Prepared],
    nthread: int = 1,
    on_result: Callable[[int, ExperimentResult], None] | None = None,
) -> list[ExperimentResult]:
    """Run every controller of every experiment, all in one batch (in two engines where
    :func:`loops` cuts it).

    Args:
        prepareds: The experiments (equal :func:`batch_key`).
        nthread: Threads the batch steps the physics on.
        on_result: Called with (index in ``prepareds``, result) as soon as every run of an
            experiment has stopped (one that fails or diverges early is handed on while the
            others still run), so that a caller can keep it before the batch ends.

    Returns:
        One :class:`ExperimentResult` per experiment, its runs in the order of its controllers.

    Raises:
        ValueError: The experiments do not share a batch key.
    """
    if len({batch_key(p) for p in prepareds}) > 1:
        raise ValueError("run_batched: the experiments differ in plant structure or timing")
    if not all(batchable(p) for p in prepareds):
        raise ValueError("run_batched: a plant of this backend runs alone (runner.run_experiment)")
    pairs = [(e, c) for e, p in enumerate(prepareds) for c in p.config.controllers]
    types = list(dict.fromkeys(c.type for _, c in pairs))
    pairs.sort(key=lambda ec: types.index(ec[1].type))  # each law's rows are contiguous
    wall0 = time.perf_counter()
    rows = [_row(prepareds[e], c) for e, c in pairs]
    first = prepareds[0].config.timing
    laws = _laws(prepareds, pairs, types, first.control_period)
    n_steps, stride = len(prepareds[0].samples.time), batch_key(prepareds[0])[-1]
    groups = loops(rows, laws)
    traces = [BatchTrace(n_steps, len(idx), rows[0].model.nq, stride) for idx, _ in groups]
    where = {  # a row's trace, its index there and its law's slice there, and its law
        idx[local]: (tr, local, sl, law)
        for tr, (idx, group) in zip(traces, groups, strict=True)
        for sl, law in group
        for local in range(sl.start, sl.stop)
    }
    results: dict[int, ExperimentResult] = {}  # by index in prepareds, as each finishes
    waiting = [sum(e == f for f, _ in pairs) for e in range(len(prepareds))]

    def finished(stopped: list[int]) -> None:
        """Build each experiment whose last run just stopped (and hand it on)."""
        for i in stopped:
            e = pairs[i][0]
            waiting[e] -= 1
            if waiting[e] == 0:
                wall = (time.perf_counter() - wall0) / len(rows)  # a run's share of the batch
                result = _result(prepareds[e], [j for j, p in enumerate(pairs) if p[0] == e])
                for run in result.runs:
                    run.wall_time = wall
                results[e] = result
                if on_result is not None:
                    on_result(e, result)

    def _result(prepared: Prepared, mine: list[int]) -> ExperimentResult:
        runs: dict[int, RunResult] = {}  # by index in the experiment's controllers
        for i in mine:
            c, r = pairs[i][1], rows[i]
            trace, local, sl, law = where[i]
            tr = trace.row(local, r.steps, sl, list(law.diagnostics))
            facts = PlantFacts(r.model, r.plant.nominal_supply, r.plant.supply_changes, r.delay)
            result = tr.result(c.label, first.control_period, r.samples, facts)
            result.status, result.reason = r.status, r.reason
            result.traceback = r.traceback
            runs[prepared.config.controllers.index(c)] = result
        return ExperimentResult(
            prepared, [runs[k] for k in range(len(prepared.config.controllers))]
        )

    for trace, (idx, group) in zip(traces, groups, strict=True):  # rows stop by their index
        Engine([rows[i] for i in idx], group, trace, first.substeps, first.control_period,
               nthread, functools.partial(_relay, idx, finished)).run()  # fmt: skip
    return [results[e] for e in range(len(prepareds))]  # the loops stop every row


def _relay(idx: list[int], finished: Callable[[list[int]], None], local: list[int]) -> None:
    """Hand on the rows an engine over ``idx`` stopped, by their index in the batch."""
    finished([idx[j] for j in local])


def _laws(
    prepareds: Sequence[Prepared],
    pairs: list[tuple[int, ControllerConfig]],
    types: list[str],
    control_period: float,
) -> list[tuple[slice, BatchLaw]]:
    """One law per controller type over its contiguous rows of ``pairs``."""
    laws, start = [], 0
    for kind in types:
        mine = [(prepareds[e], c) for e, c in pairs if c.type == kind]
        nominals = [p.nominal for p, _ in mine]
        gains = [p.gains[c.label] for p, c in mine]
        law = make_law(controller_class(kind), nominals, control_period, gains)
        laws.append((slice(start, start + len(mine)), law))
        start += len(mine)
    return laws


def loops(
    rows: Sequence[Row], laws: Sequence[tuple[slice, BatchLaw]]
) -> list[tuple[list[int], list[tuple[slice, BatchLaw]]]]:
    """The batch's rows cut into those whose laws the engine's compiled loop can step and the
    rest (:func:`~omni_mj.experiment.engine_loop.eligible`, law by law), each part an
    engine's rows and laws: ``(the rows' indices in the batch, [(slice of those rows, law)])``
    (one part when every law falls on one side; a row gives the same numbers in either)."""
    fits = [engine_loop.eligible(rows[sl], [law]) for sl, law in laws]
    parts = []
    for side in (True, False):
        idx: list[int] = []
        group = []
        for (sl, law), fit in zip(laws, fits, strict=True):
            if fit == side:
                group.append((slice(len(idx), len(idx) + sl.stop - sl.start), law))
                idx.extend(range(sl.start, sl.stop))
        if idx:
            parts.append((idx, group))
    return parts
