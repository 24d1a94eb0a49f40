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

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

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


def _rotation(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class BatchAllocator:
    """Allocation for N rows at once, each with its own nominal model; same result per row as
    :func:`allocate`, and the same bits whatever N (every operation is row by row).

    At construction it checks, per row (at 8 headings and 2 positions), whether
    ``nominal.B(q)`` equals ``R(θ) B(0)`` to 1e-12 relative; if every row's does it uses
    ``τ = B⁺(0) (Rᵀ(θ) T)`` with ``B⁺(0)`` precomputed, else it evaluates ``nominal.B(q)`` and
    solves, row by row. The voltage coefficients are read from
    :func:`omni_mj.robot.motor.motor_voltage` (eq. 5 is affine in τ, φ̇). The results are
    written into the preallocated ``tau``, ``voltage_request``, ``voltage`` (N, 4) and
    ``saturated`` (N, 4) bool, which :meth:`__call__` overwrites.

    Args:
        nominals: One nominal model per row (``.params``, ``.B(q)``; optional ``.back_emf``).
    """

    def __init__(self, nominals: Sequence[NominalModel]) -> None:
        self.nominals = tuple(nominals)
        n = len(self.nominals)
        self.n = n
        self.back_emf = np.array([not bool(getattr(m, "back_emf", False)) for m in nominals])
        ps = [m.params for m in nominals]
        # per-row coefficients at the full (N, 4) shape: same-shape operands take numpy's fast
        # path (a broadcast costs ~3× a call on these tiny arrays)
        self._kv = np.array([[float(motor_voltage(1.0, 0.0, p))] * 4 for p in ps])  # Ra/(Kt n)
        self._kb = np.array([[float(motor_voltage(0.0, 1.0, p))] * 4 for p in ps])  # Kb n
        self._vs = np.array([[float(p.Vs)] * 4 for p in ps])
        self._neg_vs = -self._vs
        self._bemf_mode = (
            "all" if self.back_emf.all() else "none" if not self.back_emf.any() else "some"
        )
        self.rotational = all(_is_rotational(m) for m in nominals)
        B0 = [np.asarray(m.B(np.zeros(3)), dtype=float) for m in nominals]
        # (N, 4, 3), each row's B⁺(0) in the column-major layout min_norm_pinv returns it in:
        # BLAS takes another (transposed) path for it, whose last bits a single row has had
        self._B0_pinv = np.array([min_norm_pinv(b).T for b in B0]).transpose(0, 2, 1)
        self.tau = np.zeros((n, 4))
        self.voltage_request = np.zeros((n, 4))
        self.voltage = np.zeros((n, 4))
        self.saturated = np.zeros((n, 4), dtype=bool)
        self._cs = np.zeros((n, 2))
        self._prod = np.zeros((n, 2, 2))
        self._rot = np.zeros((n, 3, 1))
        self._tau3 = self.tau.reshape(n, 4, 1)
        self._bemf = np.zeros((n, 4))

    def __call__(self, T: np.ndarray, q: np.ndarray, wheel_speed: np.ndarray) -> np.ndarray:
        """Allocate ``T`` (N, 3) at poses ``q`` (N, 3) with measured ``wheel_speed`` (N, 4);
        returns ``voltage`` (N, 4) (the arrays of this object, overwritten on every call)."""
        if self.rotational:
            cs, prod, rot = self._cs, self._prod, self._rot
            np.cos(q[:, 2], out=cs[:, 0])
            np.sin(q[:, 2], out=cs[:, 1])
            np.multiply(cs[:, :, None], T[:, None, 0:2], out=prod)  # [[c t0, c t1], [s t0, s t1]]
            np.add(prod[:, 0, 0], prod[:, 1, 1], out=rot[:, 0, 0])  # c t0 + s t1
            np.subtract(prod[:, 0, 1], prod[:, 1, 0], out=rot[:, 1, 0])  # c t1 − s t0
            rot[:, 2, 0] = T[:, 2]
            np.matmul(self._B0_pinv, rot, out=self._tau3)
        else:
            for i, nominal in enumerate(self.nominals):
                self.tau[i] = wheel_torque(np.asarray(nominal.B(q[i]), dtype=float), T[i])
        request, voltage = self.voltage_request, self.voltage
        np.multiply(self._kv, self.tau, out=request)
        if (
            self._bemf_mode != "none"
        ):  # V = (Ra/(Kt n)) τ + Kb n φ̇ where the back-EMF is not modelled
            np.multiply(self._kb, wheel_speed, out=self._bemf)
            where = True if self._bemf_mode == "all" else self.back_emf[:, None]
            np.add(request, self._bemf, out=request, where=where)
        np.maximum(request, self._neg_vs, out=voltage)
        np.minimum(voltage, self._vs, out=voltage)
        np.not_equal(voltage, request, out=self.saturated)
        return voltage


def _is_rotational(nominal: NominalModel) -> bool:
    """Whether ``nominal.B(q) = R(θ) B(0)`` (checked at 8 headings and 2 positions)."""
    B0 = np.asarray(nominal.B(np.zeros(3)), dtype=float)
    return all(
        np.allclose(
            np.asarray(nominal.B(np.array([x, -x, th])), dtype=float),
            _rotation(th) @ B0,
            rtol=1e-12,
            atol=1e-12 * float(np.abs(B0).max()),
        )
        for th in np.linspace(-3.0, 9.0, 8)
        for x in (0.0, 1.7)
    )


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
