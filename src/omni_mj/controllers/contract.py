"""The controller contract, checked while a run goes: a faulty controller ends its own row.

A controller may raise, return something that is not a :class:`~omni_mj.controllers.base.
ControlOutput`, return voltages of the wrong shape, dtype or non-finite ones, write into its
read-only inputs, or fail to build as ``cls(nominal, dt, gains)``. None of these may cost the
other rows (the other controllers of the experiment, the other cells of a batch): each becomes
a :class:`Fault` of the row that made it, named by the controller, the time and the cause, with
the full traceback kept for a file.

:class:`LawGuard` is the one place the engines step a law through (the single loop and the
batched loop alike, and any later front end that runs controllers), so every one of them
inherits the same checks. The checks are cheap: the voltages' shape and dtype are checked once,
their finiteness with one vectorised test per step; input mutation is not detected by copying
and comparing, the inputs are read-only and the ``ValueError`` numpy raises on a write is
turned into the contract's message.
"""

from __future__ import annotations

import dataclasses
import traceback
from collections.abc import Mapping, Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from omni_mj import checks
from omni_mj.controllers.base import ControlOutput
from omni_mj.controllers.kernels.common import all_finite

__all__ = [
    "ContractError",
    "Fault",
    "LawGuard",
    "RowMasked",
    "SteppedLaw",
    "cause_of",
    "checked_output",
    "controller_name",
    "fault_of",
    "one_line",
]

READ_ONLY = ("assignment destination is read-only", "output array is read-only")
"""numpy's messages when a read-only array is written into (by item, or as a ufunc's out)."""
CONSTRUCTOR = "cls(nominal, dt, gains)"
"""How the engine builds every controller (the registry's contract)."""
MAX_CAUSE = 300
"""Longest cause in a reason [characters] (an exception's message may be any length)."""


class SteppedLaw(Protocol):
    """What :class:`LawGuard` needs of a :class:`~omni_mj.controllers.batch.BatchLaw`."""

    n: int
    diagnostics: dict[str, np.ndarray]

    @property
    def voltage(self) -> np.ndarray:
        """The last step's voltages, (n, 4)."""
        ...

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
        """One control period of every row."""
        ...

    def step_packed(self, t: float, inp: np.ndarray) -> np.ndarray:
        """One control period of every row from the engine's packed inputs (N, 19)."""
        ...


@runtime_checkable
class RowMasked(Protocol):
    """A law that skips the rows its ``live`` mask clears (a loop over per-row controllers,
    :class:`~omni_mj.controllers.batching.RowwiseBatch`): the guard hands it the engine's mask."""

    live: np.ndarray


class ContractError(Exception):
    """A controller's output broke a rule of the contract (the message states the rule)."""


@dataclasses.dataclass(frozen=True)
class Fault:
    """One row's controller failed.

    Attributes:
        row: The row of the law (0 for a single run).
        time: Simulation time of the control step that failed [s].
        reason: One line: the controller, the time and the cause.
        traceback: The full traceback ("" for a contract rule found by the engine).
    """

    row: int
    time: float
    reason: str
    traceback: str


def controller_name(label: str, kind: str) -> str:
    """How a reason names a controller: its label, and its type when that differs
    (``"'Mine' (pkg.mod:Mine)"``)."""
    return f"{label!r}" if kind == label else f"{label!r} ({kind})"


def one_line(text: str, limit: int = MAX_CAUSE) -> str:
    """``text`` on one line (its line breaks made spaces), cut to ``limit`` characters."""
    line = " ".join(text.splitlines())
    return line if len(line) <= limit else line[: limit - 1] + "…"


def _text(exc: BaseException) -> str:
    """``str(exc)``, which a plugin's own exception class may make raise."""
    try:
        return str(exc)
    except Exception:
        return "<its message could not be printed>"


def cause_of(exc: BaseException, during: str = "compute") -> str:
    """The cause of a controller's failure in words, on one line: the contract rule it broke,
    or the type and message of what it raised (the traceback keeps the full message)."""
    if isinstance(exc, ContractError):
        return one_line(str(exc))
    message = one_line(_text(exc))
    text = f"{type(exc).__name__}: {message}" if message else type(exc).__name__
    if during == "compute" and isinstance(exc, ValueError) and message in READ_ONLY:
        return (
            "wrote into its inputs (the arrays of Measurement and Reference are read-only; "
            f"copy one to change it): {text}"
        )
    if during == "constructor":
        return f"broke the constructor contract {CONSTRUCTOR}: {text}"
    if during == "reset":
        return f"raised {text} in reset()"
    return f"raised {text}"


def fault_of(exc: BaseException, row: int, time: float, name: str, during: str) -> Fault:
    """The :class:`Fault` of row ``row`` whose controller ``name`` raised ``exc``."""
    text = "".join(traceback.format_exception(exc)) if not isinstance(exc, ContractError) else ""
    return Fault(row, time, f"controller {name} {cause_of(exc, during)} at t = {time:.3f} s", text)


def checked_output(out: object) -> tuple[np.ndarray, Mapping[str, np.ndarray | float]]:
    """The voltages (4,) and diagnostics of one row's ``compute`` result, checked.

    Raises:
        ContractError: Not a ControlOutput, voltages not 4 finite real numbers, or diagnostics
            that are not a mapping.
    """
    if not isinstance(out, ControlOutput):
        raise ContractError(f"must return a ControlOutput from compute, got {type(out).__name__}")
    try:
        voltage = checks.voltages("ControlOutput.voltage", out.voltage, (4,))
    except ValueError as exc:
        raise ContractError(f"returned a bad voltage: {exc}") from None
    if not isinstance(out.diagnostics, Mapping):
        kind = type(out.diagnostics).__name__
        raise ContractError(f"must return ControlOutput.diagnostics as a dict, got {kind}")
    return voltage, out.diagnostics


class LawGuard:
    """Steps a :class:`~omni_mj.controllers.batch.BatchLaw` and reports its faulty rows.

    Args:
        law: The law (N rows).
        names: How each row's controller is named in a reason (e.g. ``"'Mine' (pkg:Mine)"``).
        live: (N,) bool: the rows still running, owned by the engine (a view of its own mask);
            a row found faulty is reported once, the engine then clears it here. Default: all.

    A law that loops over per-row controllers (:class:`~omni_mj.controllers.batch.
    RowwiseBatch`) catches its rows' failures itself and lists them: ``broken`` (row →
    (``"constructor"`` or ``"reset"``, the exception)) and, per step, ``raised`` ([(row,
    exception)]); it skips its broken rows and the rows that ``live`` clears.

    Attributes:
        pending: Faults found before the first step (a row whose constructor or reset raised),
            reported by the first :meth:`step`.
    """

    def __init__(
        self, law: SteppedLaw, names: Sequence[str], live: np.ndarray | None = None
    ) -> None:
        if len(names) != law.n:
            raise ValueError(f"LawGuard: {law.n} rows and {len(names)} names")
        self.law, self.names = law, list(names)
        self.live = np.ones(law.n, dtype=bool) if live is None else live
        if isinstance(law, RowMasked):  # a loop over per-row controllers skips the stopped rows
            law.live = self.live
        broken = getattr(law, "broken", {})  # rows whose constructor or reset raised
        self.pending = [fault_of(e, i, 0.0, self.names[i], d) for i, (d, e) in broken.items()]
        self._checked = False

    def step(
        self,
        t: float,
        q: np.ndarray,
        qdot: np.ndarray,
        wheel: np.ndarray,
        q_d: np.ndarray,
        qdot_d: np.ndarray,
        qddot_d: np.ndarray,
    ) -> list[Fault]:
        """One control period of the law; the rows that failed in it (among the live ones).

        The law's :attr:`~omni_mj.controllers.batch.BatchLaw.voltage` holds the rows' voltages
        afterwards; those of a faulty row are meaningless and must not reach the plant.
        """
        faults, self.pending = self.pending, []
        try:
            self.law.step(t, q, qdot, wheel, q_d, qdot_d, qddot_d)
        except (Exception, SystemExit) as exc:  # the whole law failed: each of its live rows
            return self._first(faults + self._every_row(exc, t))
        return self._checked_step(faults, t)

    def step_packed(self, t: float, inp: np.ndarray) -> list[Fault]:
        """:meth:`step` from the engine's packed inputs (N, 19) (a compiled law's path)."""
        faults, self.pending = self.pending, []
        try:
            self.law.step_packed(t, inp)
        except (Exception, SystemExit) as exc:  # the whole law failed: each of its live rows
            return self._first(faults + self._every_row(exc, t))
        return self._checked_step(faults, t)

    def _checked_step(self, faults: list[Fault], t: float) -> list[Fault]:
        """The faults of a step the law completed: its rows' own, and the contract's."""
        law = self.law
        for i, raised in getattr(law, "raised", ()):  # caught by a loop over per-row controllers
            faults.append(fault_of(raised, i, t, self.names[i], "compute"))
        voltage = law.voltage
        if not self._checked:
            broken = self._array_rule(voltage)
            if broken:
                return self._first(faults + self._every_row(ContractError(broken), t))
            self._checked = True
        if not all_finite(voltage):
            bad = ~np.isfinite(voltage).all(axis=1) & self.live
            known = {f.row for f in faults}
            for i in np.flatnonzero(bad).tolist():
                if i not in known:
                    faults.append(self.nonfinite(i, t))
        return self._first(faults) if faults else faults

    def nonfinite(self, i: int, t: float) -> Fault:
        """The fault of row ``i``, whose voltages of the step at ``t`` are not finite."""
        values = np.array2string(self.law.voltage[i], precision=3)
        return Fault(i, t, self._reason(i, f"returned non-finite voltages {values}", t), "")

    def _first(self, faults: list[Fault]) -> list[Fault]:
        """The first fault of each live row."""
        out: dict[int, Fault] = {}
        for f in faults:
            if self.live[f.row] and f.row not in out:
                out[f.row] = f
        return list(out.values())

    def _array_rule(self, voltage: object) -> str:
        """The rule the law's voltages break ("" if they are an (N, 4) real array; checked
        once: the laws write into one array they keep)."""
        shape = (self.law.n, 4)
        if (
            isinstance(voltage, np.ndarray)
            and voltage.shape == shape
            and voltage.dtype.kind in "fiu"
        ):
            return ""
        got = getattr(voltage, "shape", type(voltage).__name__)
        kind = getattr(voltage, "dtype", "")
        return f"must give {type(self.law).__name__}.voltage of shape {shape}, got {got} {kind}"

    def _every_row(self, exc: BaseException, t: float) -> list[Fault]:
        return [
            fault_of(exc, i, t, self.names[i], "compute")
            for i in np.flatnonzero(self.live).tolist()
        ]

    def _reason(self, i: int, rule: str, t: float) -> str:
        return f"controller {self.names[i]} {rule} at t = {t:.3f} s"
