"""Where sweep cells run: in this process, on a local process pool, or on a Ray cluster.

Every backend runs the same task function, :func:`~omni_mj.sweep.cells.run_cells`, on batches of
plain-data tasks (each cell's experiment document and ids): the cells of a batch that share the
plant's structure step together in one ``mujoco.batch.Batch`` (:mod:`omni_mj.experiment.
batched`), and a cell gives the same metrics, bit for bit, whatever batch it is in and wherever
it runs. Each cell's record
comes back to the calling process as soon as the cell is done, even in the middle of its batch
(a pool worker sends it on a queue, a Ray task streams it), and is written at once: a kill
loses only the cells in flight.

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
import queue
import signal
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Literal, get_args

from omni_mj.errors import ArgumentError, ConfigError
from omni_mj.experiment.warm import warm
from omni_mj.sweep.cells import Record, run_cell, run_cells, streamed_cells
from omni_mj.sweep.spec import Task

SweepBackend = Literal["process", "ray"]
BACKENDS: tuple[SweepBackend, ...] = get_args(SweepBackend)
RAY_MISSING = "backend 'ray' needs the optional dependency: pip install 'omni_mj[ray]'"
RAY_LOOPBACK_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
"""``0``: Ray uses the loopback address as the node address (its single-machine mode)."""

__all__ = [
    "BACKENDS",
    "MAX_BATCH",
    "Record",
    "batches",
    "check_options",
    "execute",
    "run_cell",
    "run_cells",
]

MAX_BATCH = 32
"""Most cells one batch holds by default (rows: cells × controllers)."""
POLL_S = 0.2
"""How often the parent of a process pool checks its workers while no record arrives [s]."""


def cpu_count() -> int:
    """Cores this process may run on (the affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return os.cpu_count() or 1


def batches(
    tasks: list[Task], workers: int, batch: int | None, cost: Mapping[str, float] | None = None
) -> list[list[Task]]:
    """Split ``tasks`` into batches of ``batch`` consecutive cells (default: as many as make one
    batch per worker, at most :data:`MAX_BATCH`); with ``cost`` (per ``cell_id``, e.g. physics
    steps) the batches come out costliest first (stable), so that a worker taking the last
    ones takes short ones and no core idles through a long last batch."""
    size = batch or min(MAX_BATCH, -(-len(tasks) // max(workers, 1)))
    out = [tasks[i : i + size] for i in range(0, len(tasks), size)]
    if cost is not None:
        out.sort(key=lambda b: sum(cost.get(t["cell_id"], 0.0) for t in b), reverse=True)
    return out


def execute(
    tasks: list[Task],
    on_done: Callable[[Record], None],
    *,
    backend: SweepBackend = "process",
    workers: int | None = None,
    address: str | None = None,
    batch: int | None = None,
    cost: Mapping[str, float] | None = None,
) -> None:
    """Run ``tasks`` in batches and call ``on_done`` with each record, batch by batch.

    Args:
        tasks: Cells to run.
        on_done: Called in this process with each finished cell's record.
        backend: ``process`` (local pool; one worker runs in this process) or ``ray``.
        workers: Parallel workers; default all local cores (``ray`` with an address: no limit
            beyond the cluster's own).
        address: Ray cluster address (``ray`` only); default: start a local instance.
        batch: Cells per batch (:func:`batches`); a worker runs a batch at a time, its physics
            on ``cores // workers`` threads (1 on Ray).
        cost: Per ``cell_id``, what orders the batches (:func:`batches`; default: in order).

    Raises:
        ConfigError: Unknown backend, bad worker or batch count, an address without ``ray``, or
            ray missing.
    """
    check_options(backend, workers, address, batch)
    if not tasks:
        return
    if backend == "ray":
        _run_ray(batches(tasks, workers or cpu_count(), batch, cost), on_done, workers, address)
    else:
        n = min(workers or cpu_count(), len(tasks))
        nthread = max(1, cpu_count() // n)
        _run_process(batches(tasks, n, batch, cost), on_done, n, nthread)


def check_options(
    backend: SweepBackend,
    workers: int | None,
    address: str | None,
    batch: int | None = None,
) -> None:
    """Raise ArgumentError (naming the argument) for a bad backend, worker or batch count or
    address."""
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
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int) or batch < 1):
        raise ArgumentError("batch", f"the batch size must be a whole number ≥ 1, got {batch!r}")
    if address is not None and backend != "ray":
        raise ArgumentError(
            "address", f"a cluster address is only used by the ray backend, not by {backend!r}"
        )


def _finish(records: list[Record], on_done: Callable[[Record], None]) -> None:
    for record in records:
        if record["status"] == "interrupted":  # Ctrl-C inside a run: do not keep a partial cell
            raise KeyboardInterrupt
        on_done(record)


_RECORDS: Any = None
"""In a pool worker: the queue each finished cell's record goes back to the parent by."""


def _init_worker(records: Any) -> None:
    """Pool workers leave Ctrl-C to the parent, which cancels the sweep; they send each cell's
    record back on ``records`` as soon as it is done."""
    global _RECORDS
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _RECORDS = records


def _pool_cells(tasks: list[Task], nthread: int) -> int:
    """A pool worker's batch: its records go back one by one (:data:`_RECORDS`)."""
    run_cells(tasks, nthread, _RECORDS.put)
    return len(tasks)


def _run_process(
    work: list[list[Task]], on_done: Callable[[Record], None], workers: int, nthread: int
) -> None:
    if workers == 1:
        for tasks in work:
            run_cells(tasks, nthread, lambda record: _finish([record], on_done))
        return
    warm()  # the workers load the compiled kernels from the cache rather than each compile them
    # Fresh interpreters (forkserver or spawn), never a fork of a process holding MuJoCo state.
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    context = multiprocessing.get_context(method)
    records = context.Queue()
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_init_worker, initargs=(records,)
    )
    try:
        futures = [pool.submit(_pool_cells, tasks, nthread) for tasks in work]
        expected = sum(len(tasks) for tasks in work)
        while expected:
            try:
                record = records.get(timeout=POLL_S)
            except queue.Empty:  # a batch that raised stops the sweep (the others' cells are kept)
                failed = next((f for f in futures if f.done() and f.exception()), None)
                if failed is not None:
                    failed.result()  # raises the batch's exception here
                continue
            expected -= 1
            _finish([record], on_done)
    except (
        BaseException
    ):  # Ctrl-C or a failed batch: stop the workers now (cells in flight are lost)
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
    if constants is not None and saved_flag is not None:
        constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        if saved_env is None:
            os.environ.pop(RAY_LOOPBACK_ENV, None)
        else:
            os.environ[RAY_LOOPBACK_ENV] = saved_env
        if constants is not None and saved_flag is not None:
            constants.ENABLE_RAY_CLUSTER = saved_flag


def _run_ray(
    tasks: list[list[Task]],
    on_done: Callable[[Record], None],
    workers: int | None,
    address: str | None,
) -> None:
    ray = _import_ray()
    warm()  # local workers load the compiled kernels from this machine's cache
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
    ray: Any, tasks: list[list[Task]], on_done: Callable[[Record], None], workers: int | None
) -> None:
    remote = ray.remote(num_cpus=1, max_retries=0, num_returns="streaming")(streamed_cells)
    limit = workers or len(tasks) or 1
    waiting = list(tasks)
    pending: list[Any] = []  # ray's streaming object refs of the tasks running
    try:
        while waiting or pending:
            while waiting and len(pending) < limit:
                pending.append(remote.remote(waiting.pop(0)))
            ready, _ = ray.wait(pending, num_returns=1)
            for stream in ready:
                try:
                    ref = next(stream)
                except StopIteration:  # the batch's cells are all in
                    pending.remove(stream)
                    continue
                _finish([ray.get(ref)], on_done)
    except BaseException:
        for stream in pending:
            ray.cancel(stream, force=True)
        raise
