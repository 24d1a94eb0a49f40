"""The robot on paper: no MuJoCo here.

Table I and the parameters of a robot (:class:`Params`), the wheel kinematics of eq. (1)–(2)
(:mod:`~omni_mj.robot.kinematics`), the DC motor of eq. (4)–(5) (:mod:`~omni_mj.robot.motor`),
and the nominal dynamics ``D q̈ + C q̇ = B τ`` of eq. (3)–(8), as derived and as printed
(:mod:`~omni_mj.robot.dynamics`), and the RK4 step that integrates them as the ode plant
(:mod:`~omni_mj.robot.ode`). The controllers' nominal model and the ode plant are built from
these; the MuJoCo plant is measured against them.
"""

from omni_mj.robot import constants, dynamics, kinematics, motor, ode
from omni_mj.robot.dynamics import DerivedModel, NominalModel, make_nominal
from omni_mj.robot.params import Params

__all__ = [
    "DerivedModel",
    "NominalModel",
    "Params",
    "constants",
    "dynamics",
    "kinematics",
    "make_nominal",
    "motor",
    "ode",
]
