"""A plugin controller that follows a script (:func:`outputs.faults`): the fuzzer's puppet.

Experiment files name it ``scripted:Scripted``; its gains pick its script from :data:`SCRIPTS`
(set by the test before each case), so that one prepared experiment serves every case.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from omni_mj.controllers import Controller, ControlOutput

SCRIPTS: dict[int, dict] = {}
"""Script number → what the controller does (:func:`outputs.faults`)."""
DIAGNOSTICS = {"x": np.zeros(3), "y": 0.0}
"""The diagnostics of every step before the fault."""


@dataclasses.dataclass(frozen=True)
class ScriptGains:
    """Which script the controller follows."""

    script: int = 0


class Scripted(Controller):
    """Legal voltages (``before``) until the script's step, then the script's ``kind``."""

    gains_type = ScriptGains

    def __init__(self, nominal, dt, gains):  # type: ignore[no-untyped-def]
        super().__init__(nominal, dt)
        self.script = SCRIPTS[gains.script]
        if self.script["kind"] == "init":
            raise self.script["payload"]
        self.k = 0

    def reset(self) -> None:
        if self.script["kind"] == "reset":
            raise self.script["payload"]
        self.k = 0

    def compute(self, t, meas, ref):  # type: ignore[no-untyped-def]
        s, k = self.script, self.k
        self.k += 1
        if k < s["step"] or s["kind"] in ("init", "reset"):
            return ControlOutput(s["before"].copy(), dict(DIAGNOSTICS))
        kind, payload = s["kind"], s["payload"]
        if kind == "volts":
            return ControlOutput(payload, dict(DIAGNOSTICS))  # type: ignore[arg-type]
        if kind == "raise":
            raise payload
        if kind == "mutate":
            owner, name = s["what"].split(".")
            arr = getattr(meas if owner == "meas" else ref, name)
            if payload == "setitem":
                arr[0] = 1.0
            elif payload == "iadd":
                arr += 1.0
            elif payload == "fill":
                arr.fill(0.0)
            else:
                np.copyto(arr, 0.0)
            return ControlOutput(s["before"].copy(), dict(DIAGNOSTICS))
        if kind == "output":
            return payload
        return ControlOutput(s["before"].copy(), payload)  # type: ignore[arg-type]
