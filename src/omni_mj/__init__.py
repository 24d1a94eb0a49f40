"""omni_mj: a MuJoCo testbed for trajectory-tracking control of a four-omniwheel robot.

Layers (dm_control style): :mod:`omni_mj.plant` (the MJCF and its variants) →
:mod:`omni_mj.physics` (read-only accessors) → :mod:`omni_mj.task` (dm_control Task/Environment)
→ :mod:`omni_mj.runner` (the loop) ↔ :mod:`omni_mj.controllers` (never see MuJoCo), with the
nominal models in :mod:`omni_mj.dynamics`. Results are data (:class:`omni_mj.results.RunResult`)
consumed by :mod:`omni_mj.metrics`, :mod:`omni_mj.figures` and :mod:`omni_mj.recording`.
"""

__version__ = "0.1.0"
