"""Live Rerun: stream a run to a viewer while its loop goes, in chunks.

The runner hands a :class:`~omni_mj.experiment.trace.RunInProgress` to ``on_chunk`` every 100
control steps; :class:`LiveStream` sends the rows completed since its last send, at most every
``min_interval`` seconds of wall time and spending at most ``MAX_SHARE`` of it (and the rest
when the run ends), with ``send_columns``:
every time series of the saved recording (e, the applied voltages, the wheel slip — derived per
chunk exactly as the finished run derives them — and the controller's diagnostics), the robot's
body poses at ~``POSE_RATE_HZ`` and the paths. The entity paths, timeline and styles are those
of :mod:`omni_mj.viz.recording` (shared through :mod:`omni_mj.viz.recording_layout`); only the
trail ``paths/actual`` is re-logged at the chunks' ends rather than at the pose times, with at
most ``MAX_TRAIL_POINTS`` points. Torques and currents are not streamed (the recording has
none). The ``.rrd`` of the run folder is written after the run, as without ``--live``.

The viewer is reached over gRPC: a viewer already listening on 127.0.0.1:9876, or one spawned
there (bound to 127.0.0.1), or any address given (``--connect``).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import os
import socket
import subprocess
import sys
import time
import urllib.parse
import uuid
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun_loader_mjcf

from omni_mj.errors import ConfigError
from omni_mj.experiment.trace import RunInProgress
from omni_mj.viz.recording_layout import (
    PATH_Z,
    blueprint,
    controller_color,
    log_path_styles,
    log_robot_model,
    log_series_styles,
    pose_stride,
    send_series,
    series_plan,
)
from omni_mj.viz.recording_read import TIMELINE, controller_root

__all__ = [
    "DEFAULT_PORT",
    "MAX_SHARE",
    "MAX_TRAIL_POINTS",
    "LiveStream",
    "open_live",
    "rerun_cli",
]

DEFAULT_PORT = 9876
"""Port of the viewer that ``--live`` spawns, or reuses if one listens there already."""
MAX_TRAIL_POINTS = 2000
"""Cap on the points of the streamed trail (it is re-sent whole at every chunk)."""
MAX_SHARE = 0.05
"""Default longest share of a run's wall time the live stream may take (see LiveStream)."""
SPAWN_TIMEOUT = 15.0
"""Seconds a spawned viewer may take to listen [s]."""


def rerun_cli() -> list[str]:
    """The ``rerun`` CLI binary shipped in rerun-sdk.

    Not the ``rerun`` script on PATH: it wraps the binary in a Python process, and the binary
    would survive ``terminate()`` of that wrapper as an orphan.
    """
    if override := os.environ.get("RERUN_CLI_PATH"):
        return [override]
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        folder = Path(spec.origin).parent
        for exe in (
            folder / "Rerun.app/Contents/MacOS/Rerun",
            folder / "rerun",
            folder / "rerun.exe",
        ):
            if exe.is_file():
                return [str(exe)]
    return [sys.executable, "-m", "rerun_cli"]


@dataclasses.dataclass
class _Sent:
    """How much of one run has been sent."""

    rows: int = 0
    frames: int = 0
    recorder: rerun_loader_mjcf.MJCFRecorder | None = None
    data: mujoco.MjData | None = None


class LiveStream:
    """The ``on_chunk`` observer that streams runs to a recording stream.

    A failure of the stream (the viewer closed, the connection lost) never stops the run: the
    stream then stops, says so once on stderr and keeps the reason in ``error``.

    Args:
        rec: An open recording stream (its sink: a viewer, a gRPC server, a file…).
        labels: The experiment's controllers, in order (one 3D view each).
        min_interval: Wall time between two sends [s] (0: at every tick, 100 steps).
        max_share: Longest share of the wall time the stream may take: after a send that
            cost c seconds (its own, plus the CPU time the SDK's threads spent since the last
            one), the next waits at least c / max_share (None: no such limit). A send costs
            ~0.3 ms per body of the robot (70 for omni4) and per series, so this is what keeps
            a streamed run near the speed of an unstreamed one.
    """

    def __init__(
        self,
        rec: rr.RecordingStream,
        labels: Sequence[str],
        min_interval: float = 0.25,
        max_share: float | None = MAX_SHARE,
    ) -> None:
        self.rec, self.labels, self.min_interval = rec, list(labels), min_interval
        self.max_share = max_share
        self._runs: dict[str, _Sent] = {}
        self._groups: set[str] = set()
        self._next = -math.inf
        self._background = time.process_time() - time.thread_time()
        self.sends = 0
        """Chunks sent so far (the sends that carried new rows)."""
        self.error = ""
        """Why the stream stopped ("" while it goes)."""

    def __call__(self, run: RunInProgress, final: bool) -> None:
        """Send what ``run`` completed since the last send (if due, or ``final``)."""
        start = time.perf_counter()
        if self.error or (not final and start < self._next):
            return
        try:
            self._send(run, final)
        except RuntimeError as exc:  # what the SDK raises for a severed or failed sink
            self._stop(exc)
        # the cost: this send, plus the CPU time of the other threads (the SDK's batcher and
        # gRPC client, which encode and send what was logged) since the last send
        background = time.process_time() - time.thread_time()
        cost = time.perf_counter() - start + max(0.0, background - self._background)
        self._background = background
        wait = cost / self.max_share if self.max_share else 0.0
        self._next = start + max(self.min_interval, wait)

    def close(self) -> None:
        """Flush what is pending and close the connection."""
        try:
            if not self.error:
                self.rec.flush(timeout_sec=10.0)
            self.rec.disconnect()
        except RuntimeError as exc:
            self._stop(exc)

    def _stop(self, exc: Exception) -> None:
        self.error = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"omni-mj: live stream stopped ({self.error}); the run goes on", file=sys.stderr)

    def _send(self, run: RunInProgress, final: bool) -> None:
        sent = self._runs.get(run.label)
        if sent is None:
            sent = self._runs[run.label] = self._start(run)
        k0, k1 = sent.rows, run.trace.rows
        if k1 > k0:
            self._send_series(run, sent, k0, k1)
            self._send_poses(run, sent, final)
            self._send_paths(run, k1)
            sent.rows = k1
            self.sends += 1
        if final:
            self.rec.flush(timeout_sec=10.0)

    def _start(self, run: RunInProgress) -> _Sent:
        """The static part of a run: robot geometry, reference path, path styles."""
        root = controller_root(run.label)
        color = self._color(run.label)
        logger = log_robot_model(self.rec, run.plant.model, root, 0.0)
        ref = np.hstack([run.ref.q[:, :2], np.full((len(run.ref.q), 1), PATH_Z)])
        log_path_styles(self.rec, root, ref, color)
        recorder = rerun_loader_mjcf.MJCFRecorder(
            logger, timeline_name=TIMELINE, recording=self.rec
        )
        return _Sent(recorder=recorder, data=mujoco.MjData(run.plant.model))

    def _color(self, label: str) -> int:
        return controller_color(self.labels.index(label) if label in self.labels else 0)

    def _send_series(self, run: RunInProgress, sent: _Sent, k0: int, k1: int) -> None:
        """Every time series' rows ``k0 ≤ k < k1``; styles and plots with the first chunk."""
        plan = series_plan(run.label, k1 - k0, run.signals(k0, k1), run.diagnostics(k0, k1))
        send_series(self.rec, np.arange(k0, k1) * run.control_period, plan)
        if k0 > 0:
            return
        log_series_styles(self.rec, plan, self._color(run.label))
        groups = {p[0] for p in plan}
        if not groups <= self._groups:  # a new kind of plot: the layout grows
            self._groups |= groups
            labels = self.labels if run.label in self.labels else [*self.labels, run.label]
            self.rec.send_blueprint(blueprint(labels, run.ref.q[:, :2], self._groups))

    def _send_poses(self, run: RunInProgress, sent: _Sent, final: bool) -> None:
        """Body poses of the new playback frames, every ``pose_stride``-th (and the last)."""
        tr, recorder, data = run.trace, sent.recorder, sent.data
        assert recorder is not None and data is not None
        stride = pose_stride(tr.frame_stride * run.control_period)
        frames = [f for f in range(sent.frames, tr.n_frames) if f % stride == 0]
        if final and tr.n_frames and (not frames or frames[-1] != tr.n_frames - 1):
            frames.append(tr.n_frames - 1)
        model = run.plant.model
        for f in frames:
            data.qpos[:] = tr.frames[f]
            mujoco.mj_kinematics(model, data)
            recorder.record(data, duration=float(tr.frame_t[f]))
        recorder.flush()
        sent.frames = tr.n_frames

    def _send_paths(self, run: RunInProgress, k1: int) -> None:
        """The trail up to step ``k1 − 1`` and the reference point then, at that time."""
        root, tr = controller_root(run.label), run.trace
        every = max(1, math.ceil(tr.n / MAX_TRAIL_POINTS))
        rows = np.arange(0, k1, every)
        if rows[-1] != k1 - 1:
            rows = np.append(rows, k1 - 1)
        trail = np.column_stack([tr.base_qpos[rows, 0:2], np.full(len(rows), PATH_Z)])
        index = [rr.TimeColumn(TIMELINE, duration=[(k1 - 1) * run.control_period])]
        strips = rr.LineStrips3D.columns(strips=[trail])
        self.rec.send_columns(f"{root}/paths/actual", indexes=index, columns=strips)
        now = rr.Points3D.columns(positions=[[*run.ref.q[k1 - 1, :2], PATH_Z]])
        self.rec.send_columns(f"{root}/paths/reference_now", indexes=index, columns=now)


def _listening(host: str, port: int, timeout: float = 1.0) -> bool:
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


def _spawn_viewer() -> str:
    """A native viewer on 127.0.0.1:DEFAULT_PORT (the one there, or a new one): its gRPC URL."""
    url = f"rerun+http://127.0.0.1:{DEFAULT_PORT}/proxy"
    if _listening("127.0.0.1", DEFAULT_PORT):
        return url
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise ConfigError(
            "--live: no display to spawn the Rerun viewer on (DISPLAY and WAYLAND_DISPLAY are "
            "unset); stream to a viewer running elsewhere with --connect HOST:PORT, or watch "
            "the run afterwards with omni-mj replay RUN_FOLDER --web"
        )
    cmd = [*rerun_cli(), "--bind", "127.0.0.1", "--port", str(DEFAULT_PORT), "--expect-data-soon"]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.monotonic() + SPAWN_TIMEOUT
    while not _listening("127.0.0.1", DEFAULT_PORT, timeout=0.2):
        if proc.poll() is not None or time.monotonic() > deadline:
            why = (
                f"exited with status {proc.returncode}"
                if proc.returncode is not None
                else f"did not listen within {SPAWN_TIMEOUT:g} s"
            )
            raise ConfigError(
                f"--live: the Rerun viewer did not start ({' '.join(cmd)} {why}); "
                "use --connect HOST:PORT to a running viewer"
            )
        time.sleep(0.1)
    return url


def open_live(
    labels: Sequence[str],
    url: str | None = None,
    *,
    min_interval: float = 0.25,
    max_share: float | None = MAX_SHARE,
    application_id: str = "omni_mj",
) -> LiveStream:
    """A :class:`LiveStream` connected to the viewer at ``url`` (a ``rerun+http://…/proxy``
    URL), or to a spawned native viewer if ``url`` is None; ``min_interval`` and ``max_share``
    as in :class:`LiveStream`.

    Raises:
        ConfigError: No viewer can be spawned (no display) or nothing listens at ``url``.
    """
    if url is None:
        url = _spawn_viewer()
    else:
        parts = urllib.parse.urlsplit(url)
        port = parts.port or (443 if parts.scheme != "rerun+http" else DEFAULT_PORT)
        if not _listening(parts.hostname or "127.0.0.1", port, timeout=3.0):
            raise ConfigError(
                f"--connect: nothing listens at {url}; start a viewer there first "
                f"(e.g. `rerun --bind 127.0.0.1 --port {port}`)"
            )
    rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
    rec.set_log_tick_enabled(False)
    rec.set_log_time_enabled(False)
    rec.connect_grpc(url)
    for label in labels:  # also loads what pyarrow imports on first use (~0.4 s), before the run
        rec.log(controller_root(label), rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    return LiveStream(rec, labels, min_interval=min_interval, max_share=max_share)
