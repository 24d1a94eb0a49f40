"""The Rerun layout both writers share: the recording saved after a run
(:mod:`omni_mj.viz.recording`) and the live stream during it (:mod:`omni_mj.viz.live`).

The entity paths are described in :mod:`omni_mj.viz.recording`; this module holds what decides
them (which series a run has, under which entity), the styles logged once per entity, the robot
model's static geometry and the blueprint, so that the two writers cannot drift apart.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import rerun_loader_mjcf

from omni_mj.experiment.results import RunResult
from omni_mj.viz.recording_read import AXES, TIMELINE, controller_root, path_part

__all__ = [
    "AGGREGATION",
    "MAX_TRAIL_FRAMES",
    "POSE_RATE_HZ",
    "SeriesPlan",
    "blueprint",
    "controller_color",
    "log_path_styles",
    "log_robot_model",
    "log_series_styles",
    "pose_stride",
    "run_signals",
    "send_series",
    "series_plan",
]

POSE_RATE_HZ = 30.0
"""Target rate of the decimated 3D poses [Hz]."""
MAX_TRAIL_FRAMES = 600
"""Cap on the number of trail updates (the trail costs O(frames²) points)."""
AGGREGATION = rr.components.AggregationPolicy.MinMax
"""How a plot draws the many samples that share one pixel: their min-max envelope. The viewer's
default, the average, would show SPAC's ±24 V bang-bang voltages as a calm line near 0 V."""
PATH_Z = 0.003
"""Lift of the path lines above the floor [m]."""
_AXIS_UNITS = {"e": ("m", "m", "rad")}
_WHEEL_SERIES = {"voltage": "V [V]", "saturated": "saturated", "slip": "slip [m/s]"}
_CONTACT_SERIES = {"wheels_down": "wheels on the floor", "tilt_deg": "chassis tilt [deg]"}
"""One plot each (every controller in it): wheels touching the floor [-], chassis tilt [deg]."""
_PALETTE = [0x1F77B4FF, 0xFF7F0EFF, 0x2CA02CFF, 0xD62728FF, 0x9467BDFF,
            0x8C564BFF, 0xE377C2FF, 0x7F7F7FFF, 0xBCBD22FF, 0x17BECFFF]  # fmt: skip
"""Controller colours (RGBA, matplotlib tab10)."""

SeriesPlan = list[tuple[str, str, np.ndarray, list[str], bool]]
"""Time series of one run: ``(group, entity, values (n,) or (n, k), names, colored)``."""


def controller_color(index: int) -> int:
    """RGBA colour of the ``index``-th controller of an experiment."""
    return _PALETTE[index % len(_PALETTE)]


def run_signals(r: RunResult) -> dict[str, np.ndarray]:
    """The signals of a finished run that are recorded (besides its diagnostics), as
    :meth:`~omni_mj.experiment.trace.RunInProgress.signals` gives them during the run."""
    return {
        "e": r.e,
        "voltage": r.voltage,
        "slip": r.slip,
        "wheels_down": r.wheels_down,
        "tilt": np.asarray(r.tilt),
    }


def series_plan(
    controller: str,
    n: int,
    signals: Mapping[str, np.ndarray],
    diagnostics: Mapping[str, np.ndarray],
) -> SeriesPlan:
    """The time series of ``n`` steps of one run: its ``signals`` (:func:`run_signals`), the
    tilt in degrees, then the numeric ``diagnostics`` with n rows and other keys (none for a
    run that stopped before its first step: a controller that failed at once)."""
    if n == 0:
        return []
    base = f"{controller_root(controller)}/series"
    arrays = {k: v for k, v in signals.items() if k != "tilt"}
    arrays["tilt_deg"] = np.degrees(np.asarray(signals["tilt"]))
    for key, value in diagnostics.items():
        arr = np.asarray(value)
        if key not in arrays and arr.shape[:1] == (n,) and arr.dtype.kind in "biuf":
            arrays[key] = arr
    plan: SeriesPlan = []
    for key, value in arrays.items():
        arr = np.asarray(value, dtype=np.float64).reshape(n, -1)
        if key in ("e", "s", "T") and arr.shape[1] == len(AXES):
            for i, axis in enumerate(AXES):
                plan.append((key, f"{base}/{key}/{axis}", arr[:, i], [controller], True))
        elif key in _WHEEL_SERIES:
            names = [f"wheel {i + 1}" for i in range(arr.shape[1])]
            plan.append((key, f"{base}/{key}", arr, names, False))
        elif key in _CONTACT_SERIES or (key == "phi_hat" and arr.shape[1] == 1):
            plan.append((key, f"{base}/{key}", arr[:, 0], [controller], True))
        else:
            names = [key] if arr.shape[1] == 1 else [f"{key}[{i}]" for i in range(arr.shape[1])]
            entity = f"{base}/diag/{path_part(key)}"
            plan.append(("diag", entity, arr[:, 0] if arr.shape[1] == 1 else arr, names, False))
    return plan


def send_series(rec: rr.RecordingStream, t: np.ndarray, plan: SeriesPlan) -> None:
    """Send the rows of every series at times ``t`` [s] (one ``send_columns`` per entity)."""
    index = [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=np.float64))]
    for _, entity, values, _, _ in plan:
        rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=values))


def log_series_styles(rec: rr.RecordingStream, plan: SeriesPlan, color: int) -> None:
    """The static line style of every series (names, colour, min-max aggregation)."""
    for _, entity, _, names, colored in plan:
        style = rr.SeriesLines(
            names=names, colors=[color] if colored else None, aggregation_policy=AGGREGATION
        )
        rec.log(entity, style, static=True)


def pose_stride(period: float) -> int:
    """Every how many playback frames (``period`` [s] apart) a pose is logged: ~POSE_RATE_HZ."""
    return max(1, round(1.0 / (POSE_RATE_HZ * period))) if period > 0 else 1


def log_robot_model(
    rec: rr.RecordingStream, model: mujoco.MjModel, root: str, t0: float
) -> rerun_loader_mjcf.MJCFLogger:
    """The root's view coordinates and the robot's static geometry (poses of ``qpos0`` at
    ``t0`` [s]) under ``root/robot``; returns the logger, for an ``MJCFRecorder``."""
    rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    logger = rerun_loader_mjcf.MJCFLogger(model, entity_path_prefix=f"{root[1:]}/robot")
    rec.set_time(TIMELINE, duration=t0)
    logger.log_model(recording=rec)  # static geometry (+ primitives and qpos0 poses at t0)
    return logger


def log_path_styles(rec: rr.RecordingStream, root: str, ref: np.ndarray, color: int) -> None:
    """The static reference path (``ref``: its points, (n, 3) [m]) and the styles of the trail
    ``paths/actual`` and of the current reference point ``paths/reference_now``."""
    rec.log(
        f"{root}/paths/reference",
        rr.LineStrips3D([ref], colors=[(160, 160, 160)], radii=[0.004]),
        static=True,
    )
    rec.log(
        f"{root}/paths/actual",
        rr.LineStrips3D.from_fields(colors=[color], radii=[0.006]),
        static=True,
    )
    rec.log(
        f"{root}/paths/reference_now",
        rr.Points3D.from_fields(colors=[(90, 90, 90)], radii=[0.02]),
        static=True,
    )


def blueprint(labels: Sequence[str], xy: np.ndarray, groups: set[str]) -> rrb.Blueprint:
    """3D view per controller (left) beside tabs of time-series plots (right).

    Args:
        labels: The controllers, in order.
        xy: Points the 3D views should frame [m], shape (m, 2) (the paths).
        groups: The series groups the runs have (first entries of their ``series_plan``).
    """
    roots = [controller_root(c) for c in labels]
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
            name=f"{label} 3D",
            eye_controls=eye,
        )
        for root, label in zip(roots, labels, strict=True)
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Grid(*views3d, name="3D"), rrb.Tabs(*_plot_tabs(labels, groups), name="time series")
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline=TIMELINE),
    )


def _plot_tabs(labels: Sequence[str], groups: set[str]) -> list[rrb.Container | rrb.View]:
    """The tabs of time-series plots: e, s, T (one plot per axis), φ̂, contact (wheels on the
    floor, tilt), per-wheel series, other."""
    roots = [controller_root(c) for c in labels]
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
    contact = [
        rrb.TimeSeriesView(name=label, contents=[f"{x}/series/{key}" for x in roots])
        for key, label in _CONTACT_SERIES.items()
        if key in groups
    ]
    if contact:
        tabs.append(rrb.Vertical(*contact, name="contact"))
    for key, label in _WHEEL_SERIES.items():
        if key in groups:
            plots = [
                rrb.TimeSeriesView(name=f"{c}: {label}", contents=[f"{root}/series/{key}"])
                for root, c in zip(roots, labels, strict=True)
            ]
            tabs.append(rrb.Vertical(*plots, name=key))
    if "diag" in groups:
        views = [
            rrb.TimeSeriesView(name=f"{c}: diagnostics", origin=f"{root}/series/diag")
            for root, c in zip(roots, labels, strict=True)
        ]
        tabs.append(rrb.Vertical(*views, name="other"))
    return tabs
