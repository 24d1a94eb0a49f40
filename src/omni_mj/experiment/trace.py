"""What the closed loop records per step, and the run's signals derived from it afterwards.

The loop writes only what cannot be recomputed, straight from ``mjData`` into preallocated rows
(numpy ``copyto``/``out=``: no per-step allocation): the free joint's ``qpos[0:7]`` and
``qvel[0:6]``, the base rotation matrix and world angular velocity (which the loop computes anyway
for the measured yaw rate), the unwrapped heading, the wheel-speed and wheel-contact sensors, the
controller's voltages and diagnostics, the wheels' ``actuator_force`` after the period and every
``frame_stride``-th full ``qpos``. Everything else in a :class:`RunResult` — slip, torques,
currents, the voltage the battery let through, the supply voltage, the chassis tilt — is computed
vectorised by
:meth:`Trace.result` after the run.

The state arrays have one row more than the run has steps: row k + 1 is the state after step k,
which the runaway checks read.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from typing import Protocol

import mujoco
import numpy as np

from omni_mj.experiment.results import RunResult
from omni_mj.sim.physics import motor_torque_and_current, wheel_slip_series
from omni_mj.sim.plant_step import supply_series


def base_tilt(quat: np.ndarray) -> np.ndarray:
    """Angle between the base z axis and the vertical [rad], shape (N,), of free-joint
    quaternions ``[w, x, y, z]`` (N, 4): ``cos tilt = 1 − 2 (x² + y²)``."""
    cos_tilt = 1.0 - 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2)
    return np.arccos(np.clip(cos_tilt, -1.0, 1.0))


def committed(shape: int | tuple[int, ...], dtype: type | np.dtype = float) -> np.ndarray:
    """Zeros whose pages are written now (``np.zeros`` maps them lazily): memory use is then
    fixed before the loop starts instead of creeping up while it runs."""
    return np.full(shape, 0, dtype=dtype)


@dataclasses.dataclass(frozen=True)
class ReferenceSamples:
    """The reference at every control instant of a run, sampled before it starts.

    Attributes:
        time: Simulation time at which each period starts [s], shape (N,): the physics clock
            (a sum of physics steps), which the battery and disturbance schedules read too.
        q: q_d with a continuous (unwrapped) heading, shape (N, 3).
        qdot: q̇_d, shape (N, 3).
        qddot: q̈_d, shape (N, 3).
    """

    time: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray

    def packed(self) -> np.ndarray:
        """[q_d, q̇_d, q̈_d] per step, (N, 9): the engine's reference row of each period."""
        return np.concatenate([self.q, self.qdot, self.qddot], axis=1)


@dataclasses.dataclass(frozen=True)
class PlantFacts:
    """What :meth:`Trace.result` needs of the plant: its model and battery schedule."""

    model: mujoco.MjModel
    nominal_supply: np.ndarray
    supply_changes: Sequence[tuple[float, float]]
    delay_steps: int


class Trace:
    """Preallocated per-step storage of one run (memory is fixed before the loop starts).

    Args:
        n: Control steps of the run.
        nq: ``model.nq`` (for the playback frames).
        frame_stride: Keep the full ``qpos`` every this many steps.
    """

    def __init__(self, n: int, nq: int, frame_stride: int) -> None:
        self.n, self.rows, self.n_frames = n, 0, 0
        self.base_qpos = committed((n + 1, 7))
        self.base_qvel = committed((n + 1, 6))
        self.base_rot = committed((n + 1, 9))
        self.omega = committed((n + 1, 3))
        self.theta = committed(n + 1)
        self.wheel_speed = committed((n + 1, 4))
        self.wheel_contact = committed((n + 1, 4))
        self.command = committed((n, 4))
        self.actuator_force = committed((n, 4))
        self.compute_us = committed(n)
        self.frame_stride = frame_stride
        self.frames = committed((n // frame_stride + 1, nq))
        self.frame_t = committed(n // frame_stride + 1)
        self.diagnostics: dict[str, np.ndarray] = {}

    def diagnostics_rows(
        self, diagnostics: Mapping[str, np.ndarray], row: int = 0
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Allocate the diagnostics' storage from a batch law's (N, …) diagnostics arrays.

        Returns:
            ``(destination, source)`` pairs: ``destination[k] = source`` records step k of row
            ``row`` (both flattened to one axis per step, so a scalar diagnostic is one entry).
        """
        pairs = []
        for key, value in diagnostics.items():
            arr = np.asarray(value)
            self.diagnostics[key] = committed((self.n, *arr.shape[1:]), dtype=arr.dtype)
            source = arr.reshape(len(arr), -1)[row]  # a view, also of a scalar per row
            pairs.append((self.diagnostics[key].reshape(self.n, -1), source))
        return pairs

    def result(
        self, label: str, control_period: float, ref: ReferenceSamples, plant: PlantFacts
    ) -> RunResult:
        """The recorded rows as a RunResult, with the derived signals computed over them.

        Arrays that fill their storage are views of it (no second copy in memory), the others
        copies of the filled part (so that the unused rest of the storage is freed).
        """
        k, f = self.rows, self.n_frames

        def take(arr: np.ndarray, m: int = k) -> np.ndarray:
            return arr[:m] if m == len(arr) else arr[:m].copy()

        rot = self.base_rot[:k].reshape(k, 3, 3)
        torque, current = motor_torque_and_current(plant.model, self.actuator_force[:k])
        supply = supply_series(plant.nominal_supply, plant.supply_changes, ref.time[:k])
        applied = self.command[:k]
        if plant.delay_steps:  # the voltage applied at step k was requested at step k − d
            d = plant.delay_steps
            applied = np.concatenate([np.zeros((min(d, k), 4)), self.command[: max(k - d, 0)]])
        qvel = self.base_qvel[:k]
        return RunResult(
            controller=label,
            t=np.arange(k) * control_period,
            q=np.column_stack([self.base_qpos[:k, 0:2], self.theta[:k]]),
            qdot=np.column_stack([qvel[:, 0:2], self.omega[:k, 2]]),
            q_ref=take(ref.q),
            qdot_ref=take(ref.qdot),
            qddot_ref=take(ref.qddot),
            wheel_speed=self.wheel_speed[:k].copy(),
            voltage=np.clip(applied, -supply, supply),
            torque=torque,
            current=current,
            slip=wheel_slip_series(plant.model, rot, qvel, self.omega[:k], self.wheel_speed[:k]),
            compute_us=take(self.compute_us),
            supply_voltage=supply.min(axis=1),
            wheel_contact=(self.wheel_contact[:k] > 0).astype(float),
            tilt=base_tilt(self.base_qpos[:k, 3:7]),
            qpos=take(self.frames, f),
            qpos_t=take(self.frame_t, f),
            diagnostics={key: take(arr) for key, arr in self.diagnostics.items()},
            control_period=control_period,
        )


@dataclasses.dataclass(frozen=True)
class RunInProgress:
    """What an observer sees of a run while its loop goes (the ``on_chunk`` of the runner).

    ``trace.rows`` steps are complete; the rows past them are not written yet. Used by the live
    Rerun stream (:mod:`omni_mj.viz.live`) to send the new rows as they come.
    """

    label: str
    trace: Trace
    ref: ReferenceSamples
    plant: PlantFacts
    control_period: float

    def signals(self, k0: int, k1: int) -> dict[str, np.ndarray]:
        """Steps ``k0 ≤ k < k1`` (complete rows) as :meth:`Trace.result` derives them: the
        values the finished run's :class:`RunResult` holds for these steps (at the times
        ``k · control_period``).

        Returns:
            ``e`` = q_d − q (n, 3), ``voltage`` applied after the delay and the battery's clip
            [V] (n, 4), ``slip`` [m/s] (n, 4), ``wheels_down`` (n,) and ``tilt`` [rad] (n,).
        """
        tr, d = self.trace, self.plant.delay_steps
        q = np.column_stack([tr.base_qpos[k0:k1, 0:2], tr.theta[k0:k1]])
        src = np.arange(k0, k1) - d  # the voltage applied at step k was requested at k − d
        applied = np.where((src >= 0)[:, None], tr.command[np.maximum(src, 0)], 0.0)
        supply = supply_series(self.plant.nominal_supply, self.plant.supply_changes,
                               self.ref.time[k0:k1])  # fmt: skip
        rot = tr.base_rot[k0:k1].reshape(-1, 3, 3)
        slip = wheel_slip_series(
            self.plant.model, rot, tr.base_qvel[k0:k1], tr.omega[k0:k1], tr.wheel_speed[k0:k1]
        )
        return {
            "e": self.ref.q[k0:k1] - q,
            "voltage": np.clip(applied, -supply, supply),
            "slip": slip,
            "wheels_down": (tr.wheel_contact[k0:k1] > 0).astype(float).sum(axis=1),
            "tilt": base_tilt(tr.base_qpos[k0:k1, 3:7]),
        }

    def diagnostics(self, k0: int, k1: int) -> dict[str, np.ndarray]:
        """The controller's diagnostics at steps ``k0 ≤ k < k1``, by key."""
        return {key: arr[k0:k1] for key, arr in self.trace.diagnostics.items()}


OnChunk = Callable[[RunInProgress, bool], None]
"""Called as ``on_chunk(run, final)`` every 100 control steps (``final`` False) and once when
the run ends (``final`` True, after its last row)."""


STATE_COLUMNS = {
    "base_qpos": (0, 7),
    "base_qvel": (7, 6),
    "base_rot": (13, 9),
    "omega": (22, 3),
    "theta": (25, 1),
    "wheel_speed": (26, 4),
    "wheel_contact": (30, 4),
}
"""Where each recorded state quantity sits in :attr:`BatchTrace.state`: (first column, width):
the free joint's ``qpos[0:7]`` and ``qvel[0:6]``, the base rotation (row-major), the world
angular velocity, the unwrapped heading, the wheel speeds and the wheel contacts."""
N_STATE = 34
S_QPOS, S_QVEL, S_ROT, S_OMEGA, S_THETA, S_WHEEL, S_CONTACT = (
    a for a, _ in STATE_COLUMNS.values()
)  # fmt: skip


class BatchTrace:
    """Preallocated per-step storage of N runs stepped together: :class:`Trace`'s arrays with a
    second axis of N rows (``base_qpos`` (n + 1, N, 7), …); :meth:`row` gives run i's Trace.

    Args:
        n: Control steps of the runs.
        n_rows: Runs.
        nq: ``model.nq``.
        frame_stride: Keep the full ``qpos`` every this many steps.
    """

    def __init__(self, n: int, n_rows: int, nq: int, frame_stride: int) -> None:
        self.n, self.n_rows, self.frame_stride = n, n_rows, frame_stride
        self.state = committed((n + 1, n_rows, N_STATE))
        """Every recorded state quantity, (n + 1, N, N_STATE): what the engine's compiled
        kernels read and write (:data:`STATE_COLUMNS`); the fields below are its views."""
        cols = {name: self.state[:, :, a : a + w] for name, (a, w) in STATE_COLUMNS.items()}
        self.base_qpos, self.base_qvel = cols["base_qpos"], cols["base_qvel"]
        self.base_rot, self.omega = cols["base_rot"], cols["omega"]
        self.theta = self.state[:, :, STATE_COLUMNS["theta"][0]]
        self.wheel_speed, self.wheel_contact = cols["wheel_speed"], cols["wheel_contact"]
        self.command = committed((n, n_rows, 4))
        self.actuator_force = committed((n, n_rows, 4))
        self.compute_us = committed((n, n_rows))
        self.frames = committed((n // frame_stride + 1, n_rows, nq))
        self.frame_t = committed(n // frame_stride + 1)
        self.diagnostics: dict[tuple[int, str], np.ndarray] = {}
        self.out_log: dict[int, np.ndarray] = {}
        """Per law (its first row), its packed ``out`` at every step, (n, rows, columns)."""
        self.columns: dict[int, dict[str, tuple[int, int]]] = {}
        """Per law, the diagnostics that are columns of its ``out``: key → (column, width)."""

    def add_diagnostics(self, rows: slice, law: Diagnosed) -> list[tuple[np.ndarray, np.ndarray]]:
        """Allocate storage for the diagnostics of the law of ``rows`` (keys under
        ``(rows.start, key)``: laws may give one key different shapes).

        A law's diagnostics that are columns of its packed ``out`` (the compiled laws':
        :mod:`omni_mj.controllers.kernels.layout`) are recorded as one copy of ``out`` per step;
        the others one by one.

        Returns:
            ``(destination, source)`` pairs: ``destination[k] = source`` records step k.
        """
        out = getattr(law, "out", None)
        n_rows, cols = rows.stop - rows.start, {}
        pairs = []
        for key, value in law.diagnostics.items():
            arr = np.asarray(value)
            col = _column_of(arr, out)
            if col is not None:
                cols[key] = col
                continue
            shape = (self.n, n_rows, *arr.shape[1:])
            self.diagnostics[(rows.start, key)] = committed(shape, dtype=arr.dtype)
            pairs.append((self.diagnostics[(rows.start, key)], arr))
        if cols and out is not None:
            log = self.out_log[rows.start] = committed((self.n, n_rows, out.shape[1]))
            pairs.append((log, out))
        self.columns[rows.start] = cols
        return pairs

    def row(
        self, i: int, rows: int, law_rows: slice, keys: Sequence[str], copy: bool = True
    ) -> Trace:
        """Run ``i``'s :class:`Trace` after ``rows`` completed steps (contiguous copies; with
        ``copy`` False, views of every step, for a run in progress); its law steps
        ``law_rows`` and has the diagnostics ``keys``."""
        tr = Trace.__new__(Trace)
        tr.n, tr.rows, tr.frame_stride = self.n, rows, self.frame_stride
        tr.n_frames = (rows + self.frame_stride - 1) // self.frame_stride
        end, f_end = (rows + 1, tr.n_frames) if copy else (self.n + 1, len(self.frame_t))

        def part(arr: np.ndarray, stop: int) -> np.ndarray:
            return np.ascontiguousarray(arr[:stop]) if copy else arr[:stop]

        states = ("base_qpos", "base_qvel", "base_rot", "omega", "theta", "wheel_speed")
        for name in (*states, "wheel_contact"):
            setattr(tr, name, part(getattr(self, name)[:, i], end))
        for name in ("command", "actuator_force", "compute_us"):
            setattr(tr, name, part(getattr(self, name)[:, i], end - 1))
        tr.frames = part(self.frames[:, i], f_end)
        tr.frame_t = part(self.frame_t, f_end)
        at, j = law_rows.start, i - law_rows.start
        cols = self.columns.get(at, {})
        tr.diagnostics = {}
        for k in keys:
            if k in cols:
                c, width = cols[k]
                src = (
                    self.out_log[at][:, j, c]
                    if width == 0
                    else self.out_log[at][:, j, c : c + width]
                )
            else:
                src = self.diagnostics[(at, k)][:, j]
            tr.diagnostics[k] = part(src, end - 1)
        return tr


class Diagnosed(Protocol):
    """What :meth:`BatchTrace.add_diagnostics` reads of a law: its diagnostics (N, …) arrays
    (and, optionally, the packed ``out`` they are columns of)."""

    @property
    def diagnostics(self) -> Mapping[str, np.ndarray]: ...


def packed_diagnostics(law: Diagnosed) -> bool:
    """Whether every diagnostic of ``law`` is a column of its packed ``out`` but its wheels'
    saturation flags (``saturated``, (N, 4) bool): what the engine's compiled loop records."""
    out = getattr(law, "out", None)
    return all(
        key == "saturated" or _column_of(np.asarray(v), out) is not None
        for key, v in law.diagnostics.items()
    )


def _column_of(arr: np.ndarray, out: np.ndarray | None) -> tuple[int, int] | None:
    """``(first column, width)`` of ``arr`` in the 2-D ``out`` if it is a view of some of its
    columns (width 0: one column, ``arr`` of shape (N,)), else ``None``."""
    if out is None or arr.dtype != out.dtype or not np.shares_memory(arr, out):
        return None
    offset, item = arr.ctypes.data - out.ctypes.data, out.itemsize
    if arr.shape[0] != out.shape[0] or arr.strides[0] != out.strides[0] or offset % item:
        return None
    if arr.ndim == 1:
        return offset // item, 0
    if arr.ndim == 2 and arr.strides[1] == item:
        return offset // item, arr.shape[1]
    return None
