"""Base types shared by all controllers: measurement, reference, output, switching function.

Controllers never touch MuJoCo. Each one reads a :class:`Measurement` (what encoders and a pose
estimate give: ``q``, ``q̇`` and wheel speeds ``φ̇``) and a :class:`Reference`, and returns terminal
voltages for the four motors (DESIGN §5). Internally every controller computes a generalized
force ``T`` [N, N, N m] and hands it to :class:`omni_mj.controllers.allocation.Allocator`
(:meth:`Controller.output`). The built-in controllers are written once over a batch of rows
(:mod:`omni_mj.controllers.batch`); ``compute`` runs them with one row. A plugin controller
subclasses :class:`Controller` (``compute``, ``reset``, ``gains_type``) and is batched by a
loop over its rows.

Every controller's diagnostics contain at least :data:`COMMON_DIAGNOSTICS`. The tracking error
is ``e = q_d − q`` component-wise (eq. 9); θ is unwrapped on both sides, so no angle wrapping.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from omni_mj import checks
from omni_mj.controllers.allocation import Allocator
from omni_mj.robot.dynamics import NominalModel

COMMON_DIAGNOSTICS: tuple[str, ...] = (
    "e",
    "edot",
    "s",
    "T",
    "tau",
    "voltage_request",
    "saturated",
)
"""Keys present in every controller's ``ControlOutput.diagnostics``."""


@dataclass(frozen=True)
class Measurement:
    """What the controller may read at one control instant.

    Attributes:
        q: Pose [X, Y, θ] in the world frame [m, m, rad], shape (3,).
        qdot: World-frame velocity [m/s, m/s, rad/s], shape (3,).
        wheel_speed: Wheel speeds φ̇ from the encoders [rad/s], shape (4,).
    """

    q: np.ndarray
    qdot: np.ndarray
    wheel_speed: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", checks.frozen(self.q, "Measurement.q", 3))
        object.__setattr__(self, "qdot", checks.frozen(self.qdot, "Measurement.qdot", 3))
        speed = checks.frozen(self.wheel_speed, "Measurement.wheel_speed", 4)
        object.__setattr__(self, "wheel_speed", speed)


@dataclass(frozen=True)
class Reference:
    """Desired trajectory sample.

    Attributes:
        q: Desired pose q_d [m, m, rad], shape (3,).
        qdot: Desired velocity q̇_d [m/s, m/s, rad/s], shape (3,).
        qddot: Desired acceleration q̈_d [m/s², m/s², rad/s²], shape (3,).
    """

    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", checks.frozen(self.q, "Reference.q", 3))
        object.__setattr__(self, "qdot", checks.frozen(self.qdot, "Reference.qdot", 3))
        object.__setattr__(self, "qddot", checks.frozen(self.qddot, "Reference.qddot", 3))


@dataclass(frozen=True)
class ControlOutput:
    """Result of one control step.

    Attributes:
        voltage: Terminal voltage per motor after clipping to ±Vs [V], shape (4,).
        diagnostics: Controller internals for logging; always contains
            :data:`COMMON_DIAGNOSTICS` (``e``, ``edot``, ``s``, ``T`` (3,); ``tau``,
            ``voltage_request`` (4,); ``saturated`` (4,) bool), plus controller-specific keys.
    """

    voltage: np.ndarray
    diagnostics: dict[str, np.ndarray | float]


class Controller(abc.ABC):
    """A discrete-time trajectory-tracking controller with period ``dt``.

    ``compute`` must be called exactly once per control period: controllers with internal state
    (adaptive laws, integrators) advance it by ``dt`` on every call.

    Args:
        nominal: Nominal model (``omni_mj.robot.dynamics.NominalModel``): ``.params``, ``D(q)``,
            ``C(q, qdot)``, ``B(q)``, ``inverse(q, qdot, qddot)``.
        dt: Control period [s], finite and > 0.
        gains: The controller's gains (a ``gains_type`` instance, or None for its defaults):
            the third argument of every controller's constructor, kept by the subclass.
    """

    name: ClassVar[str] = "controller"
    """The name the registry knows this controller by (``type`` in an experiment file)."""
    gains_type: ClassVar[type] = object
    """The frozen dataclass of this controller's gains; ``gains_type()`` gives the defaults, and
    the constructor takes an instance as its third argument (``cls(nominal, dt, gains)``)."""

    def __init__(self, nominal: NominalModel, dt: float, gains: object = None) -> None:
        del gains  # a subclass keeps its own (see ``gains_type``)
        dt = checks.positive(f"{type(self).__name__}: dt", dt)
        self.nominal = nominal
        self.params = nominal.params
        self.dt = dt
        self.allocator = Allocator(nominal)

    @abc.abstractmethod
    def reset(self) -> None:
        """Restore the initial internal state (adaptive parameters, integrators)."""

    @abc.abstractmethod
    def compute(self, t: float, meas: Measurement, ref: Reference) -> ControlOutput:
        """Compute the motor voltages for one control period.

        Args:
            t: Time [s] (informational; the controllers' laws are time-invariant).
            meas: Current measurement.
            ref: Reference at time ``t``.

        Returns:
            Clipped voltages and diagnostics.
        """

    def output(
        self,
        meas: Measurement,
        e: np.ndarray,
        edot: np.ndarray,
        s: np.ndarray,
        T: np.ndarray,
        extra: dict[str, np.ndarray | float] | None = None,
    ) -> ControlOutput:
        """Allocate ``T`` to clipped voltages and assemble the common diagnostics: the helper a
        per-row controller's ``compute`` returns through.

        Args:
            meas: This step's measurement (the allocation reads ``q`` and ``wheel_speed``).
            e, edot: Tracking error and its rate (eq. 9), (3,).
            s: The sliding variable the law used, (3,).
            T: Generalized force [N, N, N m], (3,).
            extra: Controller-specific diagnostics, added to the common ones.
        """
        alloc = self.allocator(T, meas.q, meas.wheel_speed)
        diagnostics: dict[str, np.ndarray | float] = {
            "e": e,
            "edot": edot,
            "s": s,
            "T": T,
            "tau": alloc.tau,
            "voltage_request": alloc.voltage_request,
            "saturated": alloc.saturated,
        }
        if extra:
            diagnostics.update(extra)
        return ControlOutput(voltage=alloc.voltage, diagnostics=diagnostics)


def switching(s: np.ndarray, boundary_layer: float) -> np.ndarray:
    """Switching function: ``sgn(s)`` if ``boundary_layer == 0``, else ``sat(s/Φ)``.

    ``sgn(0) = 0`` (numpy's sign). ``sat(x) = clip(x, -1, 1)``.
    """
    if boundary_layer > 0.0:
        return np.clip(s / boundary_layer, -1.0, 1.0)
    return np.sign(s)
