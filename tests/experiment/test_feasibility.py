"""check_reference on stacks of samples gives the numbers of the nominal inverse dynamics and
``pinv(B)`` evaluated sample by sample (DerivedModel), and its verdict and message."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from omni_mj.experiment.feasibility import (
    Feasibility,
    check_reference,
    sampled_span,
    static_wheel_loads,
)
from omni_mj.robot import kinematics
from omni_mj.robot.dynamics import DerivedModel
from omni_mj.robot.motor import max_wheel_speed, motor_voltage
from omni_mj.robot.params import Params
from omni_mj.sim import references as refs


def _per_sample(reference, params: Params, duration: float, mu: float, dt: float = 0.005):
    """The check written sample by sample: D q̈ + C q̇, τ = pinv(B) T, φ̇ = g q̇ / r."""
    model = DerivedModel(params)
    times = np.arange(0.0, sampled_span(reference, duration) + dt / 2, dt)
    q, qd, qdd = reference.sample(times)
    volts, speeds, forces, prev = [], [], [], None
    for k in range(len(times)):
        tau = np.linalg.pinv(model.B(q[k])) @ model.inverse(q[k], qd[k], qdd[k])
        phid = kinematics.wheel_speeds(q[k], qd[k], r=params.r, l=params.l, alpha=params.alpha)
        phidd = np.zeros(4) if prev is None else (phid - prev) / dt
        prev = phid
        volts.append(np.abs(motor_voltage(tau, phid, params)).max())
        speeds.append(np.abs(phid).max())
        forces.append(np.abs((tau - params.Jw * phidd - params.Fv * phid) / params.r))
    forces = np.array(forces[1:] or forces)
    grip = mu * static_wheel_loads(params)
    worst = int(np.argmax(forces.max(axis=0) / grip))
    return Feasibility(
        max(volts), params.Vs, max(speeds), max_wheel_speed(params),
        forces[:, worst].max(), grip[worst],
    )  # fmt: skip


CASES = {
    "circle-fixed": (refs.Trajectory("circle", refs.circle(1.0, 0.5)), 20.0),
    "circle-tangent": (refs.Trajectory("c", refs.circle(0.8, -1.1, (0.2, 0.1)), "tangent"), 8.0),
    "figure8-spin": (refs.Trajectory("f", refs.figure8(1.5, 0.7), "spin", 0.3, 0.9), 30.0),
    "fast-circle": (refs.Trajectory("circle", refs.circle(2.0, 3.0), "fixed", 0.4), 5.0),
    "one-sample": (refs.Trajectory("circle", refs.circle(1.0, 0.5)), 0.002),
}


@pytest.mark.parametrize("name", CASES, ids=str)
def test_stacked_check_is_the_per_sample_check(name: str) -> None:
    reference, duration = CASES[name]
    params = Params.table1().replace(m=1.3 * Params.table1().m)
    got = check_reference(reference, params, duration, 0.6)
    want = _per_sample(reference, params, duration, 0.6)
    for field, value in dataclasses.asdict(want).items():
        assert getattr(got, field) == pytest.approx(value, rel=1e-12, abs=1e-12), field
    assert (got.feasible, got.describe()) == (want.feasible, want.describe())


def test_a_non_finite_sample_is_refused_with_the_field_named() -> None:
    def path(t: float) -> refs.State:
        return np.array([np.nan if t > 0.1 else 0.0, 0.0]), np.ones(2), np.zeros(2)

    with pytest.raises(ValueError, match=r"^q must be a finite array of shape \(3,\), got non-fin"):
        check_reference(refs.Trajectory("x", refs.Path(path, 0.0, 0.0)), Params.table1(), 1.0, 1.0)
