"""The runs an engine steps together, and the batch that holds their plants.

Each :class:`Row` is one run: a plant placed at q0 (its own model: per-cell masses, damping,
friction), its runaway limits, noise generator, delay and reference. :func:`open_batch` puts
the rows' plants into one persistent ``mujoco.batch.Batch`` (``Batch.set_models``), or an
:class:`~omni_mj.sim.ode_batch.OdeBatch` for ``ode`` plants, each row's state copied from its
``mjData``; each row's :class:`~omni_mj.sim.plant_step.PlantStep` (battery schedule, wrench) then
writes into its row of the batch.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from types import SimpleNamespace

import mujoco
import mujoco.batch
import numpy as np

from omni_mj.experiment.results import Status
from omni_mj.experiment.runaway import LoopLimits
from omni_mj.experiment.trace import ReferenceSamples
from omni_mj.sim.ode_batch import Batch, OdeBatch
from omni_mj.sim.ode_plant import OdePlant
from omni_mj.sim.plant_step import WARNING_NAMES, PlantStep, substeps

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


WARNING_COUNT = 1
"""Where a batch (and :class:`DataStepper`) keeps each warning's counter: ``warning`` is
(N, mjNWARNING, (lastinfo, number)). MuJoCo resets a row's data on a bad qpos, qvel or qacc and
counts the warning."""


class DataStepper:
    """One MuJoCo plant's own ``mjData`` behind the part of ``mujoco.batch.Batch`` the engine
    uses (a single run, N = 1): stepped in place by
    :func:`~omni_mj.sim.plant_step.substeps` (``mj_step2, mj_step × (n − 1), mj_step1``:
    ``Batch.step(stage=mjSTAGE_VEL)``'s sequence, without a batch's load and store of the state
    around each call, ~14 µs a period).

    Args:
        model: The plant.
        data: Its data, placed and forwarded (:func:`~omni_mj.experiment.runner.make_plant`).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        lastinfo = data.warning.lastinfo  # mjWarningStat is {int lastinfo; int number}
        n = len(lastinfo)
        self.warning = np.lib.stride_tricks.as_strided(lastinfo, (1, n, 2), (0, 8, 4))
        """A view (1, mjNWARNING, (lastinfo, number)) of the data's warnings: the batch's."""
        self.status = np.zeros(1, dtype=np.int32)
        """Never an error: a failed step warns (and MuJoCo resets the data)."""

    def bind(self, name: str) -> np.ndarray:
        """The data's field ``name`` as a (1, …) view."""
        return np.asarray(getattr(self.data, name))[None]

    def step(self, ids: np.ndarray | None = None, nstep: int = 1, stage: object = None) -> None:
        """``nstep`` physics steps (the fields of the new state computed, as mjSTAGE_VEL)."""
        if ids is None or len(ids):
            substeps(self.model, self.data, nstep)

    def error(self, i: int) -> str:
        """No step fails with an error here."""
        return ""


Stepper = Batch | DataStepper
"""What the engine steps its rows in."""


def open_batch(rows: Sequence[Row], nthread: int) -> Stepper:
    """A persistent batch over the rows' models, each row's state copied from its data (an
    :class:`~omni_mj.sim.ode_batch.OdeBatch` when the rows' plants are ode plants); one MuJoCo
    plant alone is stepped in its own data (:class:`DataStepper`)."""
    ode_rows = [isinstance(r.plant, OdePlant) for r in rows]
    if any(ode_rows) and not all(ode_rows):
        raise ValueError("a batch holds ode plants or MuJoCo plants, not both")
    if len(rows) == 1 and not ode_rows[0]:
        return DataStepper(rows[0].model, rows[0].data)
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
