"""One batch of sweep cells, run where a backend puts it (:mod:`omni_mj.sweep.backends`).

:func:`run_cells` turns plain-data tasks (each cell's experiment document and ids) into cell
records: the cells that share the plant's structure and timing step together in one batch
(:func:`omni_mj.experiment.batched.run_batched`), each giving the record it gives alone, and
each record is handed on as soon as its cell is done. A controller that fails ends only its
own run (:mod:`omni_mj.controllers.contract`): the cell is recorded ``failed``, with the
tracebacks, and the batch goes on.
"""

from __future__ import annotations

import dataclasses
import queue
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from omni_mj.errors import ConfigError, InfeasibleReferenceError
from omni_mj.experiment import batched, config, perturb, pipeline, runner
from omni_mj.sweep.spec import Task
from omni_mj.sweep.version import CODE_KEY, code_version

__all__ = ["CELL_STATUSES", "Record", "run_cell", "run_cells", "streamed_cells"]

Record = dict[str, Any]
"""A cell's record, as written to ``cells/<cell_id>.json``."""


def run_cell(task: Task) -> Record:
    """Run one cell: every controller of its experiment, metrics only (no recording, no figures).

    Args:
        task: ``{"cell_id", "fingerprint", "seed", "axes", "document", "source"}`` as made by
            :meth:`omni_mj.sweep.spec.Sweep.tasks`.

    Returns:
        The cell record written to ``cells/<cell_id>.json``: the task's ids, ``code_version``
        (:func:`omni_mj.sweep.version.code_version` of the process that ran it), ``status``
        (``completed``, ``diverged``, ``failed``, ``infeasible``, ``rejected`` or
        ``interrupted``), ``reason`` (the first failed run's, else ""), ``runs`` (per
        controller label, :func:`omni_mj.experiment.pipeline.metrics_document`),
        ``tracebacks`` (per failed run's label, what its controller raised; only if any),
        ``wall_time_s`` and ``cpu_time_s``.
    """
    return run_cells([task])[0]


CELL_STATUSES = ("interrupted", "failed", "diverged")
"""A cell's status is the first of these that one of its runs has (else ``completed``)."""


def run_cells(
    tasks: list[Task], nthread: int = 1, on_record: Callable[[Record], None] | None = None
) -> list[Record]:
    """Run cells together: those that share the plant's structure and timing in one batch
    (:func:`omni_mj.experiment.batched.run_batched`), each giving the record it gives alone.

    Args:
        tasks: Cells (see :func:`run_cell`).
        nthread: Threads each batch steps its physics on.
        on_record: Called with each cell's record as soon as the cell is done (a refused cell
            at once, a batched one when its last run stops), so that a kill loses only the
            cells in flight.

    Returns:
        One record per task, in the order of ``tasks``; ``wall_time_s`` is the cell's share of
        the wall time of the group it ran in, ``cpu_time_s`` the CPU time of its preparation
        and its share of the group's (this process's, every thread: what a busy machine does
        not inflate).
    """
    records: list[Record] = [
        {**{k: t[k] for k in ("cell_id", "fingerprint", "seed", "axes")}, CODE_KEY: code_version()}
        for t in tasks
    ]
    groups: dict[tuple, list[tuple[int, runner.Prepared]]] = {}
    cpu = [0.0] * len(tasks)  # CPU time of each cell's preparation [s]
    t0 = time.perf_counter()
    cfgs = [config.parse(task["document"], task["source"]) for task in tasks]
    made = _prepare_all(cfgs, nthread)
    wall = (time.perf_counter() - t0) / max(len(tasks), 1)  # a cell's share of the setup
    for i, (cfg, (prepared, cpu[i])) in enumerate(zip(cfgs, made, strict=True)):
        if isinstance(prepared, ConfigError):  # e.g. the reference is infeasible for the plant
            exc = prepared
            status = "infeasible" if isinstance(exc, InfeasibleReferenceError) else "rejected"
            runs = {
                c.label: {"type": c.type, "status": status, "reason": str(exc)}
                for c in cfg.controllers
            }
            records[i].update(status=status, reason=str(exc), runs=runs)
            _done(records[i], wall, cpu[i], on_record)
        else:
            key = batched.batch_key(prepared) if batched.batchable(prepared) else ("alone", i)
            groups.setdefault(key, []).append((i, prepared))
    for key, members in groups.items():
        t0, c0 = time.perf_counter(), time.process_time()

        def keep(
            j: int,
            result: runner.ExperimentResult,
            members: list = members,
            t0: float = t0,
            c0: float = c0,
        ) -> None:
            i, prepared = members[j]
            records[i].update(_outcome(prepared, result))
            share = (time.process_time() - c0) / len(members)
            _done(records[i], (time.perf_counter() - t0) / len(members), cpu[i] + share, on_record)

        if key[0] == "alone" or len(members) == 1:  # the single loop: the same bits, cheaper
            prepared = members[0][1]
            keep(0, runner.run_experiment(prepared.config, prepared=prepared))
        else:
            batched.run_batched([p for _, p in members], nthread, keep)
    return records


Made = tuple[runner.Prepared | ConfigError, float]
"""A cell's setup (or why it has none) and the CPU time it took [s]."""


def _prepare_all(cfgs: list[config.ExperimentConfig], nthread: int) -> list[Made]:
    """:func:`runner.prepare` of every cell, made once per setup: cells that differ only in
    their seed and start pose (a map's seeds) share the compiled plant, the nominal model, the
    reference samples, the feasibility and the gains, none of which depends on either. The
    distinct setups are made on ``nthread`` threads (MuJoCo's compiler, most of a setup,
    releases the GIL); each is what it is alone."""
    keys = [_setup_key(cfg) for cfg in cfgs]
    first: dict[str, int] = {}
    for i, key in enumerate(keys):
        first.setdefault(key, i)
    distinct = list(first.values())
    if nthread > 1 and len(distinct) > 1:
        with ThreadPoolExecutor(min(nthread, len(distinct))) as pool:
            made = dict(zip(distinct, pool.map(lambda i: _made(cfgs[i]), distinct), strict=True))
    else:
        made = {i: _made(cfgs[i]) for i in distinct}
    out: list[Made] = []
    for i, key in enumerate(keys):
        setup, seconds = made[first[key]]
        if i != first[key]:  # the shared setup, with this cell's seed and start pose
            if isinstance(setup, ConfigError):
                setup, seconds = _made(cfgs[i])  # its own reason
            else:
                setup, seconds = (
                    dataclasses.replace(setup, config=perturb.from_environment(cfgs[i])),
                    0.0,
                )
        out.append((setup, seconds))
    return out


def _setup_key(cfg: config.ExperimentConfig) -> str:
    """What a cell's setup depends on: its configuration but the seed and the start pose (the
    dataclasses' repr names every class, a reference's kind, and every field exactly)."""
    return repr(dataclasses.replace(cfg, seed=0, initial=config.InitialConfig()))


def _made(cfg: config.ExperimentConfig) -> Made:
    """:func:`runner.prepare` of ``cfg`` (or the ConfigError that refuses it) and its CPU time
    on this thread [s]."""
    c0 = time.thread_time()
    try:
        setup: runner.Prepared | ConfigError = runner.prepare(cfg)
    except ConfigError as exc:  # e.g. the reference is infeasible for this cell's plant
        setup = exc
    return setup, time.thread_time() - c0


def _outcome(prepared: runner.Prepared, result: runner.ExperimentResult) -> Record:
    """A computed cell's status, reason, runs (their metrics) and tracebacks."""
    statuses = [r.status for r in result.runs]
    status = next((s for s in CELL_STATUSES if s in statuses), "completed")
    failed = [r for r in result.runs if r.status == "failed"]
    metrics = pipeline.experiment_metrics(prepared.config, result.runs, prepared.gains)
    outcome: dict[str, Any] = {"status": status, "reason": failed[0].reason if failed else ""}
    outcome["runs"] = pipeline.metrics_document(metrics)
    tracebacks = {r.controller: r.traceback for r in failed if r.traceback}
    return outcome | ({"tracebacks": tracebacks} if tracebacks else {})


def _done(
    record: Record, wall: float, cpu: float, on_record: Callable[[Record], None] | None
) -> None:
    record["wall_time_s"], record["cpu_time_s"] = wall, cpu
    if on_record is not None:
        on_record(record)


def streamed_cells(tasks: list[Task], nthread: int = 1) -> Iterator[Record]:
    """:func:`run_cells` as an iterator of records, each yielded as soon as its cell is done
    (what a Ray task streams back)."""
    records: queue.Queue = queue.Queue()
    end = object()

    def work() -> None:
        try:
            run_cells(tasks, nthread, records.put)
        except BaseException as exc:  # handed to the consumer, which raises it
            records.put(exc)
        finally:
            records.put(end)

    threading.Thread(target=work, name="omni-mj-cells", daemon=True).start()
    while (item := records.get()) is not end:
        if isinstance(item, BaseException):
            raise item
        yield item
