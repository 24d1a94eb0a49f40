"""Control laws over a batch: N rows (N = 1 for a single run), each with its own gains, nominal
model, adaptive state and diagnostics.

A :class:`BatchLaw` is what the engine steps: ``law.step(t, q, qdot, wheel, q_d, qdot_d,
qddot_d)`` reads (N, 3) / (N, 4) arrays (a reference of shape (3,) is shared by every row), or
``law.step_packed(t, inp)`` the engine's packed inputs (N, 19) (:mod:`~omni_mj.controllers.
kernels.layout`), and returns the clipped voltages (N, 4); its :attr:`BatchLaw.diagnostics` are
(N, …) arrays that every step overwrites, most of them column views of its packed ``out``. The
work arrays are made at construction. Every operation is row by row, so a row's numbers do not
depend on N or on what the other rows hold: a cell computed in a batch is the cell computed
alone.

The built-in controllers (SPAC, TSMC, RBF-SMC, CTC compiled: :mod:`~omni_mj.controllers.
kernels.laws`; the baselines PID+FF, LQR, MPC in numpy) are written once, as batch laws; their
per-row classes (:class:`BatchedController`) run the law with N = 1 behind the public
``compute(t, Measurement, Reference)``. A plugin controller written per row is batched by
:class:`~omni_mj.controllers.batching.RowwiseBatch`, a loop over its rows.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import ClassVar, Generic, TypeVar

import numpy as np

from omni_mj import checks
from omni_mj.controllers.allocation import BatchAllocator
from omni_mj.controllers.base import Controller, ControlOutput, Measurement, Reference
from omni_mj.controllers.kernels import common as kernels
from omni_mj.controllers.kernels import laws as kernels_laws
from omni_mj.controllers.kernels import layout as lay
from omni_mj.controllers.kernels import pack
from omni_mj.robot.dynamics import NominalModel

__all__ = ["BatchLaw", "BatchedController", "CompiledLaw", "gain_rows"]


def gain_rows(gains: Sequence[object], field: str, width: int = 3) -> np.ndarray:
    """One gain field of every row as an (N, width) float array (scalars repeated)."""
    return np.array([np.broadcast_to(getattr(g, field), (width,)) for g in gains], dtype=float)


G = TypeVar("G", covariant=True)
"""A law's gains dataclass (one per row)."""


class BatchLaw(abc.ABC, Generic[G]):
    """A control law over N rows with period ``dt``; ``step`` once per control period.

    Args:
        nominals: One nominal model per row (``.params``, ``D``, ``C``, ``B``, ``inverse``).
        dt: Control period [s], finite and > 0.
        gains: One gains object per row (the law's gains dataclass).

    Attributes:
        n: Rows.
        e, edot, s, T: (N, 3) work arrays of the last step (eq. 9, 10; T the generalized force).
        allocation: The rows' :class:`~omni_mj.controllers.allocation.BatchAllocator`.
        diagnostics: Name → (N, …) array of the last step, at least the common diagnostics.
        scalar_diagnostics: Names whose rows are one number (shape (N,)), e.g. ``phi_hat``.
    """

    name: ClassVar[str] = "law"
    gains_type: ClassVar[type] = object
    """The gains dataclass of one row."""
    scalar_diagnostics: tuple[str, ...] = ()
    n_diagnostics: ClassVar[int] = 0
    """Columns of :attr:`out` after the common ones: the law's own diagnostics."""

    def __init__(self, nominals: Sequence[NominalModel], dt: float, gains: Sequence[G]) -> None:
        if len(nominals) != len(gains) or not nominals:
            raise ValueError(
                f"{type(self).__name__}: one nominal model and one gains per row, got "
                f"{len(nominals)} and {len(gains)}"
            )
        self.dt = checks.positive(f"{type(self).__name__}: dt", dt)
        self.nominals, self.n = tuple(nominals), len(nominals)
        self.gains: tuple[G, ...] = tuple(gains)
        n = self.n
        self.inp = np.zeros((n, lay.N_INP))
        self.out = np.zeros((n, lay.N_OUT + self.n_diagnostics))
        self.allocation = BatchAllocator(nominals, out=self.out)
        self.model, self.given = self.allocation.model, self.allocation.given
        self._given_terms = np.flatnonzero(self.model[:, lay.DERIVED] == 0.0)
        self._given_pinv = np.flatnonzero(self.model[:, lay.ROT] == 0.0)
        self._needs_given = bool(len(self._given_terms) or len(self._given_pinv))
        self.e, self.edot, self.s, self.T = (
            lay.cols(self.out, c, 3) for c in (lay.E, lay.ED, lay.S, lay.T)
        )
        a = self.allocation
        self.diagnostics: dict[str, np.ndarray] = {
            "e": self.e,
            "edot": self.edot,
            "s": self.s,
            "T": self.T,
            "tau": a.tau,
            "voltage_request": a.voltage_request,
            "saturated": a.saturated,
        }

    @property
    def voltage(self) -> np.ndarray:
        """The last step's clipped voltages [V], (N, 4)."""
        return self.allocation.voltage

    @abc.abstractmethod
    def reset(self) -> None:
        """Restore every row's initial internal state."""

    @abc.abstractmethod
    def step(
        self,
        t: float,
        q: np.ndarray,
        qdot: np.ndarray,
        wheel: np.ndarray,
        q_d: np.ndarray,
        qdot_d: np.ndarray,
        qddot_d: np.ndarray,
    ) -> np.ndarray:
        """One control period for every row.

        Args:
            t: Time [s] (informational).
            q, qdot: Measured pose and velocity, (N, 3).
            wheel: Measured wheel speeds φ̇ [rad/s], (N, 4).
            q_d, qdot_d, qddot_d: Reference, (N, 3) or (3,) for all rows.

        Returns:
            The clipped voltages (N, 4) (:attr:`voltage`; overwritten by the next step).
        """

    def step_packed(self, t: float, inp: np.ndarray) -> np.ndarray:
        """:meth:`step` from the engine's packed inputs ``inp`` (N, 19)
        (:mod:`~omni_mj.controllers.kernels.layout`: q, q̇, φ̇, q_d, q̇_d, q̈_d); a compiled law
        (:class:`CompiledLaw`) reads them as they are."""
        return self.step(t, *lay.split(inp))

    def _errors(self, q: np.ndarray, qdot: np.ndarray, q_d: np.ndarray, qdot_d: np.ndarray) -> None:
        """``e = q_d − q``, ``ė = q̇_d − q̇`` (eq. 9) into :attr:`e`, :attr:`edot`."""
        np.subtract(q_d, q, out=self.e)
        np.subtract(qdot_d, qdot, out=self.edot)

    def _inverse(self, q: np.ndarray, qdot: np.ndarray, a: np.ndarray, out: np.ndarray) -> None:
        """``out[i] = D̂_i(q_i) a_i + Ĉ_i(q_i, q̇_i) q̇_i`` (each row's nominal model, all rows at
        once, compiled: :func:`~omni_mj.controllers.kernels.common.inverse_rows`)."""
        if len(self._given_terms):
            pack.fill_terms(self.nominals, self._given_terms, self.model, q, qdot, self.given)
        kernels.inverse_rows(q, qdot, a, self.model, self.given, out)


class CompiledLaw(BatchLaw[G]):
    """A law whose step is a compiled kernel over the packed arrays: the engine hands it its
    packed inputs (:meth:`step_packed`), :meth:`step` packs them first.

    A bundled law names its kernel by :attr:`code` (:func:`~omni_mj.controllers.kernels.laws.
    dispatch`) and gives its arguments in one form (:meth:`kernel_args`), so that the engine's
    compiled loop can step it too; a plugin's law implements :meth:`run_kernel` instead (it is
    then stepped from Python, one call per period).
    """

    code: ClassVar[int | None] = None
    """The law's code in :func:`~omni_mj.controllers.kernels.laws.dispatch` (None: a law whose
    :meth:`run_kernel` is its own)."""
    _k: np.ndarray
    """The law's per-row constants (its gains), (N, m)."""
    _args: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def step(
        self,
        t: float,
        q: np.ndarray,
        qdot: np.ndarray,
        wheel: np.ndarray,
        q_d: np.ndarray,
        qdot_d: np.ndarray,
        qddot_d: np.ndarray,
    ) -> np.ndarray:
        """One control period: the inputs packed into :attr:`inp`, then :meth:`step_packed`."""
        if q_d.ndim == 1:
            q_d, qdot_d, qddot_d = q_d[None], qdot_d[None], qddot_d[None]
        kernels.load(self.inp, q, qdot, wheel, q_d, qdot_d, qddot_d)
        return self.step_packed(t, self.inp)

    def step_packed(self, t: float, inp: np.ndarray) -> np.ndarray:
        """One control period on the packed inputs ``inp`` (N, 19) as they are: what Python
        supplies of the rows whose nominal model has no compiled form (their D̂, Ĉ, B̂⁺ at the
        measured state, :mod:`~omni_mj.controllers.kernels.pack`), then :meth:`run_kernel`."""
        if self._needs_given:
            q, qdot = lay.cols(inp, lay.Q, 3), lay.cols(inp, lay.QD, 3)
            if len(self._given_terms):
                pack.fill_terms(self.nominals, self._given_terms, self.model, q, qdot, self.given)
            if len(self._given_pinv):
                pack.fill_pinv(self.nominals, self._given_pinv, self.model, q, self.given)
        self.run_kernel(inp)
        return self.voltage

    def run_kernel(self, inp: np.ndarray) -> None:
        """The law's kernel on ``inp``: writes :attr:`out` and the saturation flags."""
        if self.code is None:
            raise NotImplementedError(f"{type(self).__name__}: no code and no run_kernel")
        kernels_laws.dispatch(
            self.code, inp, self.model, self.given, *self.kernel_args(), self.out,
            self.allocation.saturated,
        )  # fmt: skip

    def kernel_args(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The law's own arguments of :func:`~omni_mj.controllers.kernels.laws.dispatch`: its
        constants (N, m), the RBF centres (5, m) and −1/(2b²), its adaptive state as (N, a, b)
        (a view: the kernel updates it in place) and its first-step flags (N,)."""
        if self._args is None:
            centres = getattr(self, "_centres", None)
            state = self.adaptive_state()
            self._args = (
                self._k,
                np.zeros((5, 1)) if centres is None else centres,
                getattr(self, "_neg_inv_2b2", np.ones(1)),
                np.zeros((self.n, 1, 1)) if state is None else state,
                getattr(self, "_first", np.zeros(self.n, dtype=bool)),
            )
        return self._args

    def adaptive_state(self) -> np.ndarray | None:
        """The law's adaptive state as an (N, a, b) view, or None (stateless)."""
        return None

    @property
    def compiled_loop(self) -> bool:
        """Whether the engine's compiled loop can step this law: a bundled kernel whose steps
        no subclass overrides (a plugin built on a bundled law is stepped from Python), and
        every row's nominal model compiled (none that Python fills per step)."""
        cls = type(self)
        own = (cls.step, cls.step_packed, cls.run_kernel)
        bundled = (CompiledLaw.step, CompiledLaw.step_packed, CompiledLaw.run_kernel)
        return self.code is not None and own == bundled and not self._needs_given


class BatchedController(Controller):
    """A per-row :class:`Controller` whose law is a :class:`BatchLaw` run with N = 1.

    Subclasses set ``law_type``; ``compute`` copies the measurement and reference into the
    law's (1, 3) / (1, 4) inputs and returns copies of its outputs.
    """

    law_type: ClassVar[type[BatchLaw[object]]]

    def __init__(
        self, nominal: NominalModel, dt: float, gains: object = None, **law_options: object
    ) -> None:
        super().__init__(nominal, dt)
        self.gains = self.law_type.gains_type() if gains is None else gains
        self.law = self.law_type([nominal], self.dt, [self.gains], **law_options)
        self._in = np.zeros((5, 1, 3))
        self._wheel = np.zeros((1, 4))

    def reset(self) -> None:
        """Restore the initial internal state (adaptive parameters, integrators)."""
        self.law.reset()

    def compute(self, t: float, meas: Measurement, ref: Reference) -> ControlOutput:
        """One control period of the law (see the class's docstring)."""
        x = self._in
        x[0, 0], x[1, 0], x[2, 0], x[3, 0], x[4, 0] = meas.q, meas.qdot, ref.q, ref.qdot, ref.qddot
        self._wheel[0] = meas.wheel_speed
        voltage = self.law.step(t, x[0], x[1], self._wheel, x[2], x[3], x[4])
        scalars = self.law.scalar_diagnostics
        diagnostics: dict[str, np.ndarray | float] = {
            k: float(v[0]) if k in scalars else v[0].copy() for k, v in self.law.diagnostics.items()
        }
        return ControlOutput(voltage=voltage[0].copy(), diagnostics=diagnostics)
