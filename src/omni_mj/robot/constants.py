"""Physical constants of the robot, each with its source.

Everything numeric that more than one module needs lives here. Sources:

* "Table I" is Table I of Wang, Chen & Ouyang, *Adaptive Sliding Mode Controller with Single
  Parameter Approximation for Four-wheel Omnidirectional Mobile Robots* (the paper).
* "eq. (2)" is the paper's kinematic model; DESIGN §1 shows that its rows correspond to the
  body-frame wheel angles ``ALPHA`` below.
* "DESIGN" is ``docs/DESIGN.md`` of this repository (the project's technical notes).
"""

from __future__ import annotations

import numpy as np

# --- Geometry (Table I, eq. 2) -------------------------------------------------------------
WHEEL_RADIUS: float = 0.1
"""r, wheel radius [m] (Table I)."""

WHEEL_DISTANCE: float = 0.225
"""l, distance from the body centre to each wheel centre [m] (Table I)."""

DELTA1_DEG: float = 45.0
"""δ1 of eq. (2) [deg]."""

DELTA2_DEG: float = 30.0
"""δ2 of eq. (2) [deg]."""

WHEEL_ANGLES: np.ndarray = np.deg2rad(
    [DELTA1_DEG, 180.0 - DELTA2_DEG, 180.0 + DELTA2_DEG, 360.0 - DELTA1_DEG]
)
"""α_k, body-frame angle of wheel k = 1..4 [rad]: [45°, 150°, 210°, 315°] (DESIGN §1)."""

N_WHEELS: int = 4
N_DOF: int = 3
"""Generalized coordinates q = [X, Y, θ]."""

# --- Mass properties of Table I (kept verbatim; see DESIGN §3 for why the plant differs) ----
TABLE1_MASS: float = 23.0
"""m, total mass [kg] (Table I)."""

TABLE1_J: float = 33.3e-7
"""J, yaw inertia [kg m²] (Table I: 33.3 g·cm²; implausibly small, DESIGN §3)."""

TABLE1_JW: float = 0.8e-7
"""Jw, wheel inertia [kg m²] (Table I: 0.8 g·cm²; implausibly small, DESIGN §3)."""

TABLE1_FV: float = 1.86
"""Fv, viscous friction of the drive axis [N m s/rad] (Table I)."""

# --- Motor (Table I, eq. 4-5) ---------------------------------------------------------------
MOTOR_KT: float = 0.0259
"""Kt, torque constant [N m/A] (Table I)."""

MOTOR_KB: float = 0.0259
"""Kb, back-EMF constant [V s/rad] (Table I)."""

GEAR_RATIO: float = 22.0
"""n, gear ratio (Table I)."""

MOTOR_RA: float = 0.611
"""Ra, armature resistance [Ω] (Table I)."""

SUPPLY_VOLTAGE: float = 24.0
"""Vs, battery voltage [V] (Table I)."""

GRAVITY: float = 9.81
"""Standard gravity [m/s²], as in the MJCF scene's default."""
