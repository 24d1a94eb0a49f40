"""Is a reference feasible for the robot? Nominal inverse dynamics along it (DESIGN §2, §7).

Along q_d(t) (no tracking error), the exact no-slip model gives the generalized force
``T = D q̈_d + C q̇_d``, the wheel torques ``τ = B⁺T``, the wheel speeds ``φ̇ = g q̇_d / r``, the
voltages of eq. (5) ``V = (Ra/(Kt n)) τ + Kb n φ̇`` and the traction force each wheel must pass
to the floor ``f = (τ − Jw φ̈ − Fv φ̇)/r`` (eq. 6). The limits: ``|V| ≤ Vs``, and
``|f_k| ≤ μ N_k`` with the static normal load ``N_k`` of each wheel (:func:`static_wheel_loads`:
not m g / 4, because the wheels are not placed symmetrically about the centre of mass).

The cost does not grow with the duration: the demands repeat after the reference's
:attr:`~omni_mj.sim.references.Trajectory.demand_period`, so one period is sampled (at least
:data:`MIN_SPAN`); a reference whose demands never repeat is sampled over its first
:data:`NONPERIODIC_SPAN`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from omni_mj import checks
from omni_mj.robot.constants import GRAVITY
from omni_mj.robot.motor import max_wheel_speed, motor_voltage
from omni_mj.robot.params import Params
from omni_mj.sim.references import Trajectory

MIN_SPAN = 1.0
"""Shortest span sampled [s] (unless the run is shorter): a constant or fast-repeating demand."""
NONPERIODIC_SPAN = 60.0
"""Span sampled of a reference whose demands never repeat exactly [s] (a bounded sample)."""


def sampled_span(reference: Trajectory, duration: float) -> float:
    """The time span [s] of ``reference`` whose demands stand for ``[0, duration]``."""
    period = reference.demand_period
    if period is None:
        return min(duration, NONPERIODIC_SPAN)
    return min(duration, max(period, MIN_SPAN))


@dataclasses.dataclass(frozen=True)
class Feasibility:
    """Peak demands of a reference against the robot's limits (all positive numbers).

    Attributes:
        peak_voltage: max |V| [V]; limit ``voltage_limit`` (= Vs).
        peak_wheel_speed: max |φ̇| [rad/s]; limit ``wheel_speed_limit`` (no-load speed at Vs).
        peak_traction: max |f_k| [N] of the wheel closest to slipping; limit ``traction_limit``
            (μ N_k of that wheel).
    """

    peak_voltage: float
    voltage_limit: float
    peak_wheel_speed: float
    wheel_speed_limit: float
    peak_traction: float
    traction_limit: float

    @property
    def feasible(self) -> bool:
        """True when every peak is within its limit."""
        return (
            self.peak_voltage <= self.voltage_limit
            and self.peak_wheel_speed <= self.wheel_speed_limit
            and self.peak_traction <= self.traction_limit
        )

    def describe(self) -> str:
        """One line per demand, e.g. ``peak wheel voltage 12.3 V of 24 V``."""
        return (
            f"peak wheel voltage {self.peak_voltage:.2f} V (limit {self.voltage_limit:.2f} V), "
            f"peak wheel speed {self.peak_wheel_speed:.2f} rad/s (limit "
            f"{self.wheel_speed_limit:.2f} rad/s), peak traction force {self.peak_traction:.1f} N "
            f"per wheel (friction limit {self.traction_limit:.1f} N)"
        )


def static_wheel_loads(params: Params) -> np.ndarray:
    """Static normal load of each wheel [N], shape (4,): force and moment balance.

    ``Σ N_k = m g``, ``Σ N_k x_k = 0``, ``Σ N_k y_k = 0`` with the wheel contact points
    ``(l cos α_k, l sin α_k)`` and the centre of mass at the origin; of the solutions of these three
    equations for four wheels, the minimum-norm one (exact for a layout symmetric about the x axis,
    as this one: N = [0.2753, 0.2247, 0.2247, 0.2753] m g).
    """
    A = np.vstack([np.ones(4), params.l * np.cos(params.alpha), params.l * np.sin(params.alpha)])
    return np.linalg.pinv(A) @ np.array([params.m * GRAVITY, 0.0, 0.0])


def check_reference(
    reference: Trajectory,
    params: Params,
    duration: float,
    friction: float,
    dt: float = 0.005,
) -> Feasibility:
    """Evaluate the demands of ``reference`` over ``[0, duration]`` with plant ``params``.

    Only :func:`sampled_span` of it is sampled: one period of the demands (they repeat), so a
    one-hour circle costs what a 20 s one does.

    Args:
        reference: The trajectory.
        params: Parameters of the plant (use the exact plant: this is about physics).
        duration: Time span of the run [s].
        friction: Floor friction coefficient μ.
        dt: Sampling step [s] (finite differences of φ̇ for φ̈).
    """
    times = np.arange(0.0, sampled_span(reference, duration) + dt / 2, dt)
    q, qd, qdd = reference.sample(times)
    tau, phid = _wheel_demands(params, q, qd, qdd)
    phidd = np.zeros_like(phid)
    phidd[1:] = (phid[1:] - phid[:-1]) / dt  # the first sample has no φ̈
    volts = np.abs(motor_voltage(tau, phid, params)).max(axis=1)
    speeds = np.abs(phid).max(axis=1)
    forces = np.abs((tau - params.Jw * phidd - params.Fv * phid) / params.r)
    forces = forces[1:] if len(forces) > 1 else forces
    grip = friction * static_wheel_loads(params)
    worst = int(np.argmax(forces.max(axis=0) / grip))
    return Feasibility(
        peak_voltage=float(volts.max()),
        voltage_limit=float(params.Vs),
        peak_wheel_speed=float(speeds.max()),
        wheel_speed_limit=float(max_wheel_speed(params)),
        peak_traction=float(forces[:, worst].max()),
        traction_limit=float(grip[worst]),
    )


def _wheel_demands(
    params: Params, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Wheel torques ``τ = B⁺(θ) T`` [N m] and no-slip speeds ``φ̇ = g(θ) q̇_d / r`` [rad/s] of
    the exact no-slip model (:class:`~omni_mj.robot.dynamics.DerivedModel`) along samples of
    shape (N, 3), all at once; each of shape (N, 4).

    The same arithmetic as ``DerivedModel(params).inverse`` and ``pinv(B)`` per sample (the
    same numbers, bit for bit), on stacks of matrices instead of a Python loop.

    Raises:
        ValueError: A sample is not finite (the message of :func:`omni_mj.checks.array`).
    """
    for name, x in (("q", q), ("qdot", qd), ("qddot", qdd)):
        if not np.isfinite(x).all():
            checks.array(x[np.flatnonzero(~np.isfinite(x).all(axis=1))[0]], name, 3)
    angle = np.asarray(params.alpha, dtype=float)[None, :] + q[:, 2:3]  # α_k + θ, (N, 4)
    sin, cos = np.sin(angle), np.cos(angle)
    G = np.stack([-sin, cos, np.full_like(sin, float(params.l))], axis=2)  # g(θ), (N, 4, 3)
    dG = np.stack([-cos, -sin, np.zeros_like(sin)], axis=2)  # ∂g/∂θ
    Gt = np.swapaxes(G, 1, 2)
    GtG = Gt @ G
    kw, kd = params.Jw / params.r**2, params.Fv / params.r**2
    D = params.M + kw * GtG
    C = (kw * qd[:, 2])[:, None, None] * (Gt @ dG) + kd * GtG
    T = (D @ qdd[:, :, None])[:, :, 0] + (C @ qd[:, :, None])[:, :, 0]
    tau = (np.linalg.pinv(Gt / params.r) @ T[:, :, None])[:, :, 0]
    phid = (G @ qd[:, :, None])[:, :, 0] / params.r
    return tau, phid
