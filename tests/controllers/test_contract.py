"""The guard every engine steps a law through: faulty rows are reported once, and only they.

A vectorised law (a built-in, or a plugin's own :class:`BatchLaw`) is screened for non-finite
voltages per row and for the shape and dtype of its voltage array; one that raises fails every
live row; rows the engine stopped are never reported. The per-row faults of plugin controllers
(:class:`RowwiseBatch`) are tested through the loops (``tests/experiment/
test_controller_faults.py``) and the fuzzer.
"""

from __future__ import annotations

import numpy as np
import pytest

from omni_mj.controllers import CTCGains, CTCLaw
from omni_mj.controllers.contract import LawGuard, cause_of, one_line
from omni_mj.robot.dynamics import make_nominal
from omni_mj.robot.params import Params

NOMINAL = make_nominal("derived", Params.table1())
NAMES = ["'r0'", "'r1'", "'r2'"]
Q = np.array([[0.5, 0.5, 0.5]] * 3)
ZERO = np.zeros((3, 3))


class _Poisoned(CTCLaw):
    """CTC whose voltages become NaN in the rows of ``bad`` from step ``at`` on."""

    def __init__(self, bad, at=1, shape=None) -> None:  # type: ignore[no-untyped-def]
        super().__init__([NOMINAL] * 3, 1e-3, [CTCGains()] * 3)
        self.bad, self.at, self.k, self.shape = bad, at, 0, shape

    def step(self, *args):  # type: ignore[no-untyped-def]
        out = super().step(*args)
        if self.k >= self.at:
            self.allocation.voltage[self.bad] = np.nan
        self.k += 1
        return out

    @property
    def voltage(self) -> np.ndarray:
        v = self.allocation.voltage
        return v if self.shape is None else v[:, : self.shape]


def _step(guard: LawGuard, t: float) -> list:
    return guard.step(t, Q, ZERO, np.zeros((3, 4)), Q, ZERO, ZERO)


def test_a_non_finite_row_is_reported_once_and_the_stopped_rows_never() -> None:
    live = np.ones(3, dtype=bool)
    guard = LawGuard(_Poisoned([1, 2]), NAMES, live=live)
    assert _step(guard, 0.0) == []
    faults = _step(guard, 0.001)
    assert [f.row for f in faults] == [1, 2]
    assert (
        faults[0].reason
        == "controller 'r1' returned non-finite voltages [nan nan nan nan] at t = 0.001 s"
    )
    assert faults[0].traceback == ""
    live[[1, 2]] = False  # the engine stops them
    assert _step(guard, 0.002) == []


def test_a_law_that_raises_fails_every_live_row() -> None:
    class Raising(CTCLaw):
        def step(self, *args):  # type: ignore[no-untyped-def]
            raise FloatingPointError("overflow in my law")

    live = np.array([True, False, True])
    guard = LawGuard(Raising([NOMINAL] * 3, 1e-3, [CTCGains()] * 3), NAMES, live=live)
    faults = _step(guard, 0.25)
    assert [f.row for f in faults] == [0, 2]
    assert faults[1].reason == (
        "controller 'r2' raised FloatingPointError: overflow in my law at t = 0.250 s"
    )
    assert "FloatingPointError: overflow in my law" in faults[1].traceback


def test_a_voltage_array_of_the_wrong_shape_fails_every_row() -> None:
    faults = _step(LawGuard(_Poisoned([], shape=3), NAMES), 0.0)
    assert [f.row for f in faults] == [0, 1, 2]
    assert "must give _Poisoned.voltage of shape (3, 4), got (3, 3) float64" in faults[0].reason


@pytest.mark.parametrize(
    ("exc", "cause"),
    [
        (ValueError("assignment destination is read-only"), "wrote into its inputs"),
        (ValueError("output array is read-only"), "wrote into its inputs"),
        (ValueError("my own read-only check"), "raised ValueError: my own read-only check"),
        (KeyError("x"), "raised KeyError: 'x'"),
        (SystemExit(), "raised SystemExit"),
        (RuntimeError("two\nlines"), "raised RuntimeError: two lines"),
    ],
)
def test_the_cause_is_one_line_and_names_what_was_raised(exc, cause) -> None:
    assert cause_of(exc).startswith(cause) and "\n" not in cause_of(exc)


def test_an_exception_that_cannot_be_printed_is_still_named() -> None:
    class UnprintableError(Exception):
        def __str__(self) -> str:
            raise TypeError("no")

    assert (
        cause_of(UnprintableError())
        == "raised UnprintableError: <its message could not be printed>"
    )


def test_a_long_message_is_cut() -> None:
    assert len(one_line("x" * 10_000)) == 300 and one_line("x" * 10_000).endswith("…")
