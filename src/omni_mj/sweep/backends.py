"""Where sweep cells run: in this process, on a local process pool, or on a Ray cluster.

Every backend runs the same task function, :func:`run_cell`, on a plain-data task (the cell's
experiment document and ids), so the same cell gives the same metrics wherever it runs. Results
come back to the calling process, which writes each cell file as soon as it arrives.

Ray is optional and imported only when asked for. With ``--address`` the cells go to that
cluster (omni_mj must be installed on its nodes); an already initialised Ray session is used as
it is; otherwise a local instance is started for the sweep and stopped after it, loopback-only:
no dashboard, and Ray made to pick 127.0.0.1 as the node address (see :func:`_loopback_only`),
so every server it starts listens on localhost alone; it is checked before any task is sent.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from omni_mj.errors import ArgumentError, ConfigError, InfeasibleReferenceError
from omni_mj.experiment import config, pipeline, runner
from omni_mj.sweep.spec import Task

BACKENDS = ("process", "ray")
RAY_MISSING = "backend 'ray' needs the optional dependency: pip install 'omni_mj[ray]'"
RAY_LOOPBACK_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
"""``0``: Ray uses the loopback address as the node address (its single-machine mode)."""

Record = dict[str, Any]


def cpu_count() -> int:
    """Cores this process may run on (the affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return os.cpu_count() or 1


def run_cell(task: Task) -> Record:
    """Run one cell: every controller of its experiment, metrics only (no recording, no figures).

    Args:
        task: ``{"cell_id", "fingerprint", "seed", "axes", "document", "source"}`` as made by
            :meth:`omni_mj.sweep.spec.Sweep.tasks`.

    Returns:
        The cell record written to ``cells/<cell_id>.json``: the task's ids, ``status``
        (``completed``, ``diverged``, ``infeasible``, ``rejected`` or ``interrupted``),
        ``reason``, ``runs`` (per controller label,
        :func:`omni_mj.experiment.pipeline.metrics_document`) and ``wall_time_s``.
    """
    t0 = time.perf_counter()
    cfg = config.parse(task["document"], task["source"])
    record = {k: task[k] for k in ("cell_id", "fingerprint", "seed", "axes")}
    try:
        result = runner.run_experiment(cfg)
    except ConfigError as exc:  # e.g. the reference is infeasible for this cell's plant
        status = "infeasible" if isinstance(exc, InfeasibleReferenceError) else "rejected"
        runs = {
            c.label: {"type": c.type, "status": status, "reason": str(exc)} for c in cfg.controllers
        }
        record.update(status=status, reason=str(exc), runs=runs)
    else:
        statuses = [r.status for r in result.runs]
        status = next((s for s in ("interrupted", "diverged") if s in statuses), "completed")
        metrics = pipeline.experiment_metrics(cfg, result.runs, result.prepared.gains)
        record.update(status=status, reason="", runs=pipeline.metrics_document(metrics))
    record["wall_time_s"] = time.perf_counter() - t0
    return record


def execute(
    tasks: list[Task],
    on_done: Callable[[Record], None],
    *,
    backend: str = "process",
    workers: int | None = None,
    address: str | None = None,
) -> None:
    """Run ``tasks`` and call ``on_done`` with each record, in order of completion.

    Args:
        tasks: Cells to run.
        on_done: Called in this process with each finished cell's record.
        backend: ``process`` (local pool; one worker runs in this process) or ``ray``.
        workers: Parallel workers; default all local cores (``ray`` with an address: no limit
            beyond the cluster's own).
        address: Ray cluster address (``ray`` only); default: start a local instance.

    Raises:
        ConfigError: Unknown backend, bad worker count, an address without ``ray``, or ray missing.
    """
    check_options(backend, workers, address)
    if not tasks:
        return
    if backend == "ray":
        _run_ray(tasks, on_done, workers, address)
    else:
        _run_process(tasks, on_done, min(workers or cpu_count(), len(tasks)))


def check_options(backend: str, workers: int | None, address: str | None) -> None:
    """Raise ArgumentError (naming the argument) for a bad backend, worker count or address."""
    if backend not in BACKENDS:
        raise ArgumentError(
            "backend", f"unknown backend {backend!r}; backends: {', '.join(BACKENDS)}"
        )
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ArgumentError(
            "workers", f"the worker count must be a whole number ≥ 1, got {workers!r}"
        )
    if address is not None and backend != "ray":
        raise ArgumentError(
            "address", f"a cluster address is only used by the ray backend, not by {backend!r}"
        )


def _finish(record: Record, on_done: Callable[[Record], None]) -> None:
    if record["status"] == "interrupted":  # Ctrl-C inside a run: do not keep a partial cell
        raise KeyboardInterrupt
    on_done(record)


def _ignore_sigint() -> None:
    """Pool workers leave Ctrl-C to the parent, which cancels the sweep."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_process(tasks: list[Task], on_done: Callable[[Record], None], workers: int) -> None:
    if workers == 1:
        for task in tasks:
            _finish(run_cell(task), on_done)
        return
    # Fresh interpreters (forkserver or spawn), never a fork of a process holding MuJoCo state.
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    pool = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context(method),
        initializer=_ignore_sigint,
    )
    try:
        for future in as_completed([pool.submit(run_cell, task) for task in tasks]):
            _finish(future.result(), on_done)
    except (
        BaseException
    ):  # Ctrl-C or a failed cell: stop the workers now (cells in flight are lost)
        _terminate(pool)
        raise
    pool.shutdown()


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Kill the pool's workers, then shut it down (``terminate_workers`` from Python 3.14)."""
    if hasattr(pool, "terminate_workers"):
        pool.terminate_workers()
        return
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ConfigError(RAY_MISSING) from None
    return ray


@contextlib.contextmanager
def _loopback_only(ray: Any) -> Iterator[None]:
    """Make a local Ray instance pick 127.0.0.1 as its node address (servers on loopback only).

    Ray reads ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER`` once, at import, into
    ``ray._private.ray_constants.ENABLE_RAY_CLUSTER``; both are set for the instance's lifetime
    (the variable for the processes it starts, the constant in case ray was imported already).
    """
    constants = getattr(getattr(ray, "_private", None), "ray_constants", None)
    saved_env = os.environ.get(RAY_LOOPBACK_ENV)
    saved_flag = getattr(constants, "ENABLE_RAY_CLUSTER", None)
    os.environ[RAY_LOOPBACK_ENV] = "0"
    if saved_flag is not None:
        constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        if saved_env is None:
            os.environ.pop(RAY_LOOPBACK_ENV, None)
        else:
            os.environ[RAY_LOOPBACK_ENV] = saved_env
        if saved_flag is not None:
            constants.ENABLE_RAY_CLUSTER = saved_flag


def _run_ray(
    tasks: list[Task], on_done: Callable[[Record], None], workers: int | None, address: str | None
) -> None:
    ray = _import_ray()
    if ray.is_initialized():  # the caller's own Ray session: use it as it is
        _ray_loop(ray, tasks, on_done, workers)
    elif address is not None:
        ray.init(address=address, logging_level=logging.WARNING, log_to_driver=False)
        try:
            _ray_loop(ray, tasks, on_done, workers)
        finally:
            ray.shutdown()
    else:
        with _loopback_only(ray):
            ray.init(
                address="local",
                num_cpus=workers or cpu_count(),
                include_dashboard=False,
                logging_level=logging.WARNING,
                log_to_driver=False,
            )
            try:
                node_ip = ray.util.get_node_ip_address()
                if node_ip not in ("127.0.0.1", "::1"):
                    raise ConfigError(f"the local Ray instance bound to {node_ip}, not loopback")
                _ray_loop(ray, tasks, on_done, workers)
            finally:
                ray.shutdown()


def _ray_loop(
    ray: Any, tasks: list[Task], on_done: Callable[[Record], None], workers: int | None
) -> None:
    remote = ray.remote(num_cpus=1, max_retries=0)(run_cell)
    limit = workers or len(tasks) or 1
    queue, pending = list(tasks), {}
    try:
        while queue or pending:
            while queue and len(pending) < limit:
                pending[remote.remote(queue.pop(0))] = True
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                del pending[ref]
                _finish(ray.get(ref), on_done)
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
