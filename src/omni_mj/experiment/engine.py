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

When every law is a bundled compiled one and no row needs Python for its plant (a wrench, a
battery schedule, an ``ode`` plant), the same pipeline runs in the compiled loop instead
(:mod:`~omni_mj.experiment.engine_loop`): each row in its own ``mjData``, a segment of periods
per kernel call, the rows on the engine's threads; the numbers are the Python loop's, bit for
bit (only the controller's compute time is its own clock's).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import mujoco
import mujoco.batch
import numpy as np

from omni_mj.controllers.batch import BatchLaw
from omni_mj.controllers.batching import reads_packed
from omni_mj.controllers.contract import Fault, LawGuard
from omni_mj.controllers.kernels import layout as lay
from omni_mj.experiment import engine_kernels as kern
from omni_mj.experiment import engine_loop
from omni_mj.experiment.engine_rows import WARNING_COUNT, DataStepper, Row, Stepper, open_batch
from omni_mj.experiment.runaway import limits_row, runaway
from omni_mj.experiment.sensing import NOISE_BLOCK, MeasurementNoise
from omni_mj.experiment.trace import BatchTrace
from omni_mj.sim.physics import wheel_contact_sensors, wheel_ids
from omni_mj.sim.plant_step import warning_message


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
        self.substeps, self.dt, self.nthread, n = substeps, control_period, nthread, len(rows)
        self.compiled_loop = engine_loop.eligible(rows, [law for _, law in laws])
        """Whether each row runs in the compiled loop (:mod:`~omni_mj.experiment.engine_loop`),
        else the loop below steps them from Python."""
        model = rows[0].model
        ids = wheel_ids(model)
        self._wheel_at = np.asarray(ids["sensor"], dtype=np.int64)
        self._contact_at = np.asarray(wheel_contact_sensors(model), dtype=np.int64)
        self._force_at = int(ids["actuator"][0])
        if self.compiled_loop:  # each row steps its own data
            self._own = [DataStepper(r.model, r.data) for r in rows]
            self.batch: Stepper | None = self._own[0] if n == 1 else None
            """What the rows step in: a batch, or a single run's own data (None: each row in
            the compiled loop, in its own data)."""
        else:
            self.batch = self._stepper = b = open_batch(rows, nthread)
            self._qpos, self._qvel = b.bind("qpos"), b.bind("qvel")
            self._sens, self._force, self._ctrl = (
                b.bind("sensordata"), b.bind("actuator_force"), b.bind("ctrl"),
            )  # fmt: skip
            self._counts, self._status = b.warning[:, :, WARNING_COUNT], b.status  # live views
            self._warn_before = self._counts.copy()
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
                if self.compiled_loop:
                    self._steps_compiled()
                else:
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
        self.report()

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
            kern.measure(k, k, k, tr.state, self._heading, self._nz, self._ref, self.inp)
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
                self.report()
            if self.on_tick is not None and k % 100 == 0:
                self.on_tick(k + 1)

    def _steps_compiled(self) -> None:
        """Every row in the compiled loop, a segment at a time (the rows of a segment on the
        engine's threads); the rows that stop are handled here, between segments."""
        tr, n, stride = self.trace, self.trace.n, self.trace.frame_stride
        tr.frame_t[:] = np.arange(len(tr.frame_t)) * stride * self.dt  # k · dt, as above
        args = self._row_args()
        for i, (_, mj, *_) in enumerate(args):  # the state before the first period
            kern.observe_row(0, i, 0, mj[0], mj[1], mj[2], mj[7], mj[8], tr.state)
        threads = min(self.nthread, len(self.rows))
        pool = ThreadPoolExecutor(threads) if threads > 1 else None
        try:
            for k0, k1 in engine_loop.segments(n, 100 if self.on_tick is not None else None):
                if k0 % NOISE_BLOCK == 0:
                    for i, noise in enumerate(self._noise):
                        self._nz[:, i] = noise.refill()
                live = np.flatnonzero(self.active).tolist()
                if not live:
                    return

                def segment(i: int, k0: int = k0, k1: int = k1) -> tuple[int, int, int, str]:
                    return self._segment(i, k0, k1, args[i])

                ends = pool.map(segment, live) if pool is not None else map(segment, live)
                for i, why, k, reason in ends:
                    self._stopped(i, why, k, reason)
                if self.on_stop is not None and (self._unreported & ~self.active).any():
                    self.report()
                if self.on_tick is not None:
                    self.on_tick(k1)
        finally:
            if pool is not None:
                pool.shutdown(wait=True)

    def _segment(self, i: int, k0: int, k1: int, args: tuple) -> tuple[int, int, int, str]:
        """Row ``i``'s periods ``k0`` … ``k1 − 1`` (on a thread): ``(i, why, k, reason)``, the
        screen's false alarms passed over."""
        k = k0
        while True:
            why, k = engine_loop.run_row(k, k1, i, self.trace.frame_stride, *args)
            if why != engine_loop.STOP_SCREEN:
                return i, why, k, ""
            reason = self.runaway(i, k + 1)
            if reason or k + 1 == k1:
                return i, why, k, reason
            k += 1

    def _stopped(self, i: int, why: int, k: int, reason: str) -> None:
        """What ends row ``i``'s segment at period ``k``, applied (see ``run_row``)."""
        t_end = k * self.dt + self.dt
        if why == engine_loop.STOP_LAW:
            j, local = self._law_of(i)
            self.fail(i, self._guards[j].nonfinite(local, k * self.dt))
        elif why == engine_loop.STOP_PLANT:
            self.trace.actuator_force[k, i] = np.nan
            own = self._own[i]
            raised = own.warning[0, :, WARNING_COUNT] > self._before[i][0]
            self.stop(i, f"MuJoCo warning: {warning_message(raised)}", t_end)
        elif why == engine_loop.STOP_SCREEN and reason:
            self.stop(i, reason, t_end)

    def _law_of(self, i: int) -> tuple[int, int]:
        """The index of row ``i``'s law and its row in it."""
        j = next(j for j, (sl, _) in enumerate(self.laws) if sl.start <= i < sl.stop)
        return j, i - self.laws[j][0].start

    def _row_args(self) -> list[tuple]:
        """Every row's arguments of ``run_row`` after its stride (views of the row)."""
        tr, ids = self.trace, (self._wheel_at, self._contact_at, self._force_at)
        logs = {}
        for sl, law in self.laws:
            pairs = tr.add_diagnostics(sl, law)
            saturated = next(dst for dst, src in pairs if src is law.allocation.saturated)
            logs[sl.start] = (tr.out_log[sl.start], saturated)
        self._before = [own.warning[:, :, WARNING_COUNT].copy() for own in self._own]
        args = []
        shared = self._ref.shape[0] == 1
        for i, row in enumerate(self.rows):
            j, local = self._law_of(i)
            sl, law = self.laws[j]
            out_log, sat_log = logs[sl.start]
            args.append((
                engine_loop.row_plant(row, self.substeps),
                engine_loop.row_data(self._own[i], ids),
                (self._heading, self._nz, self._ref, self.inp, 0 if shared else i),
                engine_loop.law_row(law, local, self.inp[i : i + 1]),  # type: ignore[arg-type]
                (tr.state, tr.command, tr.actuator_force, tr.compute_us, tr.frames, out_log,
                 sat_log, local),
                (self._delay, self._supply, self._limits, self.steps, self._before[i]),
            ))  # fmt: skip
        return args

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
                self.fail(rows.start + fault.row, fault)
            if k == 0:
                self._records[j] = tr.add_diagnostics(rows, law)
            for dst, src in self._records[j]:
                dst[k] = src
            tr.command[k, rows] = law.voltage

    def _advance(self, k: int) -> None:
        """Step the running rows; stop those that warned, failed or ran away."""
        b, tr, t_end, j = self._stepper, self.trace, k * self.dt + self.dt, k + 1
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
                self.stop(i, why, t_end)
        if kern.screen(j, tr.state, self._limits, self.active, self._flags):
            for i in np.flatnonzero(self._flags).tolist():
                why = self.runaway(i, j)
                if why:
                    self.stop(i, why, t_end)

    def runaway(self, i: int, j: int) -> str:
        """Why row ``i``'s state at trace step ``j`` is beyond recovery, or ""."""
        tr = self.trace
        state = tr.base_qpos[j, i].tolist() + tr.base_qvel[j, i].tolist() + [tr.omega[j, i, 2]]
        return runaway(state, tr.wheel_speed[j, i].tolist(), self.rows[i].limits, self._rest[i])

    def report(self) -> None:
        """Tell ``on_stop`` about the rows stopped since it was last told."""
        stopped = self._unreported & ~self.active
        if self.on_stop is None or not stopped.any():
            return
        self._unreported &= self.active
        rows = np.flatnonzero(stopped).tolist()
        for i in rows:
            self.rows[i].steps = int(self.steps[i])
        self.on_stop(rows)

    def fail(self, i: int, fault: Fault) -> None:
        """Row i's controller broke its contract at this step: the row stops before its
        voltages reach the plant, its record ending with the step before."""
        r = self.rows[i]
        r.status, r.reason, r.traceback = "failed", fault.reason, fault.traceback
        self._deactivate(i)

    def stop(self, i: int, why: str, t_end: float) -> None:
        """Row ``i`` diverged (``why``) in the period that ends at ``t_end``."""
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
    return np.ascontiguousarray(np.stack([s.packed() for s in chosen]))


def _same(a: object, b: object) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in ("time", "q", "qdot", "qddot"))


def _read_only_inputs(inp: np.ndarray) -> tuple[np.ndarray, ...]:
    """Read-only views of a law's packed inputs as ``LawGuard.step`` takes them: q, q̇, φ̇,
    q_d, q̇_d, q̈_d."""
    views = lay.split(inp)
    for view in views:
        view.flags.writeable = False
    return views
