"""The super-twisting plugin: its law by hand, its integral state, its gains, and a closed loop.

The law is checked against hand arithmetic on a small fake nominal model whose D, C are written
out here (affine in the state, as in the repository's tests/controllers/test_controllers.py,
so a law that
evaluated them at the reference instead of the measured state would get a different T).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from importlib import import_module
from pathlib import Path

import numpy as np
import pytest
from omni_mj import resources
from omni_mj.controllers import COMMON_DIAGNOSTICS, Measurement, Reference, controller_class
from omni_mj.errors import ConfigError
from omni_mj.experiment import config, runner
from omni_mj.robot.params import Params
from omni_mj.sim.task import TrackingTask, make_environment

from omni_mj_sta import DEFAULT_L, STAGains, SuperTwisting, perturbation_rate

P = Params.table1()
ALPHA = np.deg2rad([45.0, 150.0, 210.0, 315.0])
DT = 1e-3
R3 = range(3)


class FakeNominal:
    """D(q) = Dm + θ·Dθ + X·DX, C(q, q̇) = Cm + θ·Cθ + θ̇·S, B(θ) = gᵀ(θ)/r (eq. 2)."""

    params = P
    Dm = np.array([[23.0, 0.0, 0.0], [0.0, 23.5, -0.1], [0.0, -0.1, 0.7]])
    Dth = np.array([[0.8, 0.3, 0.0], [0.3, -0.6, 0.05], [0.0, 0.05, 0.1]])
    DX = np.array([[0.4, 0.0, 0.1], [0.0, 0.2, 0.0], [0.1, 0.0, 0.05]])
    Cm = np.array([[2.0, 0.3, 0.0], [0.3, 3.0, 0.2], [0.0, 0.2, 1.5]])
    Cth = np.array([[0.5, 0.0, 0.2], [0.1, -0.4, 0.0], [0.0, 0.3, 0.2]])
    S = np.array([[0.0, -23.0, 0.0], [23.0, 0.0, 0.0], [0.0, 0.0, 0.0]])

    def D(self, q):  # noqa: N802 (paper symbol)
        return self.Dm + q[2] * self.Dth + q[0] * self.DX

    def C(self, q, qdot):  # noqa: N802
        return self.Cm + q[2] * self.Cth + qdot[2] * self.S

    def B(self, q):  # noqa: N802
        th = q[2]
        return np.array([[-math.sin(a + th), math.cos(a + th), P.l] for a in ALPHA]).T / P.r

    def inverse(self, q, qdot, qddot):
        return self.D(q) @ qddot + self.C(q, qdot) @ qdot


NOM = FakeNominal()
Q, QD, WS = [0.10, -0.20, 0.30], [0.05, 0.02, -0.10], [0.3, -0.1, 0.2, 0.4]
QREF, QDREF, QDDREF = [0.12, -0.15, 0.25], [0.00, 0.04, -0.05], [0.01, 0.00, 0.02]


def meas(q=Q, qd=QD) -> Measurement:
    return Measurement(q=np.array(q), qdot=np.array(qd), wheel_speed=np.array(WS))


def ref() -> Reference:
    return Reference(q=np.array(QREF), qdot=np.array(QDREF), qddot=np.array(QDDREF))


def sgn(x: float) -> float:
    return float((x > 0) - (x < 0))


def hand_D(q):  # noqa: N802
    F = FakeNominal
    return [[F.Dm[i][k] + q[2] * F.Dth[i][k] + q[0] * F.DX[i][k] for k in range(3)] for i in R3]


def hand_C(q, qd):  # noqa: N802
    F = FakeNominal
    return [[F.Cm[i][k] + q[2] * F.Cth[i][k] + qd[2] * F.S[i][k] for k in range(3)] for i in R3]


def matvec(M, x):
    return [sum(M[i][k] * x[k] for k in range(3)) for i in range(3)]


def hand_sta(q, qd, v, lam, k1):
    """e, s and T = D̂(q̈_d + Λė) + Ĉ(q̇_d + Λe) + D̂ [k1 |s|^½ sgn(s) + v], entry by entry."""
    e = [QREF[i] - q[i] for i in range(3)]
    ed = [QDREF[i] - qd[i] for i in range(3)]
    s = [ed[i] + lam[i] * e[i] for i in range(3)]
    D, C = hand_D(q), hand_C(q, qd)
    a = matvec(D, [QDDREF[i] + lam[i] * ed[i] for i in range(3)])
    b = matvec(C, [QDREF[i] + lam[i] * e[i] for i in range(3)])
    u = matvec(D, [k1[i] * math.sqrt(abs(s[i])) * sgn(s[i]) + v[i] for i in range(3)])
    return e, s, [a[i] + b[i] + u[i] for i in range(3)]


# --- The law ----------------------------------------------------------------------------------


def test_first_step_is_the_equivalent_control_plus_the_square_root_term() -> None:
    ctl = SuperTwisting(NOM, DT)
    lam, k1 = [45.0] * 3, [1.5 * math.sqrt(x) for x in DEFAULT_L]
    e, s, T = hand_sta(Q, QD, [0.0] * 3, lam, k1)
    d = ctl.compute(0.0, meas(), ref()).diagnostics
    assert set(COMMON_DIAGNOSTICS) | {"v"} == set(d)
    np.testing.assert_allclose(d["e"], e, atol=1e-15)
    np.testing.assert_allclose(d["s"], s, rtol=1e-12)
    np.testing.assert_allclose(d["T"], T, rtol=1e-12)
    np.testing.assert_array_equal(d["v"], np.zeros(3))


def test_second_step_uses_the_integral_of_the_first() -> None:
    g = STAGains(Lambda=(5.0, 7.0, 9.0), k1=(2.0, 3.0, 4.0), k2=(10.0, 20.0, 30.0))
    ctl = SuperTwisting(NOM, DT, g)
    _, s0, _ = hand_sta(Q, QD, [0.0] * 3, g.Lambda, g.k1)
    v1 = [DT * g.k2[i] * sgn(s0[i]) for i in range(3)]  # forward Euler of v̇ = k2 sgn(s)
    ctl.compute(0.0, meas(), ref())
    q2, qd2 = [0.11, -0.19, 0.29], [0.04, 0.03, -0.08]
    _, s1, T1 = hand_sta(q2, qd2, v1, g.Lambda, g.k1)
    d = ctl.compute(DT, meas(q2, qd2), ref()).diagnostics
    np.testing.assert_allclose(d["v"], v1, rtol=1e-12)
    np.testing.assert_allclose(d["T"], T1, rtol=1e-12)
    assert all(x != 0.0 for x in s1)  # every axis of this step's T really used v1


def test_v_integrates_k2_sgn_s_dt_per_call_and_reset_clears_it() -> None:
    g = STAGains(k2=(3.0, 5.0, 7.0))
    ctl = SuperTwisting(NOM, DT, g)
    # q = q_d, q̇_d − q̇ = (+0.1, −0.2, 0): s = (+0.1, −0.2, 0), so sgn(s) = (+1, −1, 0)
    m = meas(q=QREF, qd=[QDREF[0] - 0.1, QDREF[1] + 0.2, QDREF[2]])
    n = 25
    for k in range(n):
        d = ctl.compute(k * DT, m, ref()).diagnostics
        np.testing.assert_allclose(d["v"], [3.0 * DT * k, -5.0 * DT * k, 0.0], rtol=1e-12)
    np.testing.assert_allclose(ctl.v, [3.0 * DT * n, -5.0 * DT * n, 0.0], rtol=1e-12)
    ctl.reset()
    np.testing.assert_array_equal(ctl.v, np.zeros(3))
    np.testing.assert_array_equal(ctl.compute(0.0, m, ref()).diagnostics["v"], np.zeros(3))


# --- Gains --------------------------------------------------------------------------------------


def test_default_gains_follow_levant_from_the_bound_and_explicit_gains_override() -> None:
    g = STAGains()
    assert g.Lambda == (45.0, 45.0, 45.0)
    assert g.k1 == pytest.approx([1.5 * math.sqrt(x) for x in DEFAULT_L], rel=1e-15)
    assert g.k2 == pytest.approx([1.1 * x for x in DEFAULT_L], rel=1e-15)
    h = STAGains(L=(4.0, 9.0, 16.0), k2=0.5)
    assert h.k1 == pytest.approx((3.0, 4.5, 6.0), rel=1e-15)
    assert h.k2 == (0.5, 0.5, 0.5)


@pytest.mark.parametrize(
    ("field", "value"),
    [("Lambda", 0.0), ("L", -1.0), ("k1", float("nan")), ("k2", (1.0, 2.0)), ("k1", "big")],
)
def test_invalid_gain_names_the_field(field: str, value: object) -> None:
    msg = f"STAGains.{field} must be a scalar or 3 finite numbers > 0, got {value!r}"
    with pytest.raises(ConfigError) as info:
        STAGains(**{field: value})
    assert str(info.value) == msg


def test_invalid_dt_is_refused_by_the_base_class() -> None:
    with pytest.raises(ConfigError, match=r"^SuperTwisting: dt must be a finite number > 0"):
        SuperTwisting(NOM, 0.0)


def test_the_entry_point_names_this_class() -> None:
    meta = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text("utf-8"))
    target = meta["project"]["entry-points"]["omni_mj.controllers"]["sta"]
    module, _, name = target.partition(":")
    assert getattr(import_module(module), name) is SuperTwisting
    assert SuperTwisting.name == "sta"
    # installed, omni_mj's registry finds it by that name, and by its module path
    assert controller_class("sta") is SuperTwisting
    assert controller_class("omni_mj_sta:SuperTwisting") is SuperTwisting


# --- On the repository's plant: scenario A's circle -----------------------------------------


@pytest.fixture(scope="module")
def scenario_a():
    cfg = config.load(resources.experiments_dir() / "paper_a_exact.toml")
    cfg = dataclasses.replace(cfg, timing=dataclasses.replace(cfg.timing, duration=3.0))
    prepared = runner.prepare(cfg)
    return cfg, prepared.model, prepared.nominal, prepared.feasibility


def test_default_bound_covers_a_50_percent_model_error_on_the_circle(scenario_a) -> None:
    cfg, _, nominal, _ = scenario_a
    period = 2 * math.pi / cfg.reference.rate  # one lap covers every phase of the circle
    rate = perturbation_rate(nominal, cfg.reference.build(), period, relative_error=0.5)
    assert np.all(rate <= np.array(DEFAULT_L))
    assert rate.max() >= 0.8 * min(DEFAULT_L)  # and not a needlessly large bound


def test_closed_loop_circle_settles_inside_the_papers_sliding_bound(scenario_a) -> None:
    """3 s of scenario A's circle from q(0) = (0.5, 0.5, 0.5), the controller built directly.

    Tolerance, derived: the paper's ultimate bound for SPAC on the same surface s = ė + Λe is
    ‖s‖ ≤ √(n / (2 K_min)) = √(3/200) = 0.122 (eq. 31, DESIGN §4); on s the error obeys
    ė = −Λe + s, so ‖e‖ ≤ ‖s‖/Λ = 2.7 mm once the transient has decayed. Settling time: moving
    the initial 0.71 m at the traction limit μg ≈ 9.8 m/s² takes at least 2√(0.71/9.8) = 0.54 s,
    and on the surface the error decays from 0.71 m to 2.7 mm in ln(0.71/0.0027)/Λ = 0.12 s;
    t ≥ 1.5 s leaves more than twice that. The reference is feasible (its peak voltage is
    below the supply), and a continuous control on the surface adds only small corrections to
    it, so after settling no wheel may saturate (SPAC's sgn(s) saturates 84 % of that time).
    """
    cfg, model, nominal, feasibility = scenario_a
    assert feasibility.feasible
    dt = cfg.timing.control_period
    ctl = SuperTwisting(nominal, dt)
    env = make_environment(model, TrackingTask(cfg.reference.build(), cfg.initial.q), dt)
    timestep = env.reset()
    n = round(cfg.timing.duration / dt)
    t_settle, s_bound = 1.5, math.sqrt(3 / (2 * 100.0))
    tol = s_bound / min(ctl.gains.Lambda)
    e_max, saturated = 0.0, 0
    for k in range(n):
        o = timestep.observation
        m = Measurement(q=o["q"], qdot=o["qdot"], wheel_speed=o["wheel_speed"])
        r = Reference(q=o["q_ref"], qdot=o["qdot_ref"], qddot=o["qddot_ref"])
        out = ctl.compute(k * dt, m, r)
        if k * dt >= t_settle:
            e_max = max(e_max, float(np.linalg.norm(out.diagnostics["e"])))
            saturated += int(np.any(out.diagnostics["saturated"]))
        timestep = env.step(out.voltage)
    assert e_max <= tol
    assert saturated == 0
