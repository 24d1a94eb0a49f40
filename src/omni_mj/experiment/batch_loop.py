"""N closed loops stepped together in one ``mujoco.batch.Batch``: the batched engine of sweeps.

Every row is one run (a sweep cell × one of its controllers) on its own model (per-cell masses,
damping, friction: ``Batch.set_models``), with its own controller gains, nominal model, noise
stream, battery schedule and disturbances. Per control period the rows are measured, the
controllers of each type step as one :class:`~omni_mj.controllers.batch.BatchLaw` over their
rows, the voltages are clipped to each row's battery (and the wrenches written), and the
batch advances every running row by the substeps on its thread pool (``mj_step`` releases the
GIL). The arithmetic of a row is that of :class:`~omni_mj.experiment.loop.ClosedLoop` operation
for operation, and ``Batch.step(nstep=n, stage=mjSTAGE_VEL)`` is the single loop's
``mj_step2, mj_step × (n − 1), mj_step1``, so a row gives the bits of the run made alone
(``tests/experiment/test_batch_loop.py``).

A row stops, with its reason, on the single loop's conditions (non-finite state, a MuJoCo
warning or error, tipping, leaving the floor or the workspace, a runaway wheel: ``diverged``;
its controller breaking the contract, caught by the same
:class:`~omni_mj.controllers.contract.LawGuard` as the single loop's: ``failed``); the others go
on, bit for bit as if it had not been there. A stopped row is no longer stepped, and its record
ends with its last complete step (for a failed row: the last step its controller completed).
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from collections.abc import Callable, Sequence
from types import SimpleNamespace

import mujoco
import mujoco.batch
import numpy as np

from omni_mj.controllers.batch import BatchLaw
from omni_mj.controllers.contract import Fault, LawGuard
from omni_mj.experiment.loop import (
    COS_TILT_LIMIT,
    NOISE_BLOCK,
    LoopLimits,
    MeasurementNoise,
    runaway,
)
from omni_mj.experiment.results import Status
from omni_mj.experiment.trace import BatchTrace, ReferenceSamples
from omni_mj.sim.heading import ContinuousHeadings
from omni_mj.sim.ode_batch import Batch, OdeBatch
from omni_mj.sim.ode_plant import OdePlant
from omni_mj.sim.physics import wheel_contact_sensors, wheel_ids
from omni_mj.sim.plant import WORKSPACE
from omni_mj.sim.plant_step import WARNING_NAMES, PlantStep, warning_message

STATE_FIELDS = (
    "time",
    "qpos",
    "qvel",
    "act",
    "qacc_warmstart",
    "ctrl",
    "qfrc_applied",
    "xfrc_applied",
    "mocap_pos",
    "mocap_quat",
    "plugin_state",
    "eq_active",
    "userdata",
)
"""The ``mjData`` fields a row's initial state is copied from (mjSTATE_FULLPHYSICS and inputs)."""
COS_TILT_SCREEN = COS_TILT_LIMIT + 1e-9
"""The vectorised screen flags a little early; :func:`~omni_mj.experiment.loop.runaway` decides."""


@dataclasses.dataclass
class Row:
    """One run of the batch: its plant (placed at q0), limits, noise and delay."""

    model: mujoco.MjModel
    data: mujoco.MjData
    plant: PlantStep
    limits: LoopLimits
    noise_std: np.ndarray
    rng: np.random.Generator
    delay: int
    samples: ReferenceSamples
    name: str = "'controller'"
    """How a reason names the row's controller (:func:`~omni_mj.controllers.contract.
    controller_name`)."""
    status: Status = "completed"
    reason: str = ""
    steps: int = 0
    traceback: str = ""
    """What a failed row's controller raised, in full."""


class _RowData:
    """The fields of one batch row a :class:`PlantStep` writes and reads (battery, wrench)."""

    def __init__(self, batch: Batch, i: int) -> None:
        self.ctrl = batch.bind("ctrl")[i]
        self.xfrc_applied = batch.bind("xfrc_applied")[i]
        self.subtree_com, self.xipos = batch.bind("subtree_com")[i], batch.bind("xipos")[i]
        self.warning = SimpleNamespace(number=np.zeros(len(WARNING_NAMES), dtype=np.int32))
        self._time, self._i = batch.bind("time"), i

    @property
    def time(self) -> float:
        """Simulation time of the row [s]."""
        return float(self._time[self._i])


def open_batch(rows: Sequence[Row], nthread: int) -> Batch:
    """A persistent batch over the rows' models, each row's state copied from its data (an
    :class:`~omni_mj.sim.ode_batch.OdeBatch` when the rows' plants are ode plants)."""
    ode_rows = [isinstance(r.plant, OdePlant) for r in rows]
    if any(ode_rows) and not all(ode_rows):
        raise ValueError("a batch holds ode plants or MuJoCo plants, not both")
    if all(ode_rows):
        batch: Batch = OdeBatch([r.plant for r in rows if isinstance(r.plant, OdePlant)])
    else:
        mj = mujoco.batch.Batch(rows[0].model, len(rows), nthread, persistent=True)
        mj.set_models([r.model for r in rows])
        batch = mj
        for name in STATE_FIELDS:
            arr = batch.bind(name)
            for i, r in enumerate(rows):
                arr[i] = np.asarray(getattr(r.data, name), dtype=float).reshape(arr.shape[1:])
        batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
    for i, r in enumerate(rows):  # battery and wrench of the row, written into the batch
        old = r.plant
        supply = float(old.nominal_supply[0]) if isinstance(old, OdePlant) else None
        r.plant = PlantStep(r.model, _RowData(batch, i), old.forces, old.supply_changes, supply)
    return batch


class BatchLoop:
    """The rows' loop: each law steps its slice of rows; the batch steps every running row.

    Args:
        rows: The runs (their models must give mjData one layout).
        laws: ``(rows slice, law)`` pairs covering the rows, in order.
        trace: Storage for every row.
        substeps: Physics steps per control period.
        control_period: [s].
        nthread: Threads of the batch.
        on_stop: Called with the indices of the rows that stopped (their status, reason and
            :attr:`steps` final), once per row: after the step in which they stopped, and for
            the rows that ran to the end after the last step.
    """

    def __init__(
        self,
        rows: Sequence[Row],
        laws: Sequence[tuple[slice, BatchLaw]],
        trace: BatchTrace,
        substeps: int,
        control_period: float,
        nthread: int,
        on_stop: Callable[[list[int]], None] | None = None,
    ) -> None:
        self.rows, self.laws, self.trace = list(rows), list(laws), trace
        self.on_stop = on_stop
        self.substeps, self.dt, n = substeps, control_period, len(rows)
        self.batch = b = open_batch(rows, nthread)
        self._qpos, self._qvel = b.bind("qpos"), b.bind("qvel")
        ids = wheel_ids(rows[0].model)
        s0, a0 = int(ids["sensor"][0]), int(ids["actuator"][0])
        self._wheel = b.bind("sensordata")[:, s0 : s0 + 4]
        self._sens, self._contact = b.bind("sensordata"), wheel_contact_sensors(rows[0].model)
        self._force_cols = slice(a0, a0 + 4)
        self._ctrl = b.bind("ctrl")
        self._omega_body = np.zeros((n, 3, 1))
        self._rest = np.array([float(r.model.key("home").qpos[2]) for r in rows])
        self._hi = np.array([r.plant.nominal_supply for r in rows])
        self._lo = -self._hi
        self._own_plant = [
            i for i, r in enumerate(rows) if r.plant.forces or r.plant.supply_changes
        ]
        self.active = np.ones(n, dtype=bool)
        self.steps = np.zeros(n, dtype=int)
        self._warn_before = b.warning[:, :, 0].copy()
        self._force = b.bind("actuator_force")
        self._max_z = np.array([r.limits.max_height for r in rows]) - 1e-9  # a screen: see
        self._max_w = np.array([r.limits.max_wheel_speed for r in rows]) * (1 - 1e-9)  # runaway
        self._noise = [MeasurementNoise(r.rng, r.noise_std) for r in rows]
        self._noisy = np.array([nz.active for nz in self._noise])[:, None]
        self._nz = np.zeros((NOISE_BLOCK, n, 10))
        self._mq, self._mqd, self._mw = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 4))
        self._shared_ref = all(_same_samples(rows[0].samples, r.samples) for r in rows)
        self._ref = np.zeros((3, n, 3))
        # each law reads read-only views of its rows' inputs, made once (the loop writes them)
        self._guards = [
            LawGuard(law, [r.name for r in self.rows[sl]], live=self.active[sl])
            for sl, law in self.laws
        ]
        self._inputs = [
            tuple(_read_only(x[sl]) for x in (self._mq, self._mqd, self._mw, *self._ref))
            for sl, _ in self.laws
        ]
        self._unreported = np.ones(n, dtype=bool)

    def observe(self, j: int) -> None:
        """Copy every row's state into trace row ``j``."""
        tr = self.trace
        np.copyto(tr.base_qpos[j], self._qpos[:, 0:7])
        np.copyto(tr.base_qvel[j], self._qvel[:, 0:6])
        np.copyto(tr.wheel_speed[j], self._wheel)
        np.take(self._sens, self._contact, axis=1, out=tr.wheel_contact[j])
        for i in range(len(self.rows)):
            mujoco.mju_quat2Mat(tr.base_rot[j, i], tr.base_qpos[j, i, 3:7])
        np.copyto(self._omega_body[:, :, 0], self._qvel[:, 3:6])
        rot = tr.base_rot[j].reshape(-1, 3, 3)
        np.matmul(rot, self._omega_body, out=tr.omega[j][:, :, None])

    def run(self) -> None:
        """Run every row to its end or its stop; each row's status, reason and steps are set."""
        with np.errstate(all="ignore"):  # a stopped row's state may be NaN: it is ignored
            try:
                self._steps()
            except KeyboardInterrupt:
                for i in np.flatnonzero(self.active):
                    t = self.steps[i] * self.dt
                    self.rows[i].status = "interrupted"
                    self.rows[i].reason = f"interrupted by the user at t = {t:.3f} s"
                self.active[:] = False
        for r, steps in zip(self.rows, self.steps.tolist(), strict=True):
            r.steps = steps
        self.active[:] = False
        self._report()

    def _report(self) -> None:
        """Tell ``on_stop`` about the rows stopped since it was last told."""
        stopped = self._unreported & ~self.active
        if self.on_stop is None or not stopped.any():
            return
        self._unreported &= self.active
        rows = np.flatnonzero(stopped).tolist()
        for i in rows:
            self.rows[i].steps = int(self.steps[i])
        self.on_stop(rows)

    def _steps(self) -> None:
        tr, n, dt, stride = self.trace, self.trace.n, self.dt, self.trace.frame_stride
        headings = ContinuousHeadings(len(self.rows))
        start = np.array([r.samples.q[0, 2] for r in self.rows])
        self.observe(0)
        n_frames = 0
        for k in range(n):
            self._measure(k, headings, start)
            if k % stride == 0:
                np.copyto(tr.frames[n_frames], self._qpos)
                tr.frame_t[n_frames] = k * dt
                n_frames += 1
            self._control(k)
            self._actuate(k)
            self._advance(k)
            if not self.active.any():
                return
            if self.on_stop is not None and (self._unreported & ~self.active).any():
                self._report()

    def _measure(self, k: int, headings: ContinuousHeadings, start: np.ndarray) -> None:
        """Every row's measurement at step k (the single loop's arithmetic, row by row)."""
        tr = self.trace
        qp = tr.base_qpos[k]
        qw, qx, qy, qz = qp[:, 3], qp[:, 4], qp[:, 5], qp[:, 6]
        theta = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        # the first θ on the 2π-branch nearest the reference, then unwrapped
        theta_u = headings.start(theta, start) if k == 0 else headings.update(theta)
        tr.theta[k] = theta_u
        if k % NOISE_BLOCK == 0:
            for i, noise in enumerate(self._noise):
                noise.refill()
                self._nz[:, i] = noise.block
        nz = self._nz[k % NOISE_BLOCK]
        np.add(qp[:, 0:2], nz[:, 0:2], out=self._mq[:, 0:2])
        np.add(theta_u, nz[:, 2], out=self._mq[:, 2])
        np.add(tr.base_qvel[k, :, 0:2], nz[:, 3:5], out=self._mqd[:, 0:2])
        np.add(tr.omega[k, :, 2], nz[:, 5], out=self._mqd[:, 2])
        np.copyto(self._mw, tr.wheel_speed[k])
        np.add(self._mw, nz[:, 6:10], out=self._mw, where=self._noisy)

    def _control(self, k: int) -> None:
        """Each law on its rows; voltages and diagnostics into the trace."""
        tr, t, clock = self.trace, k * self.dt, time.perf_counter
        if self._shared_ref:
            s = self.rows[0].samples
            ref = (s.q[k], s.qdot[k], s.qddot[k])
        else:
            for i, r in enumerate(self.rows):
                self._ref[0, i], self._ref[1, i] = r.samples.q[k], r.samples.qdot[k]
                self._ref[2, i] = r.samples.qddot[k]
            ref = (self._ref[0], self._ref[1], self._ref[2])
        for (rows, law), guard, inputs in zip(self.laws, self._guards, self._inputs, strict=True):
            c0 = clock()
            rr = ref if self._shared_ref else inputs[3:]
            faults = guard.step(t, *inputs[:3], *rr)
            tr.compute_us[k, rows] = (clock() - c0) * 1e6 / (rows.stop - rows.start)
            for fault in faults:
                self._fail(rows.start + fault.row, fault)
            if k == 0:
                tr.add_diagnostics(rows, law.diagnostics)
            for key, arr in law.diagnostics.items():
                tr.diagnostics[(rows.start, key)][k] = arr
            tr.command[k, rows] = law.voltage

    def _actuate(self, k: int) -> None:
        """Each row's (delayed) voltages clipped to its battery into ``ctrl``; wrenches."""
        tr = self.trace
        applied = tr.command[k]
        if any(r.delay for r in self.rows):
            applied = applied.copy()
            for i, r in enumerate(self.rows):
                if r.delay:
                    applied[i] = tr.command[k - r.delay, i] if k >= r.delay else 0.0
        np.minimum(applied, self._hi, out=self._ctrl)
        np.maximum(self._ctrl, self._lo, out=self._ctrl)
        for i in self._own_plant:
            self.rows[i].plant.apply(applied[i])

    def _advance(self, k: int) -> None:
        """Step the running rows; stop those that warned, failed or ran away."""
        b, tr, t_end = self.batch, self.trace, k * self.dt + self.dt
        np.copyto(self._warn_before, b.warning[:, :, 0])
        ids = None if self.active.all() else np.flatnonzero(self.active)
        # a failed row is in status / error(i); the others have stepped
        with contextlib.suppress(mujoco.batch.SimulationError):
            b.step(ids=ids, nstep=self.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
        np.copyto(tr.actuator_force[k], self._force[:, self._force_cols])
        self.observe(k + 1)
        self.steps[self.active] = k + 1
        status = b.status
        raised = b.warning[:, :, 0] > self._warn_before
        bad = ((status != 0) | raised.any(axis=1)) & self.active
        for i in np.flatnonzero(bad).tolist():
            tr.actuator_force[k, i] = np.nan
            why = b.error(i) if status[i] else ""
            why = f"MuJoCo error: {why}" if why else f"MuJoCo warning: {warning_message(raised[i])}"
            self._stop(i, why, t_end)
        self._check_runaway(k, t_end)

    def _check_runaway(self, k: int, t_end: float) -> None:
        """The single loop's runaway checks on the rows a cheap vectorised screen flags."""
        tr, j = self.trace, k + 1
        qp, qv, om, wh = tr.base_qpos[j], tr.base_qvel[j], tr.omega[j], tr.wheel_speed[j]
        total = qp.sum(axis=1) + qv.sum(axis=1) + om[:, 2] + wh.sum(axis=1)
        cos_tilt = 1.0 - 2.0 * (qp[:, 4] ** 2 + qp[:, 5] ** 2)
        flag = ~np.isfinite(total) | (cos_tilt < COS_TILT_SCREEN) | (qp[:, 2] > self._max_z)
        flag |= np.abs(qp[:, 0:2]).max(axis=1) > WORKSPACE - 1e-6
        flag |= np.abs(wh).max(axis=1) > self._max_w
        for i in np.flatnonzero(flag & self.active).tolist():
            r = self.rows[i]
            state = qp[i].tolist() + qv[i].tolist() + [om.item(i, 2)]
            why = runaway(state, wh[i].tolist(), r.limits, float(self._rest[i]))
            if why:
                self._stop(i, why, t_end)

    def _fail(self, i: int, fault: Fault) -> None:
        """Row i's controller broke its contract at this step: the row stops before its
        voltages reach the plant, its record ending with the step before."""
        r = self.rows[i]
        r.status, r.reason, r.traceback = "failed", fault.reason, fault.traceback
        self.active[i] = False

    def _stop(self, i: int, why: str, t_end: float) -> None:
        r = self.rows[i]
        r.status, r.reason = "diverged", f"{why} at t = {t_end:.3f} s"
        self.active[i] = False


def _read_only(arr: np.ndarray) -> np.ndarray:
    """A read-only view of ``arr`` (the loop writes ``arr``; the controllers only read)."""
    view = arr.view()
    view.flags.writeable = False
    return view


def _same_samples(a: ReferenceSamples, b: ReferenceSamples) -> bool:
    return a is b or all(
        np.array_equal(getattr(a, f), getattr(b, f)) for f in ("time", "q", "qdot", "qddot")
    )
