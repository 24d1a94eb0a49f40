"""Run folders: atomic writes, the time series, and reading a run back.

Layout of a run folder::

    status.json        {"status": "running" | "complete" | "incomplete", "runs": {label: ...}}
    config.json        the experiment as parsed
    meta.json          omni_mj's version, git commit (in a checkout), package versions, argv, start
    feasibility.json   the reference's demands against the robot's limits
    metrics.json       per controller, deterministic (same file + seed ⇒ same bytes)
    timing.json        per controller, wall-clock numbers (vary between runs)
    timeseries/<label>.npz   every signal of the RunResult
    tracebacks/<label>.txt   what a failed run's controller raised, in full (only then)
    figures/*.png      paper-style figures
    recording.rrd      the Rerun recording

    .lock              held (``flock``) by the process writing the folder

Every file is written to a temporary name in the same folder and renamed onto its final name,
so a crash never leaves a half-written file under a final name; a write that fails (a full disk,
a read-only folder) raises :class:`~omni_mj.errors.WriteError` naming the file. Every path
written is checked to lie inside its folder (:func:`inside`). ``status.json`` says ``running``
from the start and becomes ``complete`` only when everything else is written. A second process
writing into a folder that is being written is refused (:class:`FolderLock`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Literal

import numpy as np

from omni_mj.errors import ArgumentError, ConfigError, WriteError
from omni_mj.experiment.results import SAMPLED_FIELDS, RunResult

LOCK_NAME = ".lock"
"""The lock file of an output folder (kept: removing it would race with the next writer)."""


def inside(folder: str | os.PathLike[str], *parts: str) -> Path:
    """``folder / parts``, refused unless it lies inside ``folder`` once both are resolved.

    Every writer builds its paths with this, so that no name (a label, a cell id, a metric)
    can write outside its output folder: ``..``, an absolute part or a symlink out is refused.

    Raises:
        ConfigError: ``"output path <path> lies outside its folder <folder>"``.
    """
    folder = Path(folder)
    path = folder.joinpath(*parts)
    root = folder.resolve()
    if not path.resolve().is_relative_to(root) or path.resolve() == root:
        raise ConfigError(f"output path {path} lies outside its folder {folder}")
    return path


def _os_error_text(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds.

    Raises:
        WriteError: Creating, writing or renaming the file failed (OSError: a full disk, a
            read-only folder, ...); nothing is left under either name.
    """
    path = Path(path)
    tmp = ""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; results are for everyone to read
        yield Path(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise WriteError(f"cannot write {path}: {_os_error_text(exc)}") from exc
    finally:
        if tmp and os.path.exists(tmp):
            os.unlink(tmp)


class FolderLock:
    """An exclusive ``flock`` on ``<folder>/.lock`` held while a process writes the folder.

    A second writer (another process, or another run in this one) is refused at once. The
    operating system drops the lock when the holder exits, however it exits (a crash, kill -9),
    so a stale lock file never blocks a later run.

    Raises:
        ConfigError: The folder is being written by someone else (the message names the
            holder's process id), or the lock file cannot be created.
    """

    def __init__(self, folder: Path, kind: str) -> None:
        path = Path(folder) / LOCK_NAME
        try:
            self._fh = open(path, "a+", encoding="utf-8")  # noqa: SIM115 (held until release)
        except OSError as exc:
            msg = f"--out {folder}: cannot create {path} ({_os_error_text(exc)})"
            raise WriteError(msg) from None
        try:
            fcntl.flock(self._fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._fh.seek(0)
            holder = self._fh.read().strip() or "another process"
            self._fh.close()
            raise ConfigError(
                f"--out {folder} is being written by another {kind} ({holder}); wait for it to "
                "finish or choose another folder"
            ) from None
        self._fh.seek(0)
        self._fh.truncate()
        self._fh.write(f"process {os.getpid()}\n")
        self._fh.flush()

    def release(self) -> None:
        """Drop the lock (idempotent)."""
        if not self._fh.closed:
            self._fh.close()


def jsonable(value: object) -> Any:
    """``value`` with numpy types made plain and NaN/Inf made ``None`` (JSON-safe)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def write_json(path: Path, data: object) -> None:
    """Write ``data`` as indented JSON, atomically (NaN/Inf become null)."""
    with atomic_path(path) as tmp:
        tmp.write_text(
            json.dumps(jsonable(data), indent=2, sort_keys=True) + "\n", encoding="utf-8"
        )


def read_json(path: Path) -> Any:
    """Read a JSON file."""
    return json.loads(Path(path).read_text(encoding="utf-8"))


def save_timeseries(path: Path, run: RunResult) -> None:
    """Write every signal of a run to one ``.npz`` (diagnostics prefixed ``diag_``)."""
    arrays = {name: getattr(run, name) for name in SAMPLED_FIELDS}
    arrays.update(qpos=run.qpos, qpos_t=run.qpos_t)
    arrays.update({f"diag_{k}": np.asarray(v) for k, v in run.diagnostics.items()})
    scalars = {
        "controller": run.controller,
        "control_period": run.control_period,
        "status": run.status,
        "reason": run.reason,
        "wall_time": run.wall_time,
    }
    arrays["meta_json"] = np.array(json.dumps(scalars))
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)


def load_timeseries(path: Path) -> RunResult:
    """Read a run written by :func:`save_timeseries`."""
    with np.load(path, allow_pickle=False) as data:
        scalars = json.loads(str(data["meta_json"]))
        # files saved before a signal was recorded lack it: RunResult fills it with NaN
        fields = {name: data[name] for name in SAMPLED_FIELDS if name in data.files}
        diagnostics = {k[5:]: data[k] for k in data.files if k.startswith("diag_")}
        return RunResult(
            **fields,
            qpos=data["qpos"],
            qpos_t=data["qpos_t"],
            diagnostics=diagnostics,
            **scalars,
        )


def load_runs(run_dir: Path) -> list[RunResult]:
    """Every run saved in a run folder, in the order of the experiment."""
    run_dir = Path(run_dir)
    status = read_json(run_dir / "status.json")
    return [load_timeseries(run_dir / "timeseries" / f"{label}.npz") for label in status["runs"]]


OUTPUTS = (
    "timeseries",
    "tracebacks",
    "figures",
    "recording.rrd",
    "config.json",
    "meta.json",
    "feasibility.json",
    "metrics.json",
    "timing.json",
    "params.json",
    "status.json",
)
"""Everything a run writes into its folder (an earlier run's are removed first)."""


def output_folder(path: Path, marker: str, kind: str, *, create: bool = True) -> bool:
    """Create the output folder ``path`` of a run, sweep or validation, or accept an earlier one.

    Args:
        path: The folder (``--out``).
        marker: The file that every folder of this ``kind`` holds (e.g. ``status.json``).
        kind: What the folder is for, for the message (``"run"``, ``"sweep"``, …).
        create: False: only check (several folders are checked before any is made).

    Returns:
        True if ``path`` is an earlier folder of this kind (holding ``marker``).

    Raises:
        ArgumentError: (argument ``out``) ``path`` is a file, a non-empty folder of something
            else (never written into), or cannot be created.
    """
    try:
        is_dir = path.is_dir()
        if path.exists() and not is_dir:
            raise ArgumentError("out", f"{path} is a file, not a folder")
        earlier = is_dir and any(p.name != LOCK_NAME for p in path.iterdir())
    except OSError as exc:  # a name too long for the file system, a folder not readable
        raise ArgumentError("out", f"{path}: {_os_error_text(exc)}") from None
    if earlier and not (path / marker).is_file():
        raise ArgumentError(
            "out",
            f"{path} is a non-empty folder that is not a {kind} folder (it has no "
            f"{marker}); choose a new or empty folder",
        )
    if not create:
        return earlier
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ArgumentError("out", f"{path}: cannot create the folder ({exc})") from None
    return earlier


def claim_folder(path: Path, marker: str, kind: str) -> tuple[bool, FolderLock]:
    """:func:`output_folder`, then lock it for this process (:class:`FolderLock`).

    The folder is checked before the lock file is made (a foreign folder gets nothing written
    into it) and again under the lock (another writer may have finished meanwhile).

    Returns:
        Whether it is an earlier folder of this kind, and the lock (release it when done).
    """
    output_folder(path, marker, kind)
    lock = FolderLock(path, kind)
    try:
        earlier = output_folder(path, marker, kind)
        if earlier:
            remove_temporaries(path)
        return earlier, lock
    except BaseException:
        lock.release()
        raise


def remove_temporaries(folder: Path) -> None:
    """Remove the temporary files :func:`atomic_path` left under ``folder`` when its writer was
    killed (kill -9 runs no cleanup); only the holder of the folder's lock may call this."""
    for root, _, files in os.walk(folder):  # never into a symlinked folder (it may lie outside)
        for name in files:
            path = Path(root, name)
            if name.startswith(".") and name.endswith(".tmp") and not path.is_symlink():
                with contextlib.suppress(OSError):  # gone meanwhile
                    path.unlink()


@dataclasses.dataclass
class RunFolder:
    """A run folder being written (see the module docstring for the layout).

    Creating one locks the folder (a second writer is refused); :meth:`release` unlocks it.
    """

    path: Path

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        earlier, self._lock = claim_folder(self.path, "status.json", "run")
        self.runs: dict[str, str] = {}
        try:
            if earlier:  # nothing stale may survive the new run, nor look complete meanwhile
                self.set_status("incomplete", reason="an earlier run's files are being replaced")
                self._clear()
        except OSError as exc:
            self._lock.release()
            msg = f"--out {self.path}: cannot remove an earlier run's files ({exc})"
            raise WriteError(msg) from None
        except BaseException:
            self._lock.release()
            raise

    def file(self, *parts: str) -> Path:
        """The path of an output of this folder (checked to lie inside it, :func:`inside`)."""
        return inside(self.path, *parts)

    def _clear(self) -> None:
        for name in OUTPUTS:
            if name == "status.json":  # kept: it says incomplete until the new run is written
                continue
            target = self.path / name
            if target.is_dir():
                shutil.rmtree(target)
            elif target.exists():
                target.unlink()

    def set_status(
        self, status: Literal["running", "complete", "incomplete"], **extra: object
    ) -> None:
        """Write ``status.json`` (``running``, ``complete`` or ``incomplete``)."""
        write_json(self.file("status.json"), {"status": status, "runs": self.runs, **extra})

    def mark_incomplete(self, reason: str) -> None:
        """Best effort ``status.json`` = ``incomplete`` with ``reason``: if even that write fails
        (the disk is still full), the file keeps saying ``running``, which is not complete
        either."""
        with contextlib.suppress(WriteError):
            self.set_status("incomplete", reason=reason)

    def add_run(self, run: RunResult) -> None:
        """Save one controller's time series (and its traceback, if it failed with one) and
        list it in ``status.json``."""
        save_timeseries(self.file("timeseries", f"{run.controller}.npz"), run)
        if run.traceback:
            with atomic_path(self.file("tracebacks", f"{run.controller}.txt")) as tmp:
                tmp.write_text(f"{run.reason}\n\n{run.traceback}", encoding="utf-8")
        self.runs[run.controller] = run.status
        self.set_status("running")

    def release(self) -> None:
        """Unlock the folder (the process exiting does it too)."""
        self._lock.release()
