"""omni_mj: a MuJoCo testbed for trajectory-tracking control of a four-omniwheel robot.

One subpackage per layer; imports run one way, from the top of this list to the bottom
(import-linter checks it in ``make lint``):

- :mod:`omni_mj.cli`: the ``omni-mj`` command.
- :mod:`omni_mj.paper`: model validation, controller cost, the paper's claims and the report.
- :mod:`omni_mj.sweep` and :mod:`omni_mj.viz`: parameter sweeps; figures and Rerun recordings.
  Beside them :mod:`omni_mj.gym`, the Gymnasium env (the optional ``gym`` extra: nothing else
  imports it).
- :mod:`omni_mj.experiment`: experiment files, the closed-loop runner, results, metrics, storage.
- :mod:`omni_mj.sim` (the MuJoCo domain: plant, accessors, task, references) and
  :mod:`omni_mj.controllers` (the control laws, which never see MuJoCo), side by side.
- :mod:`omni_mj.robot`: the robot on paper: parameters, kinematics, motor, nominal dynamics.
- :mod:`omni_mj.errors`, :mod:`omni_mj.checks`, :mod:`omni_mj.resources`: shared by all.
"""

__version__ = "0.1.0"
