"""The ode batch (omni_mj.sim.ode_batch): rows stepped together write, into their bound arrays,
the very bits each plant alone writes into its mjData (state, sensors, torques, clock), with
their own voltages and wrenches; the rows not stepped stay as they were."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from omni_mj.robot.dynamics import DerivedModel
from omni_mj.sim.model_params import params_from_model
from omni_mj.sim.ode_batch import BOUND_FIELDS, OdeBatch
from omni_mj.sim.ode_plant import OdePlant
from omni_mj.sim.plant_step import forward_unactuated, place


@dataclasses.dataclass(frozen=True)
class _Force:
    kind: str = "step"
    value: tuple[float, ...] = (4.0, -2.0, 0.5)
    start: float = 0.01
    width: float = 0.0
    frequency: float = 0.0


PUSH = [_Force()]


def _plants(model: mujoco.MjModel) -> list[OdePlant]:
    params = params_from_model(model)
    out = []
    for i, forces in enumerate([(), PUSH, ()]):
        data = mujoco.MjData(model)
        place(model, data, (0.1 * i, -0.2, 0.3 * i))
        forward_unactuated(model, data)
        dyn = DerivedModel(params.replace(m=params.m * (1 + 0.2 * i)))
        out.append(OdePlant(model, data, dyn, forces, supply=math.inf))
    return out


def _assert_rows_are_the_plants(batch: OdeBatch, plants: list[OdePlant]) -> None:
    for name in ("qpos", "qvel", "sensordata", "actuator_force", "ctrl"):
        for i, p in enumerate(plants):
            np.testing.assert_array_equal(batch.bind(name)[i], getattr(p.data, name), name)
    np.testing.assert_array_equal(batch.bind("time"), [p.data.time for p in plants])


def test_rows_stepped_together_are_the_plants_stepped_alone(nominal_model):
    alone, rows = _plants(nominal_model), _plants(nominal_model)
    batch = OdeBatch(rows)
    volts = np.array([[6.0, -3.0, 4.0, -5.0], [1.0, 2.0, 3.0, 4.0], [-8.0, 0.0, 8.0, 2.0]])
    for k in range(30):
        ids = None if k < 20 else [0, 2]  # row 1 stops at step 20
        for i in ids or range(3):
            alone[i](volts[i] * (1 + 0.01 * k), 2)
        for i in ids or range(3):
            batch.bind("ctrl")[i] = volts[i] * (1 + 0.01 * k)
        frozen = batch.bind("qpos")[1].copy()
        batch.step(ids=ids, nstep=2)
        if ids is not None:
            np.testing.assert_array_equal(batch.bind("qpos")[1], frozen)
    _assert_rows_are_the_plants(batch, alone)
    assert not batch.status.any() and not batch.warning.any() and batch.error(0) == ""


def test_it_binds_the_fields_a_batch_loop_uses_and_refuses_others(nominal_model):
    batch = OdeBatch(_plants(nominal_model))
    assert {name: batch.bind(name).shape[0] for name in BOUND_FIELDS} == dict.fromkeys(
        BOUND_FIELDS, 3
    )
    with pytest.raises(KeyError, match="OdeBatch binds only"):
        batch.bind("qacc")
