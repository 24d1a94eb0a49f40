"""From generalized force ``T`` to motor terminal voltages (DESIGN §5). Pure functions.

1. Wheel torques, minimum-norm over the 4 wheels::

       τ = B⁺(θ) T,   B⁺ = Bᵀ (B Bᵀ)⁻¹          (B = gᵀ/r, 3×4, full row rank)

   which equals ``r g (gᵀg)⁻¹ T`` for the derived model. Among all τ with ``B τ = T`` it has the
   least ``‖τ‖₂`` (the 4th wheel's freedom is an internal squeeze that does no work on the body).
2. Terminal voltage from eq. (5) solved for the input, with the *measured* wheel speed φ̇::

       V = (Ra / (Kt n)) τ + Kb n φ̇

   so the back-EMF is compensated here and ``T`` is a purely mechanical force.
3. Saturation: ``V`` is clipped to ``±Vs``; a wheel is flagged ``saturated`` when
   ``|V_request| > Vs``. Clipping is real: the applied τ then differs from the requested one.

If the nominal model folds the back-EMF into its damping (``DerivedModel(back_emf=True)``:
``T = B τ_V`` with ``τ_V = (Kt n/Ra) V``), step 2 must not compensate it again: then
``V = (Ra/(Kt n)) τ`` (``back_emf=False`` below). :class:`Allocator` picks this from the model.

:func:`allocate` is the reference implementation (any ``B``). :class:`Allocator` is the per-step
fast path used by the controllers: when ``B(q) = R(θ) B(0)`` (true of both nominal models, since
``gᵀ(θ) = R(θ) gᵀ(0)``, DESIGN §1) then ``B⁺(θ) = B⁺(0) Rᵀ(θ)``, so no per-step solve is needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from omni_mj.robot.motor import motor_voltage


@dataclass(frozen=True)
class Allocation:
    """Result of :func:`allocate`.

    Attributes:
        voltage: Clipped terminal voltages [V], shape (4,).
        tau: Requested wheel torques τ = B⁺T [N m], shape (4,).
        voltage_request: Voltages before clipping [V], shape (4,).
        saturated: ``|voltage_request| > Vs`` per wheel, shape (4,) bool.
    """

    voltage: np.ndarray
    tau: np.ndarray
    voltage_request: np.ndarray
    saturated: np.ndarray


def min_norm_pinv(B: np.ndarray) -> np.ndarray:
    """Right pseudo-inverse ``B⁺ = Bᵀ(BBᵀ)⁻¹`` of a full-row-rank 3×4 ``B``; shape (4, 3)."""
    return np.linalg.solve(B @ B.T, B).T


def wheel_torque(B: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Minimum-norm wheel torques ``τ = Bᵀ(BBᵀ)⁻¹T``.

    Args:
        B: Input matrix B(θ) = gᵀ(θ)/r [1/m, 1/m, 1], shape (3, 4).
        T: Generalized force [N, N, N m], shape (3,).

    Returns:
        τ [N m], shape (4,), with ``B τ = T``.
    """
    return B.T @ np.linalg.solve(B @ B.T, T)


def allocate(
    T: np.ndarray,
    B: np.ndarray,
    wheel_speed: np.ndarray,
    params: Any,
    *,
    back_emf: bool = True,
) -> Allocation:
    """Map a generalized force to clipped motor voltages.

    Args:
        T: Generalized force [N, N, N m], shape (3,).
        B: Input matrix B(θ) of the nominal model, shape (3, 4).
        wheel_speed: Measured wheel speeds φ̇ [rad/s], shape (4,).
        params: Motor parameters (``Ra``, ``Kt``, ``Kb``, ``n``, ``Vs``).
        back_emf: Compensate the back-EMF with the measured φ̇ (default). ``False`` when the
            nominal model already contains it (then ``V = (Ra/(Kt n)) τ``).

    Returns:
        :class:`Allocation` with voltage, tau, voltage_request, saturated.
    """
    tau = wheel_torque(B, T)
    speed = wheel_speed if back_emf else np.zeros_like(tau)
    request = np.asarray(motor_voltage(tau, speed, params), dtype=float)
    vs = float(params.Vs)
    voltage = np.clip(request, -vs, vs)
    saturated = np.abs(request) > vs
    return Allocation(voltage=voltage, tau=tau, voltage_request=request, saturated=saturated)


def _rotation(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Allocator:
    """Per-step allocation for one nominal model; same result as :func:`allocate`.

    At construction it checks (at 8 headings and 2 positions) whether ``nominal.B(q)`` equals
    ``R(θ) B(0)`` to 1e-12 relative; if so it uses ``τ = B⁺(0) (Rᵀ(θ) T)`` with ``B⁺(0)``
    precomputed, else it evaluates ``nominal.B(q)`` and solves every step. The voltage
    coefficients are read from :func:`omni_mj.robot.motor.motor_voltage` (eq. 5 is affine in τ, φ̇).

    Args:
        nominal: Nominal model (``.params``, ``.B(q)``; optional ``.back_emf``).
    """

    def __init__(self, nominal: Any) -> None:
        self.nominal = nominal
        p = nominal.params
        self.back_emf = not bool(getattr(nominal, "back_emf", False))
        self._kv = float(motor_voltage(1.0, 0.0, p))  # Ra/(Kt n)     [V/(N m)]
        self._kb = float(motor_voltage(0.0, 1.0, p)) if self.back_emf else 0.0  # Kb n
        self._vs = float(p.Vs)
        B0 = np.asarray(nominal.B(np.zeros(3)), dtype=float)
        self._B0_pinv = min_norm_pinv(B0)
        self.rotational = all(
            np.allclose(
                np.asarray(nominal.B(np.array([x, -x, th])), dtype=float),
                _rotation(th) @ B0,
                rtol=1e-12,
                atol=1e-12 * float(np.abs(B0).max()),
            )
            for th in np.linspace(-3.0, 9.0, 8)
            for x in (0.0, 1.7)
        )

    def __call__(self, T: np.ndarray, q: np.ndarray, wheel_speed: np.ndarray) -> Allocation:
        """Allocate ``T`` (3,) at pose ``q`` (3,) with measured ``wheel_speed`` (4,)."""
        if self.rotational:
            theta = float(q[2])
            c, s = math.cos(theta), math.sin(theta)
            t0, t1 = float(T[0]), float(T[1])
            tau = self._B0_pinv @ np.array((c * t0 + s * t1, c * t1 - s * t0, float(T[2])))
        else:
            tau = wheel_torque(np.asarray(self.nominal.B(q), dtype=float), T)
        request = self._kv * tau + self._kb * wheel_speed if self.back_emf else self._kv * tau
        vs = self._vs
        voltage = np.minimum(np.maximum(request, -vs), vs)
        saturated = voltage != request
        return Allocation(voltage=voltage, tau=tau, voltage_request=request, saturated=saturated)
