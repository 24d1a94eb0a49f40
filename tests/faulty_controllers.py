"""Plugin controllers that break the contract, one way each, for the fault-isolation tests.

Each is computed torque (CTC) until its fault, so that what it recorded before the fault can be
compared, bit for bit, with a CTC run. Experiment files name them ``faulty_controllers:Name``
(``tests/`` is on the path of the tests, and of the sweep workers they start).
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from omni_mj.controllers import CTC, Controller, ControlOutput, CTCLaw

FAULT_TIME = 0.1
"""When the controllers that fault mid-run do [s] (step 100 at a 1 ms period)."""


HEALTHY_KP = 101.0
"""A ``Kp`` with which :class:`Raises` does not raise (a cell of a sweep where the bug hides)."""


class Raises(CTC):
    """``compute`` raises ZeroDivisionError from t = FAULT_TIME on, unless Kp = HEALTHY_KP."""

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        if t >= FAULT_TIME - 1e-9 and np.ravel(self.gains.Kp)[0] != HEALTHY_KP:
            raise ZeroDivisionError("the plugin's own bug")
        return super().compute(t, meas, ref)


class Exits(CTC):
    """``compute`` calls ``sys.exit`` from t = FAULT_TIME on."""

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        if t >= FAULT_TIME - 1e-9:
            sys.exit(3)
        return super().compute(t, meas, ref)


class ThreeVolts(CTC):
    """Returns a (3,) voltage from t = FAULT_TIME on."""

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        out = super().compute(t, meas, ref)
        if t >= FAULT_TIME - 1e-9:
            return ControlOutput(out.voltage[:3], out.diagnostics)
        return out


class NaNVolts(CTC):
    """Returns NaN voltages from t = FAULT_TIME on."""

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        out = super().compute(t, meas, ref)
        if t >= FAULT_TIME - 1e-9:
            return ControlOutput(np.full(4, np.nan), out.diagnostics)
        return out


class ComplexVolts(CTC):
    """Returns complex voltages (a wrong dtype)."""

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        out = super().compute(t, meas, ref)
        return ControlOutput(out.voltage.astype(complex), out.diagnostics)


class Mutates(CTC):
    """Writes into ``meas.q`` from t = FAULT_TIME on."""

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        if t >= FAULT_TIME - 1e-9:
            meas.q[0] = 0.0
        return super().compute(t, meas, ref)


class NotAnOutput(CTC):
    """Returns the bare voltage array instead of a ControlOutput."""

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        return super().compute(t, meas, ref).voltage


class DropsDiagnostic(CTC):
    """Stops returning the diagnostic ``s`` from t = FAULT_TIME on."""

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        out = super().compute(t, meas, ref)
        if t >= FAULT_TIME - 1e-9:
            return ControlOutput(
                out.voltage, {k: v for k, v in out.diagnostics.items() if k != "s"}
            )
        return out


class NoGainsArgument(CTC):
    """A constructor without the ``gains`` argument (the contract is cls(nominal, dt, gains))."""

    def __init__(self, nominal, dt):  # type: ignore[no-untyped-def]
        super().__init__(nominal, dt)


class ResetRaises(CTC):
    """``reset`` raises (its ``compute`` is its own, so it runs as a per-row plugin)."""

    def reset(self) -> None:
        raise RuntimeError("cannot reset")

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        return super().compute(t, meas, ref)


class HugeVolts(CTC):
    """Asks for 1e6 V: legal, clipped to the battery (the run completes, saturated)."""

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        out = super().compute(t, meas, ref)
        return ControlOutput(np.full(4, 1e6), out.diagnostics)


class _WritesItsInputs(CTCLaw):
    def step(self, t, q, qdot, wheel, q_d, qdot_d, qddot_d):  # type: ignore[no-untyped-def]
        if t >= FAULT_TIME - 1e-9:
            q[:, 0] = 0.0
        return super().step(t, q, qdot, wheel, q_d, qdot_d, qddot_d)


class LawWritesItsInputs(CTC):
    """A batch-law plugin (runs its own :class:`CTCLaw` subclass) that writes into ``q``."""

    law_type = _WritesItsInputs


class _FailsToBuild(CTCLaw):
    def __init__(self, nominals, dt, gains):  # type: ignore[no-untyped-def]
        raise ArithmeticError("no law today")


class LawFailsToBuild(CTC):
    """A batch-law plugin whose law's constructor raises."""

    law_type = _FailsToBuild


@dataclasses.dataclass(frozen=True)
class NoGains:
    """No gains."""


class Silent(Controller):
    """Zero volts and no diagnostics at all: legal."""

    gains_type = NoGains

    def __init__(self, nominal, dt, gains):  # type: ignore[no-untyped-def]
        super().__init__(nominal, dt)

    def reset(self) -> None:
        pass

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        return ControlOutput(np.zeros(4), {})
