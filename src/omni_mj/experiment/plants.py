"""The plant's backend: the one place that tells the MuJoCo contact plant from the ode plant.

An experiment's ``[plant]`` is a :data:`~omni_mj.sim.plant.PlantVariant` tagged by its
``backend``; :func:`backend_of` turns it into a :class:`PlantBackend`, whose members are all
that an experiment does differently per backend:

* :meth:`~PlantBackend.parameters`: the plant's parameters (read from the compiled MJCF; an ode
  plant may take Table I instead);
* :meth:`~PlantBackend.feasibility`: the reference's demands against the plant's limits (the ode
  plant has no floor, hence no traction limit, and its RK4 step must be stable);
* :meth:`~PlantBackend.step`: what advances ``mjData`` by one control period (a
  :class:`~omni_mj.sim.plant_step.PlantStep`, or an :class:`~omni_mj.sim.ode_plant.OdePlant`,
  which writes the paper's own world into the same ``mjData`` so that nothing downstream
  changes);
* :attr:`~PlantBackend.batchable` and :attr:`~PlantBackend.batch_group`: whether its runs can
  share a batch, and what the rows of one batch must share besides their layout and timing.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol

import mujoco

from omni_mj.errors import ConfigError
from omni_mj.experiment.feasibility import Feasibility, check_reference
from omni_mj.robot import ode
from omni_mj.robot.dynamics import NominalModel, make_nominal
from omni_mj.robot.params import Params
from omni_mj.sim.disturbances import DisturbanceConfig
from omni_mj.sim.model_params import params_from_model
from omni_mj.sim.ode_plant import OdePlant
from omni_mj.sim.plant import MujocoVariant, OdeVariant, PlantVariant
from omni_mj.sim.plant_step import PlantStep
from omni_mj.sim.references import Trajectory

__all__ = ["MujocoBackend", "OdeBackend", "PlantBackend", "backend_of"]


class PlantBackend(Protocol):
    """What an experiment does differently per plant backend."""

    @property
    def batchable(self) -> bool:
        """Whether its runs can step in a batch (:mod:`omni_mj.experiment.batched`)."""
        ...

    @property
    def batch_group(self) -> tuple[str, str]:
        """What every row of one batch must share: the backend and, for ``ode``, its model
        (the batch evaluates its rows in one pass)."""
        ...

    def parameters(self, model: mujoco.MjModel) -> Params:
        """The plant's parameters, its battery not yet applied.

        Args:
            model: The compiled plant.
        """
        ...

    def feasibility(
        self, reference: Trajectory, params: Params, duration: float, physics_step: float
    ) -> Feasibility:
        """The reference's demands against the plant's limits.

        Args:
            reference: The trajectory q_d(t).
            params: The plant's parameters (its battery applied).
            duration: The run's duration [s].
            physics_step: The physics step [s].

        Raises:
            ConfigError: The plant cannot be stepped at ``physics_step``.
        """
        ...

    def step(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        params: Params,
        disturbances: DisturbanceConfig,
    ) -> PlantStep:
        """The plant step of one run, on its private ``model`` and ``data``.

        Args:
            model: The run's copy of the compiled plant (its timestep the physics step).
            data: Its data, placed at the start pose.
            params: The plant's parameters (its battery applied).
            disturbances: The experiment's wrenches and battery schedule.
        """
        ...


@dataclasses.dataclass(frozen=True)
class MujocoBackend:
    """The MuJoCo contact plant: rollers on a floor of friction μ, stepped by MuJoCo."""

    plant: MujocoVariant

    @property
    def batchable(self) -> bool:
        """True: a ``mujoco.batch.Batch`` steps the rows."""
        return True

    @property
    def batch_group(self) -> tuple[str, str]:
        """``("mujoco", "")``: every MuJoCo plant of one layout shares a batch."""
        return ("mujoco", "")

    def parameters(self, model: mujoco.MjModel) -> Params:
        """Read from the compiled variant."""
        return params_from_model(model)

    def feasibility(
        self, reference: Trajectory, params: Params, duration: float, physics_step: float
    ) -> Feasibility:
        """Voltage, speed and traction (μ N_k of each wheel) along the reference."""
        del physics_step  # MuJoCo's contacts are stepped at any step the config accepts
        return check_reference(reference, params, duration, self.plant.floor_friction)

    def step(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        params: Params,
        disturbances: DisturbanceConfig,
    ) -> PlantStep:
        """A :class:`PlantStep`: battery, wrench and MuJoCo's substeps."""
        del params  # the compiled model is the plant
        return PlantStep(model, data, disturbances.forces, disturbances.supply_voltage_changes)


NO_FLOOR_FRICTION = 1.0
"""μ the ode plant's feasibility check passes on: it only picks the wheel with the largest
traction demand per unit load (the same wheel for any μ > 0); the ode plant has no floor, so
the limit is then infinite."""


@dataclasses.dataclass(frozen=True)
class OdeBackend:
    """The paper's own world: the model ``ode_model`` integrated by RK4 at the physics step
    with the motors of eq. 5; no contact, no slip."""

    plant: OdeVariant

    @property
    def batchable(self) -> bool:
        """True: an :class:`~omni_mj.sim.ode_batch.OdeBatch` steps the rows."""
        return True

    @property
    def batch_group(self) -> tuple[str, str]:
        """``("ode", ode_model)``: one batch evaluates one model for all its rows."""
        return ("ode", self.plant.ode_model)

    def parameters(self, model: mujoco.MjModel) -> Params:
        """Read from the compiled variant (scales carry over), or Table I for ``ode_params =
        "table1"``."""
        return Params.table1() if self.plant.ode_params == "table1" else params_from_model(model)

    def dynamics(self, params: Params, physics_step: float) -> NominalModel:
        """The ode plant's model (its input the axle torque: no folded back-EMF).

        Raises:
            ConfigError: RK4 at ``physics_step`` [s] would be unstable for this model.
        """
        dynamics = make_nominal(self.plant.ode_model, params)
        fastest = ode.fastest_time_constant(dynamics)
        if physics_step > ode.RK4_STABILITY * fastest:
            raise ConfigError(
                f"timing.physics_step = {physics_step:g} s is too long for the ode plant "
                f"({self.plant.ode_model} model, {self.plant.ode_params} parameters): its fastest "
                f"time constant is {fastest:.3g} s and RK4 needs a step "
                f"≤ {ode.RK4_STABILITY * fastest:.3g} s"
            )
        return dynamics

    def feasibility(
        self, reference: Trajectory, params: Params, duration: float, physics_step: float
    ) -> Feasibility:
        """Voltage and speed along the reference (an unlimited supply has made ``Vs`` and the
        no-load speed infinite already); no traction limit. Checks the RK4 step too."""
        feas = check_reference(reference, params, duration, NO_FLOOR_FRICTION)
        self.dynamics(params, physics_step)
        return dataclasses.replace(feas, traction_limit=math.inf)

    def step(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        params: Params,
        disturbances: DisturbanceConfig,
    ) -> PlantStep:
        """An :class:`OdePlant` at the model's timestep, its battery the variant's."""
        return OdePlant(
            model,
            data,
            self.dynamics(params, float(model.opt.timestep)),
            disturbances.forces,
            disturbances.supply_voltage_changes,
            self.plant.supply_voltage,
        )


def backend_of(plant: PlantVariant) -> PlantBackend:
    """The backend of a ``[plant]`` variant (by its class, the tag ``backend``)."""
    if isinstance(plant, OdeVariant):
        return OdeBackend(plant)
    return MujocoBackend(plant)
