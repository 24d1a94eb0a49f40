"""References: analytic derivatives against finite differences; feasibility numbers by hand."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from omni_mj import config, plant
from omni_mj.feasibility import check_reference, static_wheel_loads
from omni_mj.params import Params

REFS = [
    config.ReferenceConfig(kind="circle", radius=1.0, rate=0.5),
    config.ReferenceConfig(
        kind="circle", radius=0.7, rate=-0.3, center=(0.2, -0.1), heading_mode="tangent"
    ),
    config.ReferenceConfig(kind="figure8", size=1.2, rate=0.4),
    config.ReferenceConfig(
        kind="figure8", size=1.0, rate=0.3, heading_mode="spin", spin_rate=0.2, heading=0.3
    ),
    config.ReferenceConfig(
        kind="line", start=(0.1, 0.2), velocity=(0.3, -0.1), heading_mode="tangent"
    ),
]


@pytest.mark.parametrize("ref_cfg", REFS, ids=lambda r: f"{r.kind}-{r.heading_mode}")
def test_derivatives_match_finite_differences(ref_cfg):
    ref = ref_cfg.build()
    h = 1e-5
    for t in np.linspace(0.3, 9.7, 7):
        _, qd, qdd = ref(t)
        qp, qdp, _ = ref(t + h)
        qm, qdm, _ = ref(t - h)
        dq = qp - qm
        dq[2] = np.angle(np.exp(1j * dq[2]))  # tangent headings wrap
        np.testing.assert_allclose(dq / (2 * h), qd, atol=1e-6)
        np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, atol=1e-4)


def test_circle_values():
    q, qd, qdd = config.ReferenceConfig(kind="circle", radius=1.0, rate=0.5).build()(0.0)
    np.testing.assert_allclose(q, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(qd, [0.0, 0.5, 0.0])
    np.testing.assert_allclose(qdd, [-0.25, 0.0, 0.0])


def test_feasibility_of_the_paper_circle_by_hand():
    """0.5 m/s with a fixed heading: every wheel's rim speed peaks at 0.5 m/s ⇒ 5 rad/s."""
    params = Params.table1()
    ref = config.ReferenceConfig(kind="circle", radius=1.0, rate=0.5).build()
    feas = check_reference(ref, params, duration=4 * np.pi, friction=1.0, dt=0.01)
    assert feas.peak_wheel_speed == pytest.approx(5.0, rel=1e-3)
    assert feas.wheel_speed_limit == pytest.approx(9.36, abs=0.01)
    assert np.isclose(feas.traction_limit, static_wheel_loads(params)).any()
    # With Table I's negligible inertias, V ≈ (Ra/(Kt n)) Fv φ̇ + Kb n φ̇ at 5 rad/s:
    v = (0.611 / (0.0259 * 22)) * 1.86 * 5.0 + 0.0259 * 22 * 5.0
    assert feas.peak_voltage == pytest.approx(v, rel=0.05)
    assert feas.feasible


def test_too_fast_circle_is_infeasible():
    ref = config.ReferenceConfig(kind="circle", radius=1.0, rate=1.2).build()
    feas = check_reference(ref, Params.table1(), duration=6.0, friction=1.0)
    assert not feas.feasible
    assert feas.peak_wheel_speed == pytest.approx(12.0, rel=1e-3)
    assert "peak wheel speed 12.00 rad/s" in feas.describe()


def test_static_wheel_loads_by_hand_and_in_mujoco():
    """N1 = N4, N2 = N3 (symmetry about x), N1 + N2 = mg/2, N1 x1 + N2 x2 = 0 (moment about y)."""
    params = Params.table1()
    mg = params.m * 9.81
    x1, x2 = params.l * np.cos(np.deg2rad(45)), params.l * np.cos(np.deg2rad(150))
    n1 = 0.5 * mg * -x2 / (x1 - x2)
    np.testing.assert_allclose(static_wheel_loads(params), [n1, mg / 2 - n1, mg / 2 - n1, n1])
    assert n1 / mg == pytest.approx(0.2753, abs=1e-4)
    # MuJoCo at rest: the contact normal forces on each wheel's rollers (robot of 23 kg).
    model = plant.load_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_step(model, data, nstep=2000)
    loads = np.zeros(4)
    force = np.zeros(6)
    for i in range(data.ncon):
        body = model.geom_bodyid[data.contact[i].geom2]
        wheel = model.body_parentid[body]
        k = [model.body(f"wheel{j}").id for j in range(1, 5)].index(wheel)
        mujoco.mj_contactForce(model, data, i, force)
        loads[k] += force[0]
    measured = Params.from_model(model)
    np.testing.assert_allclose(loads, static_wheel_loads(measured), rtol=0.01)
