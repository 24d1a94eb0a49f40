"""PID + FF: fixed-gain PID on e plus the nominal inverse dynamics along the reference, checked
by hand on the fake nominal model of ``test_controllers`` (whose D depends on X and θ, and C on
θ and θ̇, so a feed-forward evaluated at the measured state instead of the reference differs)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from test_controllers import (
    DT,
    NOM,
    QD,
    QDDREF,
    QDREF,
    QREF,
    WS,
    hand_C,
    hand_D,
    hand_e_edot,
    matvec,
    meas,
    ref,
)

from omni_mj.controllers import PIDFF, PIDFFGains, make_controller


def hand_ff(qr=QREF, qdr=QDREF, qddr=QDDREF):
    """D̂(q_d) q̈_d + Ĉ(q_d, q̇_d) q̇_d, entry by entry."""
    Da, Cv = matvec(hand_D(qr), qddr), matvec(hand_C(qr, qdr), qdr)
    return [Da[i] + Cv[i] for i in range(3)]


def test_zero_error_gives_the_pure_feedforward() -> None:
    ctl = PIDFF(NOM, DT)
    out = ctl.compute(0.0, meas(q=QREF, qd=QDREF), ref())
    d = out.diagnostics
    np.testing.assert_allclose(d["T"], hand_ff(), rtol=1e-12)
    np.testing.assert_allclose(d["feedforward"], hand_ff(), rtol=1e-12)
    np.testing.assert_array_equal(d["e"], np.zeros(3))
    np.testing.assert_array_equal(d["s"], np.zeros(3))


def test_pid_term_and_integral_by_hand() -> None:
    Kp, Kd, Ki = (400.0, 900.0, 30.0), (50.0, 60.0, 2.0), (1000.0, 2000.0, 10.0)
    ctl = PIDFF(NOM, DT, PIDFFGains(Kp=Kp, Kd=Kd, Ki=Ki))
    e, edot = hand_e_edot()
    ff = hand_ff()  # at the reference, not at the measured Q, QD
    T = [ff[i] + Kp[i] * e[i] + Kd[i] * edot[i] for i in range(3)]  # I_0 = 0
    d = ctl.compute(0.0, meas(), ref()).diagnostics
    np.testing.assert_allclose(d["T"], T, rtol=1e-12)
    np.testing.assert_allclose(d["s"], [e[i] + Kd[i] * edot[i] / Kp[i] for i in range(3)])
    np.testing.assert_array_equal(d["e_int"], np.zeros(3))
    assert not d["saturated"].any()
    # second step: I_1 = e_0 dt enters with K_i
    q2 = [0.11, -0.19, 0.29]
    e2, edot2 = hand_e_edot(q=q2)
    I1 = [e[i] * DT for i in range(3)]
    T2 = [ff[i] + Kp[i] * e2[i] + Kd[i] * edot2[i] + Ki[i] * I1[i] for i in range(3)]
    d2 = ctl.compute(DT, meas(q=q2), ref()).diagnostics
    np.testing.assert_allclose(d2["e_int"], I1, rtol=1e-12)
    np.testing.assert_allclose(d2["T"], T2, rtol=1e-12)
    np.testing.assert_allclose(ctl.e_int, [I1[i] + e2[i] * DT for i in range(3)], rtol=1e-12)


@pytest.mark.parametrize("anti_windup", [True, False])
def test_anti_windup_stops_the_integral_while_a_wheel_saturates(anti_windup: bool) -> None:
    ctl = PIDFF(NOM, DT, PIDFFGains(anti_windup=anti_windup))
    far = [QREF[0] - 1.0, QREF[1] + 1.0, QREF[2]]  # 1 m off: K_p e ≈ 7500 N, far beyond 24 V
    out = ctl.compute(0.0, meas(q=far, qd=QD, ws=WS), ref())
    assert out.diagnostics["saturated"].any()
    e = np.subtract(QREF, far)
    expected = np.zeros(3) if anti_windup else e * DT
    np.testing.assert_allclose(ctl.e_int, expected, rtol=1e-12, atol=0.0)


def test_default_gains_are_a_triple_pole_at_minus_omega() -> None:
    g = PIDFFGains()
    w, m = 10.0, (25.0, 25.0, 0.72)
    np.testing.assert_allclose(g.Kp, [3 * w * w * mi for mi in m], rtol=1e-12)  # 7500, 216
    np.testing.assert_allclose(g.Kd, [3 * w * mi for mi in m], rtol=1e-12)  # 750, 21.6
    np.testing.assert_allclose(g.Ki, [w**3 * mi for mi in m], rtol=1e-12)  # 25000, 720
    assert g.anti_windup is True
    # m s³ + K_d s² + K_p s + K_i = m (s + ω)³ per axis
    for i in range(3):
        roots = np.roots([m[i], g.Kd[i], g.Kp[i], g.Ki[i]])
        np.testing.assert_allclose(roots, -w, atol=1e-3)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"Kp": 0.0}, "PIDFFGains.Kp must be a scalar or 3 finite numbers > 0, got 0.0"),
        ({"Kd": -1.0}, "PIDFFGains.Kd must be a scalar or 3 finite numbers ≥ 0, got -1.0"),
        ({"Ki": math.nan}, "PIDFFGains.Ki must be a scalar or 3 finite numbers ≥ 0, got nan"),
        ({"anti_windup": 1}, "PIDFFGains.anti_windup must be a bool, got 1"),
    ],
)
def test_bad_gains_raise_clear_errors(kwargs, message: str) -> None:
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        PIDFFGains(**kwargs)


def test_make_controller_builds_pid_ff_by_name_and_reset_clears_the_integral() -> None:
    ctl = make_controller("pid_ff", NOM, DT, {"Ki": 0.0, "Kd": 0})
    assert isinstance(ctl, PIDFF) and ctl.gains.Ki == (0.0,) * 3 and ctl.gains.Kd == (0.0,) * 3
    ctl = make_controller("pid_ff", NOM, DT)
    ctl.compute(0.0, meas(), ref())
    assert np.any(ctl.e_int != 0)
    ctl.reset()
    np.testing.assert_array_equal(ctl.e_int, np.zeros(3))
