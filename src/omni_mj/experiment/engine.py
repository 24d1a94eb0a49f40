"""The closed-loop engine: N runs stepped together, one control period at a time. A single run
is N = 1; a sweep's batch is its cells × controllers.

Per control period, for every running row (the pipeline exists here once):

1. **measure**: the state recorded after the last period is read back with the heading
   unwrapped and the measurement noise added, with the reference of the step, into the packed
   inputs of the laws (:func:`~omni_mj.experiment.engine_kernels.measure`);
2. **control**: each law steps its slice of rows through its contract's guard
   (:class:`~omni_mj.controllers.contract.LawGuard`); a compiled law reads the packed inputs
   directly, a law written in Python (a plugin) gets read-only views of them;
3. **actuate**: the voltages requested ``delay`` periods ago are clipped to each row's battery
   into ``ctrl`` (:func:`~omni_mj.experiment.engine_kernels.actuate`); a row with a battery
   schedule or a disturbance wrench applies them through its own
   :class:`~omni_mj.sim.plant_step.PlantStep`;
4. **advance**: the batch steps every running row by the substeps on its threads
   (``Batch.step(nstep=n, stage=mjSTAGE_VEL)``: ``mj_step2, mj_step × (n − 1), mj_step1``), the
   state is recorded (:func:`~omni_mj.experiment.engine_kernels.observe`), and rows that warned,
   failed or ran away (:func:`~omni_mj.experiment.engine_kernels.screen`, then
   :func:`~omni_mj.experiment.runaway.runaway`) stop with their reason.

A stopped row is no longer stepped and its record ends with its last complete step (a failed
row's: the last step its controller completed); the other rows go on as if it had not been
there. Every kernel works row by row in a fixed order, so a row's numbers do not depend on N.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Sequence

import mujoco
import mujoco.batch
import numpy as np

from omni_mj.controllers.batch import BatchLaw
from omni_mj.controllers.batching import reads_packed
from omni_mj.controllers.contract import Fault, LawGuard
from omni_mj.controllers.kernels import layout as lay
from omni_mj.experiment import engine_kernels as kern
from omni_mj.experiment.engine_rows import Row, open_batch
from omni_mj.experiment.runaway import limits_row, runaway
from omni_mj.experiment.sensing import NOISE_BLOCK, MeasurementNoise
from omni_mj.experiment.trace import BatchTrace
from omni_mj.sim.physics import wheel_contact_sensors, wheel_ids
from omni_mj.sim.plant_step import warning_message

WARNING_COUNT = 1
"""Where the batch keeps each warning's counter: ``warning`` is (N, mjNWARNING, (lastinfo,
number)). MuJoCo resets a row's data on a bad qpos, qvel or qacc and counts the warning."""


class Engine:
    """The rows' loop (see the module doc).

    Args:
        rows: The runs (their models must give mjData one layout).
        laws: ``(rows slice, law)`` pairs covering the rows, in order.
        trace: Storage for every row.
        substeps: Physics steps per control period.
        control_period: [s].
        nthread: Threads of the batch.
        on_stop: Called with the indices of the rows that stopped (their status, reason and
            :attr:`Row.steps` final), once per row: after the step in which they stopped, and
            for the rows that ran to the end after the last step.
        on_tick: Called with the steps completed every 100 control periods (progress, a live
            stream).
    """

    def __init__(
        self,
        rows: Sequence[Row],
        laws: Sequence[tuple[slice, BatchLaw]],
        trace: BatchTrace,
        substeps: int,
        control_period: float,
        nthread: int = 1,
        on_stop: Callable[[list[int]], None] | None = None,
        on_tick: Callable[[int], None] | None = None,
    ) -> None:
        self.rows, self.laws, self.trace = list(rows), list(laws), trace
        self.on_stop, self.on_tick = on_stop, on_tick
        self.substeps, self.dt, n = substeps, control_period, len(rows)
        self.batch = b = open_batch(rows, nthread)
        self._qpos, self._qvel, self._sens = b.bind("qpos"), b.bind("qvel"), b.bind("sensordata")
        model = rows[0].model
        ids = wheel_ids(model)
        self._wheel_at = np.asarray(ids["sensor"], dtype=np.int64)
        self._contact_at = np.asarray(wheel_contact_sensors(model), dtype=np.int64)
        self._force, self._force_at = b.bind("actuator_force"), int(ids["actuator"][0])
        self._ctrl = b.bind("ctrl")
        self._supply = np.array([r.plant.nominal_supply for r in rows], dtype=float)
        self._delay = np.array([r.delay for r in rows], dtype=np.int64)
        self._own_plant = [
            i for i, r in enumerate(rows) if r.plant.forces or r.plant.supply_changes
        ]
        self._limits = np.array([limits_row(r.limits) for r in rows])
        self._rest = [float(r.model.key("home").qpos[2]) for r in rows]
        self._flags = np.zeros(n, dtype=bool)
        self.active = np.ones(n, dtype=bool)
        self.steps = np.zeros(n, dtype=int)
        self._counts, self._status = b.warning[:, :, WARNING_COUNT], b.status  # live views
        self._warn_before = self._counts.copy()
        self._n_active = n
        self._noise = [MeasurementNoise(r.rng, r.noise_std) for r in rows]
        self._nz = np.zeros((NOISE_BLOCK, n, 10))
        self._ref = _references(rows)
        self._heading = np.zeros((n, 2))
        self.inp = np.zeros((n, lay.N_INP))
        """The packed measurement and reference of the current step, (N, 19)."""
        self._guards = [
            LawGuard(law, [r.name for r in self.rows[sl]], live=self.active[sl])
            for sl, law in self.laws
        ]
        self._compiled = [reads_packed(law) for _, law in laws]
        self._inp_rows = [self.inp[sl] for sl, _ in self.laws]
        self._views = [_read_only_inputs(x) for x in self._inp_rows]
        self._records: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in self.laws]
        self._unreported = np.ones(n, dtype=bool)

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

    def _observe(self, j: int) -> None:
        kern.observe(
            j, self._qpos, self._qvel, self._sens, self._wheel_at, self._contact_at,
            self.trace.state,
        )  # fmt: skip

    def _steps(self) -> None:
        tr, n, dt, stride = self.trace, self.trace.n, self.dt, self.trace.frame_stride
        self._observe(0)
        n_frames = 0
        for k in range(n):
            if k % NOISE_BLOCK == 0:
                for i, noise in enumerate(self._noise):
                    self._nz[:, i] = noise.refill()
            kern.measure(
                k, k, tr.state, self._heading, self._nz[k % NOISE_BLOCK], self._ref[:, k],
                self.inp,
            )  # fmt: skip
            if k % stride == 0:
                np.copyto(tr.frames[n_frames], self._qpos)
                tr.frame_t[n_frames] = k * dt
                n_frames += 1
            self._control(k)
            if not self._n_active:  # every row's controller failed in this step
                return
            kern.actuate(k, tr.command, self._delay, self._supply, self._ctrl)
            for i in self._own_plant:
                self.rows[i].plant.apply(_applied(tr, k, int(self._delay[i]), i))
            self._advance(k)
            if not self._n_active:
                return
            if self.on_stop is not None and (self._unreported & ~self.active).any():
                self._report()
            if self.on_tick is not None and k % 100 == 0:
                self.on_tick(k + 1)

    def _control(self, k: int) -> None:
        """Each law on its rows; voltages and diagnostics into the trace."""
        tr, t, clock = self.trace, k * self.dt, time.perf_counter
        for j, ((rows, law), guard) in enumerate(zip(self.laws, self._guards, strict=True)):
            c0 = clock()
            if self._compiled[j]:
                faults = guard.step_packed(t, self._inp_rows[j])
            else:
                faults = guard.step(t, *self._views[j])
            tr.compute_us[k, rows] = (clock() - c0) * 1e6 / (rows.stop - rows.start)
            for fault in faults:
                self._fail(rows.start + fault.row, fault)
            if k == 0:
                self._records[j] = tr.add_diagnostics(rows, law)
            for dst, src in self._records[j]:
                dst[k] = src
            tr.command[k, rows] = law.voltage

    def _advance(self, k: int) -> None:
        """Step the running rows; stop those that warned, failed or ran away."""
        b, tr, t_end, j = self.batch, self.trace, k * self.dt + self.dt, k + 1
        ids = None if self._n_active == len(self.rows) else np.flatnonzero(self.active)
        # a failed row is in status / error(i); the others have stepped
        with contextlib.suppress(mujoco.batch.SimulationError):
            b.step(ids=ids, nstep=self.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
        self._observe(j)
        if kern.settle(
            k, self._counts, self._warn_before, self._status, self.active, self.steps,
            self._force, self._force_at, tr.actuator_force, self._flags,
        ):  # fmt: skip
            for i in np.flatnonzero(self._flags).tolist():
                tr.actuator_force[k, i] = np.nan
                why = b.error(i) if self._status[i] else ""
                raised = self._counts[i] > self._warn_before[i]
                why = (
                    f"MuJoCo error: {why}" if why else f"MuJoCo warning: {warning_message(raised)}"
                )
                self._stop(i, why, t_end)
        if kern.screen(j, tr.state, self._limits, self.active, self._flags):
            qp, qv, om, wh = tr.base_qpos[j], tr.base_qvel[j], tr.omega[j], tr.wheel_speed[j]
            for i in np.flatnonzero(self._flags).tolist():
                state = qp[i].tolist() + qv[i].tolist() + [om.item(i, 2)]
                why = runaway(state, wh[i].tolist(), self.rows[i].limits, self._rest[i])
                if why:
                    self._stop(i, why, t_end)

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

    def _fail(self, i: int, fault: Fault) -> None:
        """Row i's controller broke its contract at this step: the row stops before its
        voltages reach the plant, its record ending with the step before."""
        r = self.rows[i]
        r.status, r.reason, r.traceback = "failed", fault.reason, fault.traceback
        self._deactivate(i)

    def _stop(self, i: int, why: str, t_end: float) -> None:
        r = self.rows[i]
        r.status, r.reason = "diverged", f"{why} at t = {t_end:.3f} s"
        self._deactivate(i)

    def _deactivate(self, i: int) -> None:
        if self.active[i]:
            self.active[i] = False
            self._n_active -= 1


def _applied(tr: BatchTrace, k: int, delay: int, i: int) -> np.ndarray:
    """Row ``i``'s voltages that reach its plant at step ``k`` (requested ``delay`` steps ago)."""
    return tr.command[k - delay, i] if k >= delay else np.zeros(4)


def _references(rows: Sequence[Row]) -> np.ndarray:
    """The rows' references [q_d, q̇_d, q̈_d] per step, (1, n, 9) when every row tracks the
    same one, else (N, n, 9)."""
    first = rows[0].samples
    shared = all(r.samples is first or _same(r.samples, first) for r in rows)
    chosen = [first] if shared else [r.samples for r in rows]
    return np.ascontiguousarray(
        np.stack([np.concatenate([s.q, s.qdot, s.qddot], axis=1) for s in chosen])
    )


def _same(a: object, b: object) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("time", "q", "qdot", "qddot"))


def _read_only_inputs(inp: np.ndarray) -> tuple[np.ndarray, ...]:
    """Read-only views of a law's packed inputs as ``LawGuard.step`` takes them: q, q̇, φ̇,
    q_d, q̇_d, q̈_d."""
    views = lay.split(inp)
    for view in views:
        view.flags.writeable = False
    return views
