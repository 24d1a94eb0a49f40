"""How a controller class becomes the batch law the engine steps (:func:`make_law`), and the
batch law of a controller written per row (:class:`RowwiseBatch`, a loop over its rows).

A bundled controller is its compiled law (:mod:`omni_mj.controllers.kernels.laws`) or its numpy
law over the rows; a plugin written per row (any :class:`~omni_mj.controllers.base.Controller`)
is batched by :class:`RowwiseBatch`, so plugins need not be batched; a plugin built on a bundled
law runs that law unless it overrides ``compute``, its constructor or its gains.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol, TypeGuard

import numpy as np

from omni_mj.controllers.base import Controller, Measurement, Reference
from omni_mj.controllers.batch import BatchedController, BatchLaw
from omni_mj.controllers.contract import ContractError, checked_output
from omni_mj.errors import ConfigError
from omni_mj.robot.dynamics import NominalModel

__all__ = ["RowController", "RowwiseBatch", "make_law", "reads_packed"]


class RowController(Protocol):
    """What :class:`RowwiseBatch` steps per row: anything with the controllers' ``compute``
    (a :class:`~omni_mj.controllers.base.Controller`, or a tool's stand-in); an optional
    ``reset()`` and ``dt`` are used when present. What ``compute`` returns is checked
    (:func:`~omni_mj.controllers.contract.checked_output`), so it is typed ``object``."""

    def compute(self, t: float, meas: Measurement, ref: Reference) -> object:
        """The row's output for one control period (a ControlOutput, by the contract)."""
        ...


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
