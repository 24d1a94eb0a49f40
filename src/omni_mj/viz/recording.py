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
:mod:`omni_mj.viz.recording_read` and re-exported here.
"""

from __future__ import annotations

import importlib.util
import math
import os
import subprocess
import sys
import uuid
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import rerun_loader_mjcf

from omni_mj.experiment.results import RunResult
from omni_mj.experiment.storage import atomic_path
from omni_mj.viz.recording_read import (  # the layout names, and the readers re-exported
    AXES,
    TIMELINE,
    controller_root,
    path_part,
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
    "controller_root",
    "open_viewer",
    "read_error_series",
    "read_scalar_series",
    "recorded_entity_paths",
    "viewer_command",
    "write_recording",
]

POSE_RATE_HZ = 30.0
"""Target rate of the decimated 3D poses [Hz]."""
MAX_TRAIL_FRAMES = 600
"""Cap on the number of trail updates (the trail costs O(frames²) points)."""
AGGREGATION = rr.components.AggregationPolicy.MinMax
"""How a plot draws the many samples that share one pixel: their min-max envelope. The viewer's
default, the average, would show SPAC's ±24 V bang-bang voltages as a calm line near 0 V."""
_AXIS_UNITS = {"e": ("m", "m", "rad")}
_WHEEL_SERIES = {"voltage": "V [V]", "saturated": "saturated", "slip": "slip [m/s]"}
_CONTACT_SERIES = {"wheels_down": "wheels on the floor", "tilt_deg": "chassis tilt [deg]"}
"""One plot each (every controller in it): wheels touching the floor [-], chassis tilt [deg]."""
_PALETTE = [0x1F77B4FF, 0xFF7F0EFF, 0x2CA02CFF, 0xD62728FF, 0x9467BDFF,
            0x8C564BFF, 0xE377C2FF, 0x7F7F7FFF, 0xBCBD22FF, 0x17BECFFF]  # fmt: skip
"""Controller colours (RGBA, matplotlib tab10)."""
_PATH_Z = 0.003  # lift of the path lines above the floor [m]


def _series_plan(r: RunResult) -> list[tuple[str, str, np.ndarray, list[str], bool]]:
    """The time series of one run: ``(group, entity, values (N,) or (N, k), names, colored)``."""
    base, n = f"{controller_root(r.controller)}/series", r.n_steps
    arrays: dict[str, np.ndarray] = {"e": r.e, "voltage": r.voltage, "slip": r.slip}
    arrays.update(wheels_down=r.wheels_down, tilt_deg=np.degrees(np.asarray(r.tilt)))
    for key, value in r.diagnostics.items():
        arr = np.asarray(value)
        if key not in arrays and arr.shape[:1] == (n,) and arr.dtype.kind in "biuf":
            arrays[key] = arr
    plan = []
    for key, value in arrays.items():
        arr = np.asarray(value, dtype=np.float64).reshape(n, -1)
        if key in ("e", "s", "T") and arr.shape[1] == len(AXES):
            for i, axis in enumerate(AXES):
                plan.append((key, f"{base}/{key}/{axis}", arr[:, i], [r.controller], True))
        elif key in _WHEEL_SERIES:
            names = [f"wheel {i + 1}" for i in range(arr.shape[1])]
            plan.append((key, f"{base}/{key}", arr, names, False))
        elif key in _CONTACT_SERIES or (key == "phi_hat" and arr.shape[1] == 1):
            plan.append((key, f"{base}/{key}", arr[:, 0], [r.controller], True))
        else:
            names = [key] if arr.shape[1] == 1 else [f"{key}[{i}]" for i in range(arr.shape[1])]
            entity = f"{base}/diag/{path_part(key)}"
            plan.append(("diag", entity, arr[:, 0] if arr.shape[1] == 1 else arr, names, False))
    return plan


def _log_series(rec: rr.RecordingStream, r: RunResult, color: int) -> None:
    """Log every time series of one run with ``send_columns`` (one call per entity)."""
    index = [rr.TimeColumn(TIMELINE, duration=np.asarray(r.t, dtype=np.float64))]
    for _, entity, values, names, colored in _series_plan(r):
        rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=values))
        style = rr.SeriesLines(
            names=names, colors=[color] if colored else None, aggregation_policy=AGGREGATION
        )
        rec.log(entity, style, static=True)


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
        frame_stride = max(1, round(1.0 / (POSE_RATE_HZ * period))) if period > 0 else 1
    frames = np.arange(0, len(qpos_t), frame_stride)
    if len(frames) and frames[-1] != len(qpos_t) - 1:
        frames = np.append(frames, len(qpos_t) - 1)
    t_frames = qpos_t[frames]
    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    logger = rerun_loader_mjcf.MJCFLogger(model, entity_path_prefix=f"{root[1:]}/robot")
    t0 = float(min(t_frames[0] if len(frames) else np.inf, r.t[0] if r.n_steps else 0.0))
    rec.set_time(TIMELINE, duration=t0)
    logger.log_model(recording=rec)  # static geometry (+ primitives and qpos0 poses at t0)
    data = mujoco.MjData(model)
    with rerun_loader_mjcf.MJCFRecorder(logger, timeline_name=TIMELINE, recording=rec) as recorder:
        for k in frames:
            data.qpos[:] = qpos[k]
            mujoco.mj_kinematics(model, data)
            recorder.record(data, duration=float(qpos_t[k]))
    if r.n_steps == 0:
        return
    lift = np.full((r.n_steps, 1), _PATH_Z)
    ref = np.hstack([r.q_ref[:, :2], lift])
    act = np.hstack([r.q[:, :2], lift])
    rec.log(
        f"{root}/paths/reference",
        rr.LineStrips3D([ref], colors=[(160, 160, 160)], radii=[0.004]),
        static=True,
    )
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
    rec.log(
        f"{root}/paths/actual",
        rr.LineStrips3D.from_fields(colors=[color], radii=[0.006]),
        static=True,
    )
    rec.send_columns(
        f"{root}/paths/reference_now",
        indexes=index,
        columns=rr.Points3D.columns(positions=ref[steps]),
    )
    rec.log(
        f"{root}/paths/reference_now",
        rr.Points3D.from_fields(colors=[(90, 90, 90)], radii=[0.02]),
        static=True,
    )


def _contact_tab(roots: list[str], groups: set[str]) -> list[rrb.Container]:
    """The "contact" tab: one plot per signal of :data:`_CONTACT_SERIES`, every controller in it."""
    plots = [
        rrb.TimeSeriesView(name=label, contents=[f"{x}/series/{key}" for x in roots])
        for key, label in _CONTACT_SERIES.items()
        if key in groups
    ]
    return [rrb.Vertical(*plots, name="contact")] if plots else []


def _blueprint(results: Sequence[RunResult], groups: set[str]) -> rrb.Blueprint:
    """3D view per controller (left) beside tabs of time-series plots (right)."""
    roots = [controller_root(r.controller) for r in results]
    xy = np.vstack([np.zeros((0, 2))] + [np.vstack([r.q_ref[:, :2], r.q[:, :2]]) for r in results])
    xy = xy if len(xy) else np.zeros((1, 2))
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    (cx, cy), span = (lo + hi) / 2, max(1.0, float((hi - lo).max()))
    eye = rrb.EyeControls3D(
        position=[cx, cy - 1.1 * span, 0.9 * span],
        look_target=[cx, cy, 0.0],
        eye_up=[0.0, 0.0, 1.0],
    )
    views3d = [
        rrb.Spatial3DView(
            origin=root,
            contents=["$origin/robot/**", "$origin/paths/**"],
            name=f"{r.controller} 3D",
            eye_controls=eye,
        )
        for root, r in zip(roots, results, strict=True)
    ]
    tabs: list[rrb.Container | rrb.View] = []
    for key in ("e", "s", "T"):
        if key in groups:
            units = _AXIS_UNITS.get(key, ("", "", ""))
            plots = [
                rrb.TimeSeriesView(
                    name=f"{key}_{a}" + (f" [{u}]" if u else ""),
                    contents=[f"{root}/series/{key}/{a}" for root in roots],
                )
                for a, u in zip(AXES, units, strict=True)
            ]
            tabs.append(rrb.Vertical(*plots, name={"e": "error e"}.get(key, key)))
    if "phi_hat" in groups:
        tabs.append(rrb.TimeSeriesView(name="φ̂", contents=[f"{x}/series/phi_hat" for x in roots]))
    tabs += _contact_tab(roots, groups)
    for key, label in _WHEEL_SERIES.items():
        if key in groups:
            plots = [
                rrb.TimeSeriesView(
                    name=f"{r.controller}: {label}", contents=[f"{root}/series/{key}"]
                )
                for root, r in zip(roots, results, strict=True)
            ]
            tabs.append(rrb.Vertical(*plots, name=key))
    if "diag" in groups:
        tabs.append(
            rrb.Vertical(
                *[
                    rrb.TimeSeriesView(
                        name=f"{r.controller}: diagnostics", origin=f"{root}/series/diag"
                    )
                    for root, r in zip(roots, results, strict=True)
                ],
                name="other",
            )
        )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Grid(*views3d, name="3D"), rrb.Tabs(*tabs, name="time series")),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=TIMELINE),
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
    groups = {plan[0] for r in results for plan in _series_plan(r)}
    with atomic_path(path) as tmp:
        with rec:  # exiting flushes and finalizes the file sink (footer)
            rec.save(tmp, default_blueprint=_blueprint(results, groups))
            for i, r in enumerate(results):
                color = _PALETTE[i % len(_PALETTE)]
                _log_series(rec, r, color)
                _log_result_3d(rec, model, r, color, frame_stride)
        rec.disconnect()
    return path


def _rerun_cli() -> list[str]:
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


def viewer_command(rrd_path: str | os.PathLike[str], web: bool = False) -> list[str]:
    """Command that opens ``rrd_path`` in a new native viewer or serves it to the web viewer.

    ``rerun FILE --new`` (a new native viewer on a free port) or ``rerun FILE --serve-web``
    (web viewer on http://localhost:9090, data over gRPC on port 9876); both bind to
    127.0.0.1, this machine only (forward the ports, e.g. over ssh, to view from elsewhere).
    """
    cmd = [*_rerun_cli(), str(Path(rrd_path).resolve()), "--bind", "127.0.0.1"]
    return [*cmd, "--serve-web"] if web else [*cmd, "--new"]


def open_viewer(rrd_path: str | os.PathLike[str], web: bool = False) -> subprocess.Popen[bytes]:
    """Start the Rerun viewer on a recording without waiting for it.

    Args:
        rrd_path: The ``.rrd`` file.
        web: Serve the web viewer instead of opening a native window (see
            ``viewer_command``).

    Returns:
        The viewer process (the caller owns it; ``terminate()`` it to stop a web server).
    """
    if not Path(rrd_path).is_file():
        raise FileNotFoundError(rrd_path)
    return subprocess.Popen(viewer_command(rrd_path, web))
