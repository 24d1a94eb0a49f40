"""Output folders under concurrency and failure: locks, failed writes, paths kept inside."""

from __future__ import annotations

import errno
import os
import pathlib
import signal
import subprocess
import sys
import threading

import numpy as np
import pytest

from omni_mj import cli
from omni_mj.errors import ConfigError, WriteError
from omni_mj.experiment import config, pipeline, storage
from omni_mj.experiment.runner import run_experiment
from omni_mj.sweep import run as sweep_run

EXPERIMENT = """
name = "folders"
[reference]
kind = "circle"
radius = 1.0
rate = 0.5
[initial]
q = [1.0, 0.0, 0.0]
[timing]
physics_step = 0.001
control_period = 0.002
duration = {duration}
[metrics]
settle_time = 0.01
[[controllers]]
type = "spac"
"""


def _cfg_file(tmp_path, duration=0.2):
    path = tmp_path / "e.toml"
    path.write_text(EXPERIMENT.format(duration=duration), encoding="utf-8")
    return path


def _no_partial_files(folder):
    return [p for p in folder.rglob("*") if p.name.endswith(".tmp")]


# --- two writers ---------------------------------------------------------------------------


def test_a_second_run_into_a_folder_being_written_is_refused(tmp_path, capsys):
    """Run A is held inside its loop (its progress callback waits) while B tries the folder."""
    cfg_path, out = _cfg_file(tmp_path), tmp_path / "run"
    started, go = threading.Event(), threading.Event()
    result = {}

    def progress(label, fraction, final):
        started.set()
        go.wait(60)

    def run_a():
        result["a"] = pipeline.run_and_save(config.load(cfg_path), out, progress=progress)

    a = threading.Thread(target=run_a)
    a.start()
    try:
        assert started.wait(60)
        code = cli.main(["run", str(cfg_path), "--out", str(out), "--no-record", "--no-figures"])
        err = capsys.readouterr().err
    finally:
        go.set()
        a.join(60)
    assert code == 2
    assert f"--out {out} is being written by another run (process {os.getpid()})" in err
    assert "Traceback" not in err
    # A was not disturbed: its folder is complete and reads back whole.
    assert storage.read_json(out / "status.json")["status"] == "complete"
    run = storage.load_runs(out)[0]
    assert run.status == "completed" and run.n_steps == 100
    assert not _no_partial_files(out)
    # Once A is done the folder is free again.
    assert cli.main(["run", str(cfg_path), "--out", str(out), "--no-record", "--no-figures"]) == 0


def test_a_second_sweep_into_a_folder_being_written_is_refused(tmp_path, capsys):
    sweep_file = pathlib.Path("experiments/sweeps/smoke.toml").resolve()
    sweep = sweep_run.load_sweep(sweep_file)
    out = tmp_path / "sweep"
    first_cell, go = threading.Event(), threading.Event()

    def progress(done, total, record):
        first_cell.set()
        go.wait(120)

    a = threading.Thread(target=sweep_run.run_sweep, args=(sweep, out), kwargs={
        "workers": 1, "progress": progress})  # fmt: skip
    a.start()
    try:
        assert first_cell.wait(120)
        code = cli.main(["sweep", str(sweep_file), "--out", str(out), "--workers", "1"])
        err = capsys.readouterr().err
    finally:
        go.set()
        a.join(120)
    assert code == 2
    assert "is being written by another sweep" in err and "Traceback" not in err
    assert (out / "table.csv").is_file()  # A finished its table
    rows = (out / "table.csv").read_text().splitlines()
    assert len(rows) == 1 + len(sweep.cells) * len(sweep.controllers)


def test_the_lock_dies_with_its_process(tmp_path):
    """kill -9 of the holder: the next writer gets the folder (no stale lock)."""
    folder = tmp_path / "run"
    folder.mkdir()
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from omni_mj.experiment import storage; "
            "lock = storage.FolderLock(sys.argv[1], 'run'); print('locked', flush=True); "
            "time.sleep(120)",
            str(folder),
        ],
        stdout=subprocess.PIPE,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline() == b"locked\n"
        with pytest.raises(
            ConfigError, match=rf"being written by another run \(process {holder.pid}\)"
        ):
            storage.FolderLock(folder, "run")
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(30)
    storage.FolderLock(folder, "run").release()  # free now


def test_a_lock_file_alone_does_not_make_a_folder_foreign(tmp_path):
    """A crash between the lock and status.json leaves only .lock: the folder stays usable."""
    out = tmp_path / "run"
    out.mkdir()
    (out / storage.LOCK_NAME).write_text("process 1\n")
    assert storage.output_folder(out, "status.json", "run") is False


# --- failed writes ---------------------------------------------------------------------------


def _failing_writer(what: str, error: BaseException):
    """A writer of ``what`` that puts half its bytes in the file, then raises ``error`` (an
    OSError as a full disk gives, or the KeyboardInterrupt of a Ctrl-C at that moment)."""

    def fail(fh):
        fh.write(b"half a file")
        fh.flush()
        raise error

    if what == "timeseries":
        return "omni_mj.experiment.storage.np.savez_compressed", lambda fh, **arrays: fail(fh)
    if what == "figures":
        return "matplotlib.figure.Figure.savefig", lambda self, fh, **kw: fail(fh)
    original = pathlib.Path.write_text

    def write_text(self, data, *args, **kwargs):
        if self.name.startswith(f".{what}."):  # the temporary file of ``what``
            with open(self, "wb") as fh:
                fail(fh)
        return original(self, data, *args, **kwargs)

    return "pathlib.Path.write_text", write_text


def _full_disk(what: str):
    return _failing_writer(what, OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))


WRITES = [
    ("timeseries", "timeseries/spac.npz"),
    ("config.json", "config.json"),
    ("metrics.json", "metrics.json"),
    ("figures", "figures/paths.png"),
]


@pytest.mark.parametrize(("what", "final_name"), WRITES)
def test_a_ctrl_c_during_any_write_gives_130_and_an_incomplete_folder(
    tmp_path, monkeypatch, capsys, what, final_name
):
    """Ctrl-C outside the loop (the loop's own is the test_runner SIGINT test)."""
    cfg_path, out = _cfg_file(tmp_path), tmp_path / "run"
    monkeypatch.setattr(*_failing_writer(what, KeyboardInterrupt()))
    code = cli.main(["run", str(cfg_path), "--out", str(out), "--no-record"])
    err = capsys.readouterr().err
    monkeypatch.undo()
    assert code == 130
    assert err.strip().splitlines()[-1] == "omni-mj: interrupted" and "Traceback" not in err
    status = storage.read_json(out / "status.json")
    assert status == {
        "status": "incomplete",
        "reason": "interrupted by the user while writing the run folder",
        "runs": {} if what in ("timeseries", "config.json") else {"spac": "completed"},
    }
    assert not (out / final_name).exists()
    assert not _no_partial_files(out)


def test_a_ctrl_c_while_an_earlier_run_is_removed_never_leaves_it_looking_complete(
    tmp_path, monkeypatch, capsys
):
    cfg_path, out = _cfg_file(tmp_path), tmp_path / "run"
    assert cli.main(["run", str(cfg_path), "--out", str(out), "--no-record"]) == 0

    def interrupted(path, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(storage.shutil, "rmtree", interrupted)
    assert cli.main(["run", str(cfg_path), "--out", str(out), "--no-record"]) == 130
    assert storage.read_json(out / "status.json")["status"] == "incomplete"
    monkeypatch.undo()
    assert cli.main(["run", str(cfg_path), "--out", str(out), "--no-record"]) == 0
    assert storage.read_json(out / "status.json")["status"] == "complete"


@pytest.mark.parametrize(("what", "final_name"), WRITES)
def test_a_write_failing_midway_marks_the_folder_incomplete(
    tmp_path, monkeypatch, capsys, what, final_name
):
    cfg_path, out = _cfg_file(tmp_path), tmp_path / "run"
    monkeypatch.setattr(*_full_disk(what))
    code = cli.main(["run", str(cfg_path), "--out", str(out), "--no-record"])
    err = capsys.readouterr().err
    monkeypatch.undo()
    assert code == 2
    lines = err.strip().splitlines()
    assert lines[-1].startswith("omni-mj: error: cannot write ") and "No space left" in lines[-1]
    assert lines[-1].endswith(f"the run folder {out} is marked incomplete")
    assert "Traceback" not in err
    status = storage.read_json(out / "status.json")
    assert status["status"] == "incomplete"
    assert "No space left on device" in status["reason"]
    assert not (out / final_name).exists()  # never a partial file under its final name
    assert not _no_partial_files(out)
    # The folder is free and whole again after a good run.
    assert cli.main(["run", str(cfg_path), "--out", str(out), "--no-record"]) == 0
    assert storage.read_json(out / "status.json")["status"] == "complete"


def test_a_sweep_whose_cell_write_fails_stops_with_one_line_and_resumes(
    tmp_path, monkeypatch, capsys
):
    sweep_file, out = str(pathlib.Path("experiments/sweeps/smoke.toml").resolve()), tmp_path / "s"
    original = pathlib.Path.write_text

    def full_disk_for_cells(self, data, *args, **kwargs):
        if self.parent.name == "cells":
            with open(self, "wb") as fh:
                fh.write(b"{half")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return original(self, data, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "write_text", full_disk_for_cells)
    code = cli.main(["sweep", sweep_file, "--out", str(out), "--workers", "1"])
    err = capsys.readouterr().err
    monkeypatch.undo()
    assert code == 2 and "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"omni-mj: error: cannot write {out / 'cells'}/")
    assert last.endswith(".json: No space left on device")
    assert not (out / "table.csv").exists()  # the sweep does not look done
    assert not list((out / "cells").iterdir())  # no partial cell under any name
    assert cli.main(["sweep", sweep_file, "--out", str(out), "--workers", "1"]) == 0
    assert (out / "table.csv").is_file()


def test_atomic_path_turns_os_errors_into_one_line(tmp_path, monkeypatch):
    def refuse(*args, **kwargs):
        raise PermissionError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(storage.os, "replace", refuse)
    with pytest.raises(WriteError, match=r"cannot write .*x\.json: Read-only file system"):
        storage.write_json(tmp_path / "x.json", {"a": 1})
    assert list(tmp_path.iterdir()) == []


# --- paths inside their folder ---------------------------------------------------------------


@pytest.mark.parametrize(
    ("parts", "inside"),
    [
        (("metrics.json",), True),
        (("timeseries", "spac.npz"), True),
        (("a", "..", "b.json"), True),
        (("..", "escaped.json"), False),
        (("timeseries", "..", "..", "x.npz"), False),
        (("/etc/passwd",), False),
        (("link", "x.json"), False),  # a symlink pointing out of the folder
        ((".",), False),  # the folder itself is not a file in it
    ],
)
def test_every_output_path_stays_inside_its_folder(tmp_path, parts, inside):
    folder = tmp_path / "out"
    folder.mkdir()
    (folder / "link").symlink_to(tmp_path)
    if inside:
        assert storage.inside(folder, *parts) == folder.joinpath(*parts)
    else:
        with pytest.raises(ConfigError, match=r"output path .* lies outside its folder"):
            storage.inside(folder, *parts)


def test_a_run_label_cannot_write_outside_the_run_folder(tmp_path):
    folder = storage.RunFolder(tmp_path / "run")
    try:
        run = run_experiment(config.load(_cfg_file(tmp_path, 0.02))).runs[0]
        run.controller = "../../escaped"
        with pytest.raises(ConfigError, match="lies outside its folder"):
            folder.add_run(run)
    finally:
        folder.release()
    assert not list(tmp_path.rglob("escaped*"))
    np.testing.assert_array_equal(run.t[:2], [0.0, 0.002])
