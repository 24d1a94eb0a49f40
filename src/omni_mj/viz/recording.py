"""Rerun recording of an experiment (several controllers, one plant).

Entity layout, for each controller ``c`` (see ``controller_root``):

* ``/c/robot/...``: the MJCF geometry and body poses, logged by ``rerun_loader_mjcf``
  (``/c/robot/visual_geometries/<body>/<geom>``, ``/c/robot/bodies/<body>``), decimated to
  about ``POSE_RATE_HZ``.
* ``/c/paths/reference`` (static line strip), ``/c/paths/actual`` (growing trail) and
  ``/c/paths/reference_now`` (current reference point).
* ``/c/series/...``: time series at every control step: ``e/{x,y,theta}``, ``s/{x,y,theta}``,
  ``T/{x,y,theta}``, ``phi_hat``, ``voltage``, ``saturated``, ``slip`` (4 scalars each, one per
  wheel), ``wheels_down`` (wheels touching the floor), ``tilt_deg`` (chassis tilt [deg]) and any
  other diagnostic under ``diag/<key>``.

Everything lives on the ``sim_time`` (duration) timeline. Each controller has its own 3D view.
The read-back (``read_scalar_series``, ``read_error_series``, ``recorded_entity_paths``) is in
:mod:`omni_mj.viz.recording_read`, the live stream of a run in progress (``open_live``,
``LiveStream``) in :mod:`omni_mj.viz.live`, both re-exported here; what the writers share (which
series, their styles, the blueprint) is in :mod:`omni_mj.viz.recording_layout`.
"""

from __future__ import annotations

import math
import os
import socket
import subprocess
import uuid
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun_loader_mjcf

from omni_mj.errors import ArgumentError
from omni_mj.experiment.results import RunResult
from omni_mj.experiment.storage import atomic_path
from omni_mj.viz.live import LiveStream, open_live, rerun_cli  # re-exported
from omni_mj.viz.recording_layout import (
    AGGREGATION,
    MAX_TRAIL_FRAMES,
    PATH_Z,
    POSE_RATE_HZ,
    blueprint,
    controller_color,
    log_path_styles,
    log_robot_model,
    log_series_styles,
    pose_stride,
    run_signals,
    send_series,
    series_plan,
)
from omni_mj.viz.recording_read import (  # the layout names, and the readers re-exported
    AXES,
    TIMELINE,
    controller_root,
    read_error_series,
    read_scalar_series,
    recorded_entity_paths,
)

__all__ = [
    "AGGREGATION",
    "AXES",
    "MAX_TRAIL_FRAMES",
    "POSE_RATE_HZ",
    "TIMELINE",
    "WEB_PORT",
    "LiveStream",
    "check_port_free",
    "controller_root",
    "open_live",
    "open_viewer",
    "read_error_series",
    "read_scalar_series",
    "recorded_entity_paths",
    "viewer_command",
    "write_recording",
]


def _log_series(rec: rr.RecordingStream, r: RunResult, color: int) -> None:
    """Log every time series of one run with ``send_columns`` (one call per entity)."""
    plan = series_plan(r.controller, r.n_steps, run_signals(r), r.diagnostics)
    send_series(rec, r.t, plan)
    log_series_styles(rec, plan, color)


def _log_result_3d(
    rec: rr.RecordingStream,
    model: mujoco.MjModel,
    r: RunResult,
    color: int,
    frame_stride: int | None,
) -> None:
    """Log the robot geometry, its body poses (rows of ``qpos``) and the paths of one run."""
    root = controller_root(r.controller)
    qpos, qpos_t = np.asarray(r.qpos, dtype=np.float64), np.asarray(r.qpos_t, dtype=np.float64)
    if qpos.ndim != 2 or qpos.shape != (len(qpos_t), model.nq):
        raise ValueError(
            f"{r.controller}: qpos shape {qpos.shape} != (len(qpos_t)={len(qpos_t)}, nq={model.nq})"
        )
    if frame_stride is None:  # rows of qpos at ~POSE_RATE_HZ
        period = float(np.median(np.diff(qpos_t))) if len(qpos_t) > 1 else 1.0
        frame_stride = pose_stride(period)
    frames = np.arange(0, len(qpos_t), frame_stride)
    if len(frames) and frames[-1] != len(qpos_t) - 1:
        frames = np.append(frames, len(qpos_t) - 1)
    t_frames = qpos_t[frames]
    t0 = float(min(t_frames[0] if len(frames) else np.inf, r.t[0] if r.n_steps else 0.0))
    logger = log_robot_model(rec, model, root, t0)
    data = mujoco.MjData(model)
    with rerun_loader_mjcf.MJCFRecorder(logger, timeline_name=TIMELINE, recording=rec) as recorder:
        for k in frames:
            data.qpos[:] = qpos[k]
            mujoco.mj_kinematics(model, data)
            recorder.record(data, duration=float(qpos_t[k]))
    if r.n_steps == 0:
        return
    lift = np.full((r.n_steps, 1), PATH_Z)
    ref = np.hstack([r.q_ref[:, :2], lift])
    act = np.hstack([r.q[:, :2], lift])
    log_path_styles(rec, root, ref, color)
    # Trail: the actual path at (at most MAX_TRAIL_FRAMES of) the pose frame times, re-logged
    # whole at each of them (a line strip cannot be appended to), so it costs O(frames²).
    times = t_frames if len(frames) else r.t[-1:]
    times = times[:: max(1, math.ceil(len(times) / MAX_TRAIL_FRAMES))]
    steps = np.unique(np.clip(np.searchsorted(r.t, times), 0, r.n_steps - 1))
    if steps[-1] != r.n_steps - 1:
        steps = np.append(steps, r.n_steps - 1)
    index = [rr.TimeColumn(TIMELINE, duration=np.asarray(r.t, dtype=np.float64)[steps])]
    strips = [act[steps[: j + 1]] for j in range(len(steps))]
    rec.send_columns(
        f"{root}/paths/actual", indexes=index, columns=rr.LineStrips3D.columns(strips=strips)
    )
    rec.send_columns(
        f"{root}/paths/reference_now",
        indexes=index,
        columns=rr.Points3D.columns(positions=ref[steps]),
    )


def write_recording(
    path: str | os.PathLike[str],
    model_path_or_model: str | os.PathLike[str] | mujoco.MjModel,
    results: Sequence[RunResult],
    *,
    frame_stride: int | None = None,
    application_id: str = "omni_mj",
) -> Path:
    """Write one ``.rrd`` with 3D playback and time series of every controller, atomically.

    Args:
        path: Destination ``.rrd`` file (its folder must exist).
        model_path_or_model: The plant's MJCF path (e.g. ``models/omni4/scene.xml``) or MjModel;
            every result's ``qpos`` must match its ``nq``.
        results: One run per controller (unique ``controller`` labels), same plant model.
        frame_stride: Log the 3D pose of every ``frame_stride``-th row of ``RunResult.qpos``
            (already decimated by the runner); ``None`` picks ~``POSE_RATE_HZ`` from
            ``qpos_t``. Scalar series are always logged at every control step.
        application_id: Rerun application id (the blueprint is bound to it).

    Returns:
        The final path. The data goes to a hidden temporary file in the same folder which is
        ``os.replace``-d onto ``path`` once complete (removed on error).
    """
    path = Path(path)
    if not results:
        raise ValueError("no results to record")
    labels = [r.controller for r in results]
    if len({controller_root(c) for c in labels}) != len(labels):
        raise ValueError(f"controller labels must be unique as entity paths, got {labels}")
    model = (
        model_path_or_model
        if isinstance(model_path_or_model, mujoco.MjModel)
        else mujoco.MjModel.from_xml_path(str(model_path_or_model))
    )
    rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
    rec.set_log_tick_enabled(False)
    rec.set_log_time_enabled(False)
    plans = [series_plan(r.controller, r.n_steps, run_signals(r), r.diagnostics) for r in results]
    groups = {p[0] for plan in plans for p in plan}
    xy = np.vstack([np.zeros((0, 2))] + [np.vstack([r.q_ref[:, :2], r.q[:, :2]]) for r in results])
    with atomic_path(path) as tmp:
        with rec:  # exiting flushes and finalizes the file sink (footer)
            rec.save(tmp, default_blueprint=blueprint(labels, xy, groups))
            for i, r in enumerate(results):
                color = controller_color(i)
                _log_series(rec, r, color)
                _log_result_3d(rec, model, r, color, frame_stride)
        rec.disconnect()
    return path


WEB_PORT = 9090
"""The web viewer's default HTTP port (Rerun's)."""


def viewer_command(
    rrd_path: str | os.PathLike[str], web: bool = False, port: int = WEB_PORT
) -> list[str]:
    """Command that opens ``rrd_path`` in a new native viewer or serves it to the web viewer.

    ``rerun FILE --new`` (a new native viewer on a free port) or ``rerun FILE --serve-web
    --web-viewer-port PORT --port auto`` (the web viewer on http://127.0.0.1:PORT, its data over
    gRPC on 9876 or, if that is taken, any free port); both bind to 127.0.0.1, this machine only
    (forward the port, e.g. over ssh, to view from elsewhere).
    """
    cmd = [*rerun_cli(), str(Path(rrd_path).resolve()), "--bind", "127.0.0.1"]
    if web:
        return [*cmd, "--serve-web", "--web-viewer-port", str(port), "--port", "auto"]
    return [*cmd, "--new"]


def check_port_free(port: int) -> None:
    """Raise ArgumentError (argument ``port``) if ``port`` on 127.0.0.1 cannot be listened on.

    Checked before the viewer starts, because Rerun's own report of a taken port is a raw
    "Address already in use" after it has started.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        # as a server binds (a port held only by a closed connection is free; a listener not)
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(("127.0.0.1", port))
        except OSError as exc:
            raise ArgumentError(
                "port",
                f"port {port} on 127.0.0.1 is taken ({exc.strerror or exc}; another viewer?); "
                "choose a free one",
            ) from None


def open_viewer(
    rrd_path: str | os.PathLike[str], web: bool = False, port: int = WEB_PORT
) -> subprocess.Popen[bytes]:
    """Start the Rerun viewer on a recording without waiting for it.

    Args:
        rrd_path: The ``.rrd`` file.
        web: Serve the web viewer instead of opening a native window (see
            ``viewer_command``).
        port: The web viewer's HTTP port (``web`` only); see :func:`check_port_free`.

    Returns:
        The viewer process (the caller owns it; ``terminate()`` it to stop a web server).
    """
    if not Path(rrd_path).is_file():
        raise FileNotFoundError(rrd_path)
    return subprocess.Popen(viewer_command(rrd_path, web, port))
