"""The MuJoCo domain, in the spirit of a dm_control suite domain.

The MJCF robot and its variants made by editing an ``MjSpec`` (:mod:`~omni_mj.sim.plant`), its
parameters measured on the compiled model (:mod:`~omni_mj.sim.model_params`), read-only
accessors over the physics (:mod:`~omni_mj.sim.physics`), what happens to the plant in one
control period — battery, wrench, substeps — shared by every front door
(:mod:`~omni_mj.sim.plant_step`), the ``ode`` backend's plant step, the paper's own world written
into the same ``mjData`` (:mod:`~omni_mj.sim.ode_plant`), the dm_control Task and Environment
(:mod:`~omni_mj.sim.task`), the references to track (:mod:`~omni_mj.sim.references`) and the
disturbances (:mod:`~omni_mj.sim.disturbances`).
"""

from omni_mj.sim import plant, references
from omni_mj.sim.disturbances import DisturbanceConfig, ForceConfig
from omni_mj.sim.model_params import params_from_model
from omni_mj.sim.ode_plant import OdePlant
from omni_mj.sim.physics import OmniPhysics
from omni_mj.sim.plant import PlantVariant, load_model
from omni_mj.sim.plant_step import PlantStep
from omni_mj.sim.task import TrackingTask, make_environment

__all__ = [
    "DisturbanceConfig",
    "ForceConfig",
    "OdePlant",
    "OmniPhysics",
    "PlantStep",
    "PlantVariant",
    "TrackingTask",
    "load_model",
    "make_environment",
    "params_from_model",
    "plant",
    "references",
]
