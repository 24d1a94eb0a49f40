"""Control laws over a batch: N rows (N = 1 for a single run), each with its own gains, nominal
model, adaptive state and diagnostics.

A :class:`BatchLaw` is what the engine steps: ``law.step(t, q, qdot, wheel, q_d, qdot_d,
qddot_d)`` reads (N, 3) / (N, 4) arrays (a reference of shape (3,) is shared by every row) and
returns the clipped voltages (N, 4); its :attr:`BatchLaw.diagnostics` are (N, …) arrays that
every step overwrites. Nothing is allocated per step: the laws write into work arrays made at
construction (numpy ``out=``). Every operation is row by row (elementwise ufuncs, reductions
over a row, stacked ``matmul``), so a row's numbers are the same bits whatever N and whatever
the other rows hold: a cell computed in a batch is the cell computed alone.

The built-in controllers (SPAC, TSMC, RBF-SMC, CTC, and the baselines PID+FF, LQR, MPC) are
written once, as batch laws; their per-row classes (:class:`BatchedController`) run the law
with N = 1 behind the public ``compute(t, Measurement, Reference)``. A plugin controller
written per row (any :class:`~omni_mj.controllers.base.Controller`) is batched by
:class:`RowwiseBatch`, a loop over its rows, so plugins need not be batched.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping, Sequence
from typing import ClassVar, Generic, Protocol, TypeGuard, TypeVar

import numpy as np

from omni_mj import checks
from omni_mj.controllers.allocation import BatchAllocator
from omni_mj.controllers.base import Controller, ControlOutput, Measurement, Reference
from omni_mj.controllers.contract import ContractError, checked_output
from omni_mj.controllers.kernels import common as kernels
from omni_mj.controllers.kernels import layout as lay
from omni_mj.controllers.kernels import pack
from omni_mj.errors import ConfigError
from omni_mj.robot.dynamics import NominalModel

__all__ = [
    "BatchLaw",
    "BatchedController",
    "RowController",
    "RowwiseBatch",
    "gain_rows",
    "make_law",
    "reads_packed",
]


class RowController(Protocol):
    """What :class:`RowwiseBatch` steps per row: anything with the controllers' ``compute``
    (a :class:`~omni_mj.controllers.base.Controller`, or a tool's stand-in); an optional
    ``reset()`` and ``dt`` are used when present. What ``compute`` returns is checked
    (:func:`~omni_mj.controllers.contract.checked_output`), so it is typed ``object``."""

    def compute(self, t: float, meas: Measurement, ref: Reference) -> object:
        """The row's output for one control period (a ControlOutput, by the contract)."""
        ...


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
        reads them as they are."""
        c = lay.cols
        return self.step(
            t, c(inp, lay.Q, 3), c(inp, lay.QD, 3), c(inp, lay.W, 4), c(inp, lay.R, 3),
            c(inp, lay.RD, 3), c(inp, lay.RDD, 3),
        )  # fmt: skip

    def _fill_given(self, inp: np.ndarray) -> None:
        """What Python supplies of the rows whose nominal model has no compiled form, at the
        measured state of ``inp``, into :attr:`given` (:mod:`~omni_mj.controllers.kernels.
        pack`), for a compiled law."""
        q, qdot = lay.cols(inp, lay.Q, 3), lay.cols(inp, lay.QD, 3)
        if len(self._given_terms):
            pack.fill_terms(self.nominals, self._given_terms, self.model, q, qdot, self.given)
        if len(self._given_pinv):
            pack.fill_pinv(self.nominals, self._given_pinv, self.model, q, self.given)

    def _load(
        self,
        q: np.ndarray,
        qdot: np.ndarray,
        wheel: np.ndarray,
        q_d: np.ndarray,
        qdot_d: np.ndarray,
        qddot_d: np.ndarray,
    ) -> None:
        """A step's inputs into :attr:`inp` (a compiled law's :meth:`step`)."""
        if q_d.ndim == 1:
            q_d, qdot_d, qddot_d = q_d[None], qdot_d[None], qddot_d[None]
        kernels.load(self.inp, q, qdot, wheel, q_d, qdot_d, qddot_d)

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


class RowwiseBatch(BatchLaw[object]):
    """N per-row controllers (anything with ``compute(t, Measurement, Reference)``) as a batch:
    a loop over the rows. The diagnostics arrays are made at the first step, from its first
    output; every later output must hold the same keys with the same shapes.

    A row's failure stays in its row (:mod:`omni_mj.controllers.contract`): a constructor or
    ``reset`` that raises leaves the row out (listed in :attr:`broken`); a ``compute`` that
    raises or returns what the contract forbids is listed in :attr:`raised` for that step, and
    the row's voltages are left as they were. Rows whose :attr:`live` entry is False are
    skipped.

    Args:
        controllers: One per row (``None`` for a row whose constructor failed).
        broken: Row → (``"constructor"``, the exception it raised).

    Attributes:
        live: (N,) bool, the rows to compute (the engine's mask, set by the guard).
        raised: ``[(row, exception)]`` of the last step.
    """

    name = "rowwise"

    def __init__(
        self,
        controllers: Sequence[RowController | None],
        broken: Mapping[int, tuple[str, BaseException]] | None = None,
    ) -> None:
        self.controllers, self.n = tuple(controllers), len(controllers)
        self.broken = dict(broken or {})
        first = next((c for c in self.controllers if c is not None), None)
        self.dt = float(getattr(first, "dt", 0.0) or 0.0)
        self._voltage = np.zeros((self.n, 4))
        self.diagnostics = {}
        self.scalar_diagnostics: tuple[str, ...] = ()
        self.live = np.ones(self.n, dtype=bool)
        self._made = False
        self.raised: list[tuple[int, BaseException]] = []

    @property
    def voltage(self) -> np.ndarray:
        """The last step's clipped voltages [V], (N, 4)."""
        return self._voltage

    def reset(self) -> None:
        """Reset every row's controller (those that have a ``reset``); a row whose ``reset``
        raises is listed in :attr:`broken`."""
        for i, c in enumerate(self.controllers):
            if c is not None and hasattr(c, "reset"):
                try:
                    c.reset()
                except (Exception, SystemExit) as exc:
                    self.broken[i] = ("reset", exc)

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
        """Each live row's ``compute`` on its own Measurement and Reference."""
        refs = [np.broadcast_to(r, (self.n, 3)) for r in (q_d, qdot_d, qddot_d)]
        self.raised = []
        live = self.live
        for i, c in enumerate(self.controllers):
            if not live[i] or i in self.broken or c is None:  # a None row is in broken
                continue
            meas = Measurement(q[i], qdot[i], wheel[i])
            try:
                out = c.compute(t, meas, Reference(refs[0][i], refs[1][i], refs[2][i]))
                voltage, diagnostics = checked_output(out)
                if not self._made:  # the keys and shapes of the first output, kept
                    self._make_diagnostics(diagnostics)
                self._record(i, diagnostics)
            except (Exception, SystemExit) as exc:  # the row's fault, not the batch's
                self.raised.append((i, exc))
                continue
            self._voltage[i] = voltage
        return self._voltage

    def _record(self, i: int, diagnostics: Mapping[str, np.ndarray | float]) -> None:
        """Row i's diagnostics into the arrays made at the first step (same keys and shapes)."""
        for key, arr in self.diagnostics.items():
            if key not in diagnostics:
                raise ContractError(
                    f"must return the same diagnostics at every step: {key!r} is missing"
                )
            try:
                arr[i] = diagnostics[key]
            except (TypeError, ValueError) as exc:
                raise ContractError(
                    f"must return the same diagnostics at every step: {key!r} changed "
                    f"({type(exc).__name__}: {exc})"
                ) from None

    def _make_diagnostics(self, first: Mapping[str, np.ndarray | float]) -> None:
        made = {}
        for key, value in first.items():
            if not isinstance(key, str):
                raise ContractError(f"must name its diagnostics with strings, got {key!r}")
            try:
                v = np.asarray(value)
            except Exception:  # a ragged list, an object whose __array__ fails
                v = np.asarray(None)
            if v.dtype.kind not in "biuf":
                raise ContractError(
                    f"must return numeric diagnostics: {key!r} is {type(value).__name__}"
                )
            made[key] = np.zeros((self.n, *v.shape), dtype=v.dtype)
        self.diagnostics, self._made = made, True
        self.scalar_diagnostics = tuple(k for k, v in first.items() if np.ndim(v) == 0)


def _defines(cls: type, owner: type, name: str) -> bool:
    """Whether ``cls`` or a class between it and its base ``owner`` defines ``name`` (so that
    ``cls.<name>`` is not ``owner.<name>``)."""
    below = cls.__mro__[: cls.__mro__.index(owner)]
    return any(name in vars(k) for k in below)


def reads_packed(law: object) -> bool:
    """Whether the engine may hand ``law`` its packed inputs (:meth:`BatchLaw.step_packed`):
    a law whose class compiles its step, unless a subclass (a plugin built on a bundled law)
    overrides ``step``, which then must see the inputs as ``step`` takes them."""
    cls = type(law)
    owner = next((k for k in cls.__mro__ if "step_packed" in vars(k)), BatchLaw)
    return (
        owner is not BatchLaw and issubclass(owner, BatchLaw) and not _defines(cls, owner, "step")
    )


def _runs_its_law(cls: type[Controller]) -> TypeGuard[type[BatchedController]]:
    """Whether ``cls`` is its batch law and nothing else: a subclass that overrides
    ``compute`` or its constructor, or changes the gains (a plugin built on a built-in), runs
    row by row (its constructor is then what builds each row)."""
    if not issubclass(cls, BatchedController):
        return False
    owner = next(k for k in cls.__mro__ if "law_type" in vars(k))  # who chose the law
    return (
        cls.compute is BatchedController.compute
        and not _defines(cls, owner, "__init__")
        and cls.gains_type is cls.law_type.gains_type
    )


def make_law(
    cls: type[Controller], nominals: Sequence[NominalModel], dt: float, gains: Sequence[object]
) -> BatchLaw[object]:
    """The batch law of controller class ``cls`` for one row per (nominal, gains) pair: its
    own law if it is one (:class:`BatchedController`, not overridden), else a
    :class:`RowwiseBatch` of per-row instances.

    What a plugin's constructor (or ``reset``) raises fails its rows, not the caller: those rows
    are built as ``None`` and listed in :attr:`RowwiseBatch.broken` (a law that fails to build
    or reset as a whole gives a RowwiseBatch whose rows are all broken). A ConfigError (a
    refused gain) is raised: it is the user's input, refused before any run; so is what a
    built-in law raises (a wrong number of rows: the caller's error).
    """
    if _runs_its_law(cls) and cls.law_type.__module__.startswith("omni_mj."):
        law: BatchLaw = cls.law_type(nominals, dt, gains)  # what it raises is omni_mj's
        law.reset()
        return law
    if _runs_its_law(cls):
        during = "constructor"
        try:
            law = cls.law_type(nominals, dt, gains)
            during = "reset"
            law.reset()
        except ConfigError:
            raise
        except (Exception, SystemExit) as exc:  # a plugin's own law: all its rows fail
            every_row = dict.fromkeys(range(len(nominals)), (during, exc))
            return RowwiseBatch([None] * len(nominals), every_row)
        return law
    rows: list[Controller | None] = []
    broken: dict[int, tuple[str, BaseException]] = {}
    for i, (m, g) in enumerate(zip(nominals, gains, strict=True)):
        try:
            rows.append(cls(m, dt, g))
        except ConfigError:  # a refused input (a gain out of range) is the user's
            raise
        except (Exception, SystemExit) as exc:  # the plugin's fault: its row fails
            rows.append(None)
            broken[i] = ("constructor", exc)
    law = RowwiseBatch(rows, broken)
    law.reset()
    return law
