"""N ``ode`` plants stepped together behind the part of ``mujoco.batch.Batch`` a batch loop uses.

:class:`OdeBatch` offers ``bind(name)`` (per-row arrays (N, ·) of ``qpos``, ``qvel``,
``sensordata``, ``ctrl``, ``actuator_force``, ``xfrc_applied``, ``subtree_com``, ``xipos`` and
``time``, initialised from each plant's ``mjData``), ``step(ids, nstep, stage)``, ``status``,
``warning``, ``error(i)`` and ``forward(stage)``, so that
:class:`~omni_mj.experiment.engine.Engine` runs ode rows with its own row arithmetic.
A step integrates the rows' states with :class:`~omni_mj.sim.ode_plant.OdeRows`, the arithmetic
of :class:`~omni_mj.sim.ode_plant.OdePlant` alone, so every row gives the bits of its run alone:

* the voltage held is the row's ``ctrl`` (the loop clips it to the row's battery);
* the wrench is the row's own forces summed at the period start (``wrench_at``, as the plant
  alone does): a generalized force, so ``xfrc_applied`` (which a loop's
  :class:`~omni_mj.sim.plant_step.PlantStep` may write) is not read;
* no MuJoCo warning or error can arise (``status`` and ``warning`` stay 0); a non-finite state
  is the loop's runaway check to catch.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import mujoco
import numpy as np

from omni_mj.sim.ode_plant import OdePlant, OdeRows, wrench_at

__all__ = ["BOUND_FIELDS", "Batch", "OdeBatch"]

BOUND_FIELDS = (
    "qpos",
    "qvel",
    "sensordata",
    "ctrl",
    "actuator_force",
    "xfrc_applied",
    "subtree_com",
    "xipos",
    "time",
)
"""The ``mjData`` fields :meth:`OdeBatch.bind` offers, one row per plant."""


class Batch(Protocol):
    """The part of ``mujoco.batch.Batch`` a batch loop uses; :class:`OdeBatch` is one too.

    Attributes:
        status: Per row, 0 or the code of the error that stopped it, shape (N,).
        warning: Per row, MuJoCo's warnings' last info and counters, (N, mjNWARNING, 2).
    """

    status: np.ndarray
    warning: np.ndarray

    def bind(self, name: str) -> np.ndarray:
        """The rows' array (N, ·) of the ``mjData`` field ``name``, a view the batch steps."""
        ...

    def step(
        self, ids: Sequence[int] | np.ndarray | None = None, nstep: int = 1, stage: int = 0
    ) -> None:
        """Advance the rows ``ids`` (None: all) by ``nstep`` physics steps."""
        ...

    def forward(self, stage: int = 0) -> None:
        """Recompute the derived fields of every row."""
        ...

    def error(self, i: int) -> str:
        """The message of row ``i``'s error ("" if none)."""
        ...


class OdeBatch:
    """N ode plants of one scene layout and one physics step, stepped together.

    Args:
        plants: The rows' plants, each placed at its start (their states and ``mjData`` are
            copied; the plants themselves are not stepped).

    Raises:
        ValueError: The plants differ in ``mjData``'s layout or in the physics step.
    """

    def __init__(self, plants: Sequence[OdePlant]) -> None:
        first = plants[0].model
        for p in plants:
            if p.model.nq != first.nq or p.model.opt.timestep != first.opt.timestep:
                raise ValueError("OdeBatch: the plants differ in layout or physics step")
        self.n = len(plants)
        self._arrays = {
            name: np.array([np.asarray(getattr(p.data, name), dtype=float) for p in plants])
            for name in BOUND_FIELDS
        }
        self._rows = OdeRows(first, [p.dynamics for p in plants], [p.state for p in plants])
        self._forces = [(i, p.forces) for i, p in enumerate(plants) if p.forces]
        self._wrench = np.zeros((self.n, 3))
        self.status = np.zeros(self.n, dtype=np.int32)
        """Per row: 0 (an ode row never fails inside a step)."""
        self.warning = np.zeros((self.n, mujoco.mjtWarning.mjNWARNING.value, 2), dtype=np.int32)
        """Per row, MuJoCo's warnings' last info and counters (``mujoco.batch``'s layout): never
        raised here."""

    def bind(self, name: str) -> np.ndarray:
        """The rows' array of the ``mjData`` field ``name`` (one of :data:`BOUND_FIELDS`)."""
        if name not in self._arrays:
            raise KeyError(f"OdeBatch binds only {list(BOUND_FIELDS)}, not {name!r}")
        return self._arrays[name]

    def step(
        self, ids: Sequence[int] | np.ndarray | None = None, nstep: int = 1, stage: int = 0
    ) -> None:
        """Advance the rows ``ids`` (None: all) by ``nstep`` RK4 steps, voltage (``ctrl``) and
        wrench (of the period start) held; the new states are written into the arrays.

        ``stage`` is accepted for ``mujoco.batch.Batch``'s signature: every field an ode row has
        is current after the step."""
        del stage
        rows = None if ids is None else np.asarray(ids, dtype=int)
        a = self._arrays
        voltage = a["ctrl"] if rows is None else a["ctrl"][rows]
        t = a["time"]
        for i, forces in self._forces:  # a stopped row's wrench is not used
            self._wrench[i] = wrench_at(forces, float(t[i]))
        wrench = self._wrench if rows is None else self._wrench[rows]
        self._rows.advance(rows, voltage, wrench, nstep, t)
        self._rows.write(rows, voltage, a["qpos"], a["qvel"], a["sensordata"], a["actuator_force"])

    def forward(self, stage: int = 0) -> None:
        """Nothing to compute: the arrays hold each row's current state (``stage`` ignored)."""
        del stage

    def error(self, i: int) -> str:
        """The error of row ``i``: always "" (see :attr:`status`)."""
        del i
        return ""
