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

:func:`allocate` is the reference implementation (any ``B``). :class:`BatchAllocator` is the
per-step fast path used by the controllers, over N rows at once (:class:`Allocator`: one row):
when ``B(q) = R(θ) B(0)`` (true of both nominal models, since
``gᵀ(θ) = R(θ) gᵀ(0)``, DESIGN §1) then ``B⁺(θ) = B⁺(0) Rᵀ(θ)``, so no per-step solve is needed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from omni_mj.controllers.kernels import layout as lay
from omni_mj.controllers.kernels.common import allocate_rows
from omni_mj.controllers.kernels.pack import fill_pinv, pack_model
from omni_mj.robot.dynamics import NominalModel
from omni_mj.robot.motor import motor_voltage
from omni_mj.robot.params import Params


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
    params: Params,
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


class BatchAllocator:
    """Allocation for N rows at once, each with its own nominal model; the same result per row
    as :func:`allocate` (to rounding), computed by the compiled
    :func:`~omni_mj.controllers.kernels.common.allocate`, row by row.

    Where ``nominal.B(q) = R(θ) B(0)`` (both bundled models;
    :func:`~omni_mj.controllers.kernels.pack.is_rotational`) it uses ``τ = B⁺(0) (Rᵀ(θ) T)``
    with ``B⁺(0)`` precomputed; for another model Python solves ``B⁺(q)`` per step. The
    results are views of the packed ``out`` (N, ≥ 24) (:mod:`~omni_mj.controllers.kernels.
    layout`): ``tau``, ``voltage_request``, ``voltage`` (N, 4), and ``saturated`` (N, 4) bool,
    which :meth:`__call__` overwrites.

    Args:
        nominals: One nominal model per row (``.params``, ``.B(q)``; optional ``.back_emf``).
        out: The packed outputs to write into (a law's own); default its own.
        saturated: The (N, 4) bool array to write into; default its own.
    """

    def __init__(
        self,
        nominals: Sequence[NominalModel],
        out: np.ndarray | None = None,
        saturated: np.ndarray | None = None,
    ) -> None:
        self.nominals = tuple(nominals)
        n = self.n = len(self.nominals)
        self.model = pack_model(self.nominals)
        self.given = np.zeros((n, lay.N_GIVEN))
        self._solve = np.flatnonzero(self.model[:, lay.ROT] == 0.0)
        self.out = np.zeros((n, lay.N_OUT)) if out is None else out
        self.saturated = np.zeros((n, 4), dtype=bool) if saturated is None else saturated
        self.back_emf = self.model[:, lay.BEMF] != 0.0
        self.rotational = not len(self._solve)
        self.tau = lay.cols(self.out, lay.TAU, 4)
        self.voltage_request = lay.cols(self.out, lay.VREQ, 4)
        self.voltage = lay.cols(self.out, lay.V, 4)

    def __call__(self, T: np.ndarray, q: np.ndarray, wheel_speed: np.ndarray) -> np.ndarray:
        """Allocate ``T`` (N, 3) at poses ``q`` (N, 3) with measured ``wheel_speed`` (N, 4);
        returns ``voltage`` (N, 4) (the arrays of this object, overwritten on every call)."""
        if len(self._solve):
            fill_pinv(self.nominals, self._solve, self.model, q, self.given)
        allocate_rows(T, q, wheel_speed, self.model, self.given, self.out, self.saturated)
        return self.voltage


class Allocator:
    """Allocation of one row (one nominal model): :class:`BatchAllocator` with N = 1.

    Args:
        nominal: Nominal model (``.params``, ``.B(q)``; optional ``.back_emf``).
    """

    def __init__(self, nominal: NominalModel) -> None:
        self.nominal = nominal
        self.batch = BatchAllocator([nominal])
        self.back_emf = bool(self.batch.back_emf[0])
        self.rotational = self.batch.rotational
        self._T, self._q, self._w = np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 4))

    def __call__(self, T: np.ndarray, q: np.ndarray, wheel_speed: np.ndarray) -> Allocation:
        """Allocate ``T`` (3,) at pose ``q`` (3,) with measured ``wheel_speed`` (4,)."""
        self._T[0], self._q[0], self._w[0] = T, q, wheel_speed
        b = self.batch
        b(self._T, self._q, self._w)
        return Allocation(
            voltage=b.voltage[0].copy(),
            tau=b.tau[0].copy(),
            voltage_request=b.voltage_request[0].copy(),
            saturated=b.saturated[0].copy(),
        )
