"""Tests of the live Rerun stream (``omni-mj run --live``): a short run streamed in chunks over
gRPC to a local sink (``rerun --save``, bound to 127.0.0.1) carries the saved recording's
entities and, for every time series, its rows and values; the viewer address is validated; the
CLI refuses what it cannot stream to in one line."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from omni_mj import cli
from omni_mj.errors import ConfigError
from omni_mj.experiment import config
from omni_mj.experiment.runner import run_experiment
from omni_mj.viz import live, recording
from omni_mj.viz.artifacts import grpc_url

EXPERIMENT = """
name = "live"
seed = 5
[reference]
kind = "circle"
radius = 1.0
rate = 0.5
[initial]
q = [1.0, 0.1, 0.0]
[timing]
control_period = 0.002
duration = 1.2
[metrics]
settle_time = 0.1
[disturbances]
delay_steps = 3
[[disturbances.supply_voltage]]
time = 0.5
value = 12.0
[disturbances.noise]
q = [0.001, 0.001, 0.002]
[[controllers]]
type = "spac"
[[controllers]]
type = "ctc"
"""
STEPS = 600  # duration / control_period


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _listening(port: int) -> bool:
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=0.2):
            return True
    except OSError:
        return False


@pytest.fixture()
def sink(tmp_path: Path) -> Iterator[tuple[str, Path, subprocess.Popen[bytes]]]:
    """A headless gRPC sink on loopback that saves what it receives: ``(url, file, process)``."""
    port, path = _free_port(), tmp_path / "sink.rrd"
    cmd = [*live.rerun_cli(), "--bind", "127.0.0.1", "--port", str(port), "--save", str(path)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30.0
        while not _listening(port):
            assert proc.poll() is None and time.monotonic() < deadline, "the sink did not start"
            time.sleep(0.1)
        yield f"rerun+http://127.0.0.1:{port}/proxy", path, proc
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """Stop the sink as Ctrl-C does (it closes its file)."""
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)


@pytest.mark.slow
def test_streamed_run_equals_the_saved_recording(tmp_path: Path, sink) -> None:
    url, sink_file, proc = sink
    path = tmp_path / "live.toml"
    path.write_text(EXPERIMENT)
    cfg = config.load(path)
    labels = [c.label for c in cfg.controllers]
    stream = live.open_live(labels, url, min_interval=0.0, max_share=None)  # every tick
    result = run_experiment(cfg, on_chunk=stream)
    stream.close()
    saved = recording.write_recording(tmp_path / "saved.rrd", result.model, result.runs)
    _stop(proc)
    assert [r.n_steps for r in result.runs] == [STEPS, STEPS]
    # per run: ticks after steps 1, 101, …, 501 (the loop's progress ticks) and the final send
    assert stream.sends == 2 * (STEPS // 100 + 1)
    streamed_paths = recording.recorded_entity_paths(sink_file)
    assert streamed_paths == recording.recorded_entity_paths(saved)
    series = [p for p in streamed_paths if "/series/" in p]
    assert {p.split("/")[1] for p in series} == set(labels)
    assert len(series) >= 2 * (3 + 2)  # e/{x,y,theta}, voltage, slip for each at least
    for entity in series:
        t_live, v_live = recording.read_scalar_series(sink_file, entity)
        t_saved, v_saved = recording.read_scalar_series(saved, entity)
        assert len(t_live) == STEPS
        np.testing.assert_array_equal(t_live, t_saved)
        np.testing.assert_allclose(v_live, v_saved, rtol=0, atol=1e-9)


@pytest.mark.slow
def test_a_lost_viewer_stops_the_stream_not_the_run(tmp_path: Path, sink, capsys) -> None:
    """The sink dies after the first chunk: the run completes, with the results it has
    without streaming (the stream only reads the trace), and the stream says why it stopped."""
    url, _, proc = sink
    path = tmp_path / "live.toml"
    path.write_text(EXPERIMENT)
    cfg = config.load(path)
    stream = live.open_live(["spac"], url, min_interval=0.0, max_share=None)

    def on_chunk(run, final: bool) -> None:
        stream(run, final)
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)

    streamed = run_experiment(cfg, only="spac", on_chunk=on_chunk).runs[0]
    stream.close()
    plain = run_experiment(cfg, only="spac").runs[0]
    assert streamed.status == "completed" and streamed.n_steps == STEPS
    np.testing.assert_array_equal(streamed.e, plain.e)
    np.testing.assert_array_equal(streamed.voltage, plain.voltage)
    assert stream.error
    assert "omni-mj: live stream stopped" in capsys.readouterr().err


def test_streaming_to_a_file_sends_the_rest_when_the_run_ends(tmp_path: Path) -> None:
    """With a long interval only the first tick (nothing sent yet) and the end send."""
    path = tmp_path / "live.toml"
    path.write_text(EXPERIMENT.replace("duration = 1.2", "duration = 0.3"))
    cfg = config.load(path)
    rec = rr.RecordingStream("omni_mj_test")
    rec.save(tmp_path / "file.rrd")
    stream = live.LiveStream(rec, ["spac", "ctc"], min_interval=1e9)
    result = run_experiment(cfg, only="spac", on_chunk=stream)
    stream.close()
    assert stream.sends == 2  # step 1 at once, so the robot shows; the other rows at the end
    t, e = recording.read_error_series(tmp_path / "file.rrd", "spac")
    np.testing.assert_allclose(e, result.runs[0].e, rtol=0, atol=1e-9)
    assert len(t) == result.runs[0].n_steps


@pytest.mark.parametrize(
    ("address", "url"),
    [
        ("9876", "rerun+http://127.0.0.1:9876/proxy"),
        ("viewer.lan:9000", "rerun+http://viewer.lan:9000/proxy"),
        ("[::1]:9876", "rerun+http://[::1]:9876/proxy"),
        ("rerun+http://127.0.0.1:9876/proxy", "rerun+http://127.0.0.1:9876/proxy"),
        ("rerun+https://example.org/proxy", "rerun+https://example.org/proxy"),
    ],
)
def test_viewer_addresses(address: str, url: str) -> None:
    assert grpc_url(address) == url


@pytest.mark.parametrize(
    "address",
    ["", "abc", "host:", "host:0", "host:70000", "http://h:9876/proxy", "rerun+http://h:9876/x"],
)
def test_bad_viewer_addresses_are_refused(address: str) -> None:
    with pytest.raises(ValueError, match="expected PORT, HOST:PORT or rerun"):
        grpc_url(address)


def test_cli_refuses_a_bad_address(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", str(cli.DEMO_FILE), "--connect", "nowhere"])
    assert exc.value.code == 2
    assert "--connect: expected PORT, HOST:PORT" in capsys.readouterr().err


def test_cli_refuses_an_address_nobody_listens_at(tmp_path: Path, capsys) -> None:
    port = _free_port()  # closed again: nothing listens there
    code = cli.main(
        ["run", str(cli.DEMO_FILE), "--out", str(tmp_path / "r"), "--connect", str(port)]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert f"nothing listens at rerun+http://127.0.0.1:{port}/proxy" in err
    assert not (tmp_path / "r").exists()  # refused before the run


def test_cli_live_without_a_display_says_where_to_look(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(live, "DEFAULT_PORT", _free_port())  # no viewer to reuse there
    monkeypatch.setattr(live.sys, "platform", "linux")
    code = cli.main(["run", str(cli.DEMO_FILE), "--out", str(tmp_path / "r"), "--live"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "no display" in err[0]
    assert "--connect" in err[0] and "omni-mj replay" in err[0] and "--web" in err[0]


def test_a_viewer_that_cannot_start_is_reported(monkeypatch) -> None:
    """A viewer that exits before it listens (as Rerun's does on a display that is not there):
    open_live says so. The stand-in exits at once; the real viewer may bind its port for a
    moment before it fails, which made this test depend on its start-up order."""
    monkeypatch.setenv("DISPLAY", ":4242")  # no X server has this display
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(live, "DEFAULT_PORT", _free_port())
    monkeypatch.setattr(live, "rerun_cli", lambda: [sys.executable, "-c", "raise SystemExit(1)"])
    with pytest.raises(ConfigError, match=r"the Rerun viewer did not start .* --connect"):
        live.open_live(["spac"])
