"""What happens to the plant in one control period: the one implementation every front door uses.

The dm_control ``control.Environment`` (:mod:`omni_mj.sim.task`, for agents) and the experiment
runner (:mod:`omni_mj.experiment.runner`, which drives ``mjData`` directly) both step the plant
through :class:`PlantStep`; a Gymnasium env can wrap it the same way (it needs only a
``mujoco.MjModel`` and ``mujoco.MjData``). Per control period, at the time ``t = data.time`` at
which the period starts:

1. **Battery.** The supply voltage Vs(t) of the schedule (the model's own ``ctrlrange`` until the
   first change); the requested terminal voltages are clipped to ±Vs(t) into ``ctrl``. The
   model's ``actuator_ctrlrange`` is never rewritten (it keeps the nominal battery, which an
   action spec reads); MuJoCo's own clamp to it is switched off (``mjDSBL_CLAMPCTRL``) so that a
   battery above the nominal one is felt too.
2. **Disturbance wrench** [Fx, Fy, Mz] at t into the base's ``xfrc_applied``, moved from the
   base's centre of mass to the whole robot's.
3. **Substeps**: ``mj_step2``, ``mj_step`` × (n − 1), ``mj_step1`` (dm_control's "legacy" step),
   so that after the period every position- and velocity-dependent field (``xpos``,
   ``sensordata``, ``subtree_com``, …) belongs to the new ``qpos``, ``qvel``.

Episodes start with :func:`place` (the ``home`` keyframe moved to q0) followed by
:func:`forward_unactuated` (what dm_control's ``reset_context`` does after placing).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import mujoco
import numpy as np
from numpy.typing import ArrayLike

_RK4 = int(mujoco.mjtIntegrator.mjINT_RK4)  # an int: comparing with the enum costs 1.5 µs
WARNING_NAMES = tuple(list(mujoco.mjtWarning.__members__)[: mujoco.mjtWarning.mjNWARNING.value])
"""MuJoCo's warning names, indexed like ``mjData.warning``."""


class Force(Protocol):
    """One external wrench profile (``omni_mj.experiment.config.ForceConfig`` is one); read-only,
    so that a frozen dataclass is one."""

    @property
    def kind(self) -> str: ...
    @property
    def value(self) -> Sequence[float]: ...
    @property
    def start(self) -> float: ...
    @property
    def width(self) -> float: ...
    @property
    def frequency(self) -> float: ...


def force_at(force: Force, t: float) -> np.ndarray:
    """Wrench [Fx, Fy, Mz] [N, N, N m] of one disturbance at time ``t`` [s], shape (3,).

    ``constant``: always; ``step``: from ``start`` on; ``impulse``: during ``[start, start +
    width)``; ``sinusoid``: value·sin(2π·frequency·(t − start)) from ``start`` on.
    """
    value = np.asarray(force.value, dtype=float)
    if force.kind == "constant":
        return value
    if t < force.start:
        return np.zeros(3)
    if force.kind == "step":
        return value
    if force.kind == "impulse":
        return value if t < force.start + force.width else np.zeros(3)
    return value * np.sin(2.0 * np.pi * force.frequency * (t - force.start))


def supply_series(
    nominal: np.ndarray, changes: Sequence[tuple[float, float]], times: np.ndarray
) -> np.ndarray:
    """Battery voltage Vs per actuator at many times (the schedule of :class:`PlantStep`).

    Args:
        nominal: The battery as built [V], shape (4,).
        changes: ``(time [s], value [V])`` pairs; at each time the later applicable change wins.
        times: Times [s], shape (N,).

    Returns:
        Vs [V], shape (N, 4).
    """
    vs = np.tile(np.asarray(nominal, dtype=float), (len(times), 1))
    for t_change, value in changes:
        vs[np.asarray(times) >= t_change] = value
    return vs


def place(model: mujoco.MjModel, data: mujoco.MjData, q0: ArrayLike) -> None:
    """The ``home`` keyframe, with the base moved and turned to ``q0 = [X, Y, θ]`` (wheels at
    rest). Derived fields are not recomputed: call :func:`forward_unactuated` next."""
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    x, y, th = (float(v) for v in np.asarray(q0, dtype=float).reshape(3))
    data.qpos[0:2] = (x, y)
    data.qpos[3:7] = (np.cos(th / 2), 0.0, 0.0, np.sin(th / 2))


def forward_unactuated(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """``mj_forward`` with actuation disabled (no control input is meaningful yet)."""
    flags = model.opt.disableflags
    model.opt.disableflags = flags | mujoco.mjtDisableBit.mjDSBL_ACTUATION
    try:
        mujoco.mj_forward(model, data)
    finally:
        model.opt.disableflags = flags


def substeps(model: mujoco.MjModel, data: mujoco.MjData, n: int) -> None:
    """Advance ``n`` physics steps, leaving position/velocity fields in sync with the new state.

    Assumes ``mj_step1`` (or ``mj_forward``) already ran for the current state.
    """
    if model.opt.integrator != _RK4:
        mujoco.mj_step2(model, data)
        if n > 1:
            mujoco.mj_step(model, data, n - 1)
    else:
        mujoco.mj_step(model, data, n)
    mujoco.mj_step1(model, data)


class PlantStep:
    """The plant's side of one control period on one ``(MjModel, MjData)`` pair.

    Args:
        model: The compiled plant; its ``opt.disableflags`` gets ``mjDSBL_CLAMPCTRL``.
        data: Its data.
        forces: External wrench profiles (see :func:`force_at`), summed.
        supply_changes: Battery schedule, ``(time [s], value [V])`` pairs sorted by time.
        supply: The battery as built [V] (default: the model's ``ctrlrange``); ``math.inf`` is
            no limit (only a plant that does not step MuJoCo may ask for it: ``ctrl`` then
            holds the unclipped voltage).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        forces: Sequence[Force] = (),
        supply_changes: Sequence[tuple[float, float]] = (),
        supply: float | None = None,
    ) -> None:
        self.model, self.data = model, data
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL
        self.nominal_supply = model.actuator_ctrlrange[:, 1].copy()
        if supply is not None:
            self.nominal_supply[:] = supply
        self.supply_changes = tuple((float(t), float(v)) for t, v in supply_changes)
        self.applied_supply = self.nominal_supply
        """The battery Vs [V] per actuator, shape (4,), of the last :meth:`apply` (read-only)."""
        self.forces = tuple(forces)
        na = model.nu
        self._bounds = [(-np.inf, -self.nominal_supply, self.nominal_supply)] + [
            (t, np.full(na, -v), np.full(na, v)) for t, v in self.supply_changes
        ]
        base = model.body("base").id
        self._ctrl = data.ctrl
        self._xfrc = data.xfrc_applied[base]
        self._subtree_com, self._xipos = data.subtree_com[base], data.xipos[base]
        self._warnings = data.warning.number
        self._warnings_before = self._warnings.copy()
        self._warnings_bytes = self._warnings.tobytes()
        self._new_warnings = np.zeros(len(self._warnings), dtype=bool)

    def supply_voltage(self, t: float) -> np.ndarray:
        """Battery voltage Vs(t) per actuator [V], shape (4,) (read-only: do not modify)."""
        return self._bounds_at(t)[1]

    def _bounds_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self._bounds[0][1:]
        for t_change, lo_k, hi_k in self._bounds[1:]:
            if t >= t_change:
                lo, hi = lo_k, hi_k
        return lo, hi

    def apply(self, voltage: np.ndarray | Sequence[float]) -> None:
        """Write this period's inputs: ``ctrl`` = voltage clipped to ±Vs(t), and the wrench."""
        hi = self.period_inputs()
        np.minimum(voltage, hi, out=self._ctrl)
        np.maximum(self._ctrl, -hi, out=self._ctrl)

    def period_inputs(self) -> np.ndarray:
        """This period's battery Vs(t) per actuator [V] (:attr:`applied_supply`), with the
        wrench written: :meth:`apply` but the voltages, for a caller that clips and writes
        ``ctrl`` itself (the engine's compiled plant step)."""
        t = self.data.time
        self.applied_supply = hi = self._bounds_at(t)[1]
        if self.forces:
            self._apply_wrench(t)
        return hi

    def _apply_wrench(self, t: float) -> None:
        wrench = np.zeros(3)
        for force in self.forces:
            wrench += force_at(force, t)
        # xfrc_applied acts at the base body's centre of mass; the wrench is meant at the whole
        # robot's (the wheels shift it by a few mm), so add the moment of that offset.
        dx, dy = self._subtree_com[0:2] - self._xipos[0:2]
        self._xfrc[0:2] = wrench[0:2]
        self._xfrc[5] = wrench[2] + dx * wrench[1] - dy * wrench[0]

    def __call__(self, voltage: np.ndarray | Sequence[float], n_substeps: int) -> None:
        """One control period: :meth:`apply`, then ``n_substeps`` (≥ 1) physics steps
        (:func:`substeps`)."""
        self.apply(voltage)
        substeps(self.model, self.data, n_substeps)

    def mark_warnings(self) -> None:
        """Remember MuJoCo's warning counters; :meth:`new_warnings` reports what rose since."""
        np.copyto(self._warnings_before, self._warnings)
        self._warnings_bytes = self._warnings.tobytes()

    def new_warnings(self) -> str:
        """Names of the MuJoCo warnings raised since :meth:`mark_warnings` ("" if none).

        MuJoCo resets ``mjData`` on a bad acceleration (``mjWARN_BADQACC``): after a warning the
        state is not a continuation of the trajectory.
        """
        if self._warnings.tobytes() == self._warnings_bytes:  # the common case, fast
            return ""
        np.greater(self._warnings, self._warnings_before, out=self._new_warnings)
        return warning_message(self._new_warnings)


def warning_message(raised: np.ndarray) -> str:
    """What to report for the MuJoCo warnings flagged in ``raised`` (bool, indexed like
    ``mjData.warning``), or "" if none is."""
    if not raised.any():
        return ""
    names = [n for n, new in zip(WARNING_NAMES, raised, strict=False) if new]
    return "Physics state is invalid. Warning(s) raised: " + ", ".join(names)
