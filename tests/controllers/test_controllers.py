"""Control laws checked against hand arithmetic from the paper's equations (9)–(21).

The laws are tested with a small fake nominal model whose D, C are written out here (affine in
the state: D in q, C in q and q̇, so a law that evaluates them at the reference instead of the
measured state gets a different T), so the expected T follows from the printed equations alone;
one test also runs every controller on the project's real nominal model.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj.controllers import (
    COMMON_DIAGNOSTICS,
    CTC,
    RBFSMC,
    SPAC,
    TSMC,
    CTCGains,
    Measurement,
    RBFLayer,
    RBFSMCGains,
    Reference,
    SPACGains,
    TSMCGains,
    available,
    controller_class,
    make_controller,
    make_gains,
    register,
    registry,
)
from omni_mj.errors import ConfigError
from omni_mj.experiment import config
from omni_mj.robot.dynamics import make_nominal
from omni_mj.robot.params import Params

P = Params.table1()
ALPHA = np.deg2rad([45.0, 150.0, 210.0, 315.0])
CENTRES = [-0.15, -0.10, -0.05, 0.0, 0.05, 0.10, 0.15]  # 0.1·[-1.5 … 1.5], §IV
WIDTH = 0.5
DT = 1e-3


class FakeNominal:
    """D(q) = Dm + θ·Dθ + X·DX,  C(q, q̇) = Cm + θ·Cθ + θ̇·S (written out), and the eq. (2)
    input matrix B(θ) = gᵀ(θ)/r. D stays symmetric positive definite for |θ|, |X| ≲ 1; S is
    skew, like the Coriolis term of a rotating body."""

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

# A fixed state and reference (small values, so the Gaussians are not all ≈ 0).
Q = [0.10, -0.20, 0.30]
QD = [0.05, 0.02, -0.10]
WS = [0.3, -0.1, 0.2, 0.4]
QREF = [0.12, -0.15, 0.25]
QDREF = [0.00, 0.04, -0.05]
QDDREF = [0.01, 0.00, 0.02]


def meas(q=Q, qd=QD, ws=WS) -> Measurement:
    return Measurement(q=np.array(q), qdot=np.array(qd), wheel_speed=np.array(ws))


def ref(q=QREF, qd=QDREF, qdd=QDDREF) -> Reference:
    return Reference(q=np.array(q), qdot=np.array(qd), qddot=np.array(qdd))


def sgn(x: float) -> float:
    return (x > 0) - (x < 0)


def hand_e_edot(q=Q, qd=QD, qr=QREF, qdr=QDREF):
    e = [qr[i] - q[i] for i in range(3)]  # eq. (9)
    edot = [qdr[i] - qd[i] for i in range(3)]
    return e, edot


def hand_h(e, edot, qr=QREF, qdr=QDREF, qddr=QDDREF):
    """h_ij = exp(−‖x_i − c_j‖² / (2b²)), x_i = [e_i, ė_i, q_d,i, q̇_d,i, q̈_d,i] (13), (15)."""
    h = []
    for i in range(3):
        x = [e[i], edot[i], qr[i], qdr[i], qddr[i]]
        h.append([math.exp(-sum((xk - c) ** 2 for xk in x) / (2 * WIDTH**2)) for c in CENTRES])
    return h


def matvec(M, v):
    return [sum(M[i][k] * v[k] for k in range(3)) for i in range(3)]


def hand_D(q):  # noqa: N802 (paper symbol)
    """D(q) of FakeNominal, entry by entry."""
    F = FakeNominal
    return [
        [F.Dm[i][k] + q[2] * F.Dth[i][k] + q[0] * F.DX[i][k] for k in range(3)] for i in range(3)
    ]


def hand_C(q, qd):  # noqa: N802
    """C(q, q̇) of FakeNominal, entry by entry."""
    F = FakeNominal
    return [
        [F.Cm[i][k] + q[2] * F.Cth[i][k] + qd[2] * F.S[i][k] for k in range(3)] for i in range(3)
    ]


# --- RBF layer ------------------------------------------------------------------------------


def test_rbf_layer_is_the_gaussian_of_eq13_corrected() -> None:
    e, edot = hand_e_edot()
    h = RBFLayer().features(
        np.array(e), np.array(edot), np.array(QREF), np.array(QDREF), np.array(QDDREF)
    )
    assert h.shape == (3, 7)
    np.testing.assert_allclose(h, hand_h(e, edot), rtol=1e-12)
    # an input sitting on centre j gives h_ij = 1, and a far input gives ≈ 0 (not ∞)
    x = np.full((3, 5), 0.05)
    x[2] = 50.0
    hx = RBFLayer()(x)
    assert hx[0, 4] == pytest.approx(1.0)
    assert np.all(hx[2] < 1e-300)
    assert np.all((hx >= 0) & (hx <= 1))


# --- SPAC -----------------------------------------------------------------------------------


def hand_spac_t(phi, e, edot, h, K=100.0, lam=45.0, k_sw=0.7):
    """Eq. (10), (20): T_i = ½ φ̂ s_i ‖h_i‖² + K_i s_i + (ε_N + b_d) sgn(s_i)."""
    s = [edot[i] + lam * e[i] for i in range(3)]
    hn2 = [sum(v * v for v in h[i]) for i in range(3)]
    T = [0.5 * phi * s[i] * hn2[i] + K * s[i] + k_sw * sgn(s[i]) for i in range(3)]
    return s, hn2, T


def test_spac_law_and_adaptive_step_by_hand() -> None:
    ctl = SPAC(NOM, DT)
    assert ctl.phi_hat == 0.0  # φ̂(0) = 0
    e, edot = hand_e_edot()
    h = hand_h(e, edot)
    s, hn2, T = hand_spac_t(0.0, e, edot, h)
    out = ctl.compute(0.0, meas(), ref())
    d = out.diagnostics
    np.testing.assert_allclose(d["e"], e, atol=1e-15)
    np.testing.assert_allclose(d["s"], s, rtol=1e-12)
    np.testing.assert_allclose(d["h_norm2"], hn2, rtol=1e-12)
    np.testing.assert_allclose(d["T"], T, rtol=1e-12)
    assert d["phi_hat"] == 0.0
    # eq. (21), forward Euler: φ̂_1 = φ̂_0 + dt·(γ/2)·Σ s_i² ‖h_i‖²
    phi1 = 0.0 + DT * (300.0 / 2) * sum(s[i] ** 2 * hn2[i] for i in range(3))
    assert phi1 > 0
    assert ctl.phi_hat == pytest.approx(phi1, rel=1e-12)
    # the second step's T uses φ̂_1
    q2 = [0.11, -0.19, 0.29]
    e2, edot2 = hand_e_edot(q=q2)
    _, _, T2 = hand_spac_t(phi1, e2, edot2, hand_h(e2, edot2))
    out2 = ctl.compute(DT, meas(q=q2), ref())
    np.testing.assert_allclose(out2.diagnostics["T"], T2, rtol=1e-12)
    assert out2.diagnostics["phi_hat"] == pytest.approx(phi1, rel=1e-12)


def test_spac_nonzero_phi_and_custom_gains_by_hand() -> None:
    g = SPACGains(K=(10.0, 20.0, 30.0), Lambda=5.0, gamma=2.0, eps_N=0.1, b_d=0.05, phi0=40.0)
    ctl = SPAC(NOM, DT, g)
    e, edot = hand_e_edot()
    h = hand_h(e, edot)
    s = [edot[i] + 5.0 * e[i] for i in range(3)]
    hn2 = [sum(v * v for v in h[i]) for i in range(3)]
    K = [10.0, 20.0, 30.0]
    T = [0.5 * 40.0 * s[i] * hn2[i] + K[i] * s[i] + 0.15 * sgn(s[i]) for i in range(3)]
    np.testing.assert_allclose(ctl.compute(0.0, meas(), ref()).diagnostics["T"], T, rtol=1e-12)


def test_spac_feedforward_and_boundary_layer_variants_by_hand() -> None:
    lam, Phi = 45.0, 1.0
    ctl = SPAC(NOM, DT, SPACGains(feedforward=True, boundary_layer=Phi))
    e, edot = hand_e_edot()
    s = [edot[i] + lam * e[i] for i in range(3)]
    # F̂ = D̂(q)(q̈_d + Λė) + Ĉ(q, q̇)(q̇_d + Λe), at the measured q, q̇ (SPAC docstring); the
    # fake D, C change with q and q̇, so D̂(q_d) or Ĉ(q, q̇_d) would give another T
    assert QREF[2] != Q[2] and QREF[0] != Q[0] and QDREF[2] != QD[2]
    Fd = matvec(hand_D(Q), [QDDREF[i] + lam * edot[i] for i in range(3)])
    Fc = matvec(hand_C(Q, QD), [QDREF[i] + lam * e[i] for i in range(3)])
    F = [Fd[i] + Fc[i] for i in range(3)]
    sat = [max(-1.0, min(1.0, s[i] / Phi)) for i in range(3)]
    T = [100.0 * s[i] + 0.7 * sat[i] + F[i] for i in range(3)]  # φ̂ = 0 at step 0
    assert any(abs(x) < 1.0 for x in sat) and any(abs(x) == 1.0 for x in sat)
    np.testing.assert_allclose(ctl.compute(0.0, meas(), ref()).diagnostics["T"], T, rtol=1e-12)


def test_spac_feedforward_alone_by_hand() -> None:
    """The variant adds F̂ = D̂(q)(q̈_d + Λė) + Ĉ(q, q̇)(q̇_d + Λe) to eq. (20), nothing else."""
    lam = 45.0
    ctl = SPAC(NOM, DT, SPACGains(feedforward=True))
    e, edot = hand_e_edot()
    _, _, T0 = hand_spac_t(0.0, e, edot, hand_h(e, edot))  # φ̂ = 0 at step 0: K s + 0.7 sgn(s)
    Fd = matvec(hand_D(Q), [QDDREF[i] + lam * edot[i] for i in range(3)])
    Fc = matvec(hand_C(Q, QD), [QDREF[i] + lam * e[i] for i in range(3)])
    T = [T0[i] + Fd[i] + Fc[i] for i in range(3)]
    # each entry is a sum of ≤ 9 rounded products and sums of terms no larger than the largest
    # |term| here, so the two evaluation orders differ by ≤ 16 ε of it
    terms = np.abs([*T0, *Fd, *Fc])
    got = ctl.compute(0.0, meas(), ref()).diagnostics["T"]
    np.testing.assert_allclose(got, T, rtol=0, atol=16 * np.finfo(float).eps * terms.max())
    assert not np.allclose(T, T0)  # the feed-forward is not negligible at this state


@pytest.mark.parametrize(
    ("cls", "options"),
    [(SPAC, {"feedforward": False, "boundary_layer": 0.0, "leakage": 0.0}),
     (TSMC, {"reaching_free": False, "anti_windup": False})],
)  # fmt: skip
def test_options_off_are_the_default_law_bit_for_bit(cls, options) -> None:
    """The options written out as off give the default law's bits on every step, as does a
    fresh default controller (no state leaks between instances)."""
    rng = np.random.default_rng(7)
    gains_type = SPACGains if cls is SPAC else TSMCGains
    default, explicit = cls(NOM, DT), cls(NOM, DT, gains_type(**options))
    for k, (m, r) in enumerate(random_inputs(rng, 200)):
        a, b = default.compute(k * DT, m, r), explicit.compute(k * DT, m, r)
        np.testing.assert_array_equal(a.voltage, b.voltage)
        for key in a.diagnostics:
            np.testing.assert_array_equal(a.diagnostics[key], b.diagnostics[key], err_msg=key)


def random_inputs(rng, n):
    for _ in range(n):
        yield (
            meas(q=rng.normal(0, 0.3, 3), qd=rng.normal(0, 0.3, 3), ws=rng.normal(0, 3, 4)),
            ref(q=rng.normal(0, 0.3, 3), qd=rng.normal(0, 0.3, 3), qdd=rng.normal(0, 0.3, 3)),
        )


def test_spac_phi_hat_never_decreases_without_leakage() -> None:
    rng = np.random.default_rng(3)
    ctl = SPAC(NOM, DT)
    prev = ctl.phi_hat
    for k, (m, r) in enumerate(random_inputs(rng, 2000)):
        ctl.compute(k * DT, m, r)
        assert ctl.phi_hat >= prev
        prev = ctl.phi_hat
    assert prev > 0.0


@pytest.mark.parametrize("phi0", [0.0, 5000.0])
def test_spac_leakage_keeps_phi_hat_bounded_under_persistent_excitation(phi0: float) -> None:
    """σ-mod: dφ̂/dt = (γ/2)S − σγφ̂, S = Σ s_i²‖h_i‖². Where φ̂ > S/(2σ) the rate is < 0, so
    φ̂(t) ≤ max(φ̂(0), sup S/(2σ)); forward Euler keeps this exactly for σγdt ≤ 1 because
    φ̂_{k+1} = (1−a)φ̂_k + a·S_k/(2σ), a = σγdt, is a convex combination."""
    sigma = 0.05
    ctl = SPAC(NOM, DT, SPACGains(leakage=sigma, phi0=phi0))
    free = SPAC(NOM, DT, SPACGains(phi0=phi0))
    rng = np.random.default_rng(4)
    sup = 0.0
    phis = []
    for k, (m, r) in enumerate(random_inputs(rng, 6000)):
        out = ctl.compute(k * DT, m, r)
        free.compute(k * DT, m, r)
        S = float(np.dot(out.diagnostics["s"] ** 2, out.diagnostics["h_norm2"]))
        sup = max(sup, S / (2 * sigma))
        bound = max(phi0, sup)
        assert 0.0 <= ctl.phi_hat <= bound * (1 + 1e-12)
        phis.append(ctl.phi_hat)
    # the leaky estimate settles (its second half does not drift upward) ...
    half = np.array(phis[3000:])
    assert half.max() <= max(phi0, sup)
    assert abs(half[-1000:].mean() - half[:1000].mean()) < 0.25 * max(half.mean(), 1e-9)
    # ... while without leakage it grows on the same data
    assert free.phi_hat > ctl.phi_hat


def test_spac_rejects_unstable_euler_leakage() -> None:
    with pytest.raises(ValueError, match=r"sigma\*gamma\*dt must be <= 1"):
        SPAC(NOM, 0.01, SPACGains(leakage=1.0, gamma=300.0))


# --- TSMC -----------------------------------------------------------------------------------


def test_tsmc_law_and_integral_by_hand() -> None:
    lam = 45.0
    lam_i = lam**2 / 4  # default Λ_I
    ctl = TSMC(NOM, DT)
    assert TSMCGains().Lambda_I == (506.25, 506.25, 506.25)
    integ = [0.0, 0.0, 0.0]  # I_0 = 0
    for step, q in enumerate([Q, [0.11, -0.19, 0.29]]):
        e, edot = hand_e_edot(q=q)
        # σ = ė + Λe + Λ_I ∫e; ∫e at step 1 is dt·e_0 (forward Euler)
        sigma = [edot[i] + lam * e[i] + lam_i * integ[i] for i in range(3)]
        a = [QDDREF[i] + lam * edot[i] + lam_i * e[i] for i in range(3)]
        # D̂(q) a + Ĉ(q, q̇) q̇ at the measured q, q̇ (not at q_d, q̇_d)
        Da, Cq = matvec(hand_D(q), a), matvec(hand_C(q, QD), QD)
        T = [Da[i] + Cq[i] + 100.0 * sigma[i] + 0.7 * sgn(sigma[i]) for i in range(3)]
        d = ctl.compute(step * DT, meas(q=q), ref()).diagnostics
        np.testing.assert_allclose(d["s"], sigma, rtol=1e-12)
        np.testing.assert_allclose(d["T"], T, rtol=1e-12)
        integ = [integ[i] + DT * e[i] for i in range(3)]


def test_tsmc_options_default_off_and_validated_as_bools() -> None:
    g = TSMCGains()
    assert g.reaching_free is False and g.anti_windup is False
    for name in ("reaching_free", "anti_windup"):
        for bad in (1, 0, "yes", None):
            message = f"TSMCGains.{name} must be a bool, got {bad!r}"
            with pytest.raises(ValueError, match="^" + __import__("re").escape(message) + "$"):
                TSMCGains(**{name: bad})
        assert getattr(TSMCGains(**{name: True}), name) is True
        assert getattr(TSMCGains(**{name: np.bool_(True)}), name) is True
    with pytest.raises(ValueError, match=r"TSMCGains.anti_windup must be a bool, got 'true'"):
        make_controller("tsmc", NOM, DT, {"anti_windup": "true"})


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tsmc_reaching_free_starts_on_the_surface_by_hand(seed: int) -> None:
    """Utkin & Shi: I_0 = −(ė_0 + Λe_0)/Λ_I per axis ⇒ σ_0 = 0; then I_1 = I_0 + dt·e_0."""
    lam, lam_i = [45.0, 30.0, 20.0], [506.25, 200.0, 90.0]
    ctl = TSMC(NOM, DT, TSMCGains(Lambda=lam, Lambda_I=lam_i, reaching_free=True))
    rng = np.random.default_rng(seed)
    (m0, r0), (m1, r1) = random_inputs(rng, 2)
    q, qd = list(m0.q), list(m0.qdot)
    qr, qdr, qddr = list(r0.q), list(r0.qdot), list(r0.qddot)
    e, edot = hand_e_edot(q=q, qd=qd, qr=qr, qdr=qdr)
    i0 = [-(edot[i] + lam[i] * e[i]) / lam_i[i] for i in range(3)]
    d = ctl.compute(0.0, m0, r0).diagnostics
    np.testing.assert_allclose(d["e_int"], i0, rtol=1e-12)
    np.testing.assert_allclose(d["s"], [0.0, 0.0, 0.0], atol=1e-12)
    # T = D̂a + Ĉq̇ + Kσ + k_sw sgn(σ) with σ ≈ 0: sgn of the round-off residual is 0 or ±1
    a = [qddr[i] + lam[i] * edot[i] + lam_i[i] * e[i] for i in range(3)]
    Da, Cq = matvec(hand_D(q), a), matvec(hand_C(q, qd), qd)
    sw = [(d["T"][i] - Da[i] - Cq[i] - 100.0 * d["s"][i]) / 0.7 for i in range(3)]
    np.testing.assert_allclose(np.abs(sw) * (1 - np.abs(sw)), 0.0, atol=1e-9)  # sw ∈ {−1,0,1}
    # the next step integrates from I_0 (forward Euler, no re-initialisation)
    i1 = [i0[i] + DT * e[i] for i in range(3)]
    np.testing.assert_allclose(ctl.e_int, i1, rtol=1e-12)
    e1, edot1 = hand_e_edot(q=list(m1.q), qd=list(m1.qdot), qr=list(r1.q), qdr=list(r1.qdot))
    sigma1 = [edot1[i] + lam[i] * e1[i] + lam_i[i] * i1[i] for i in range(3)]
    np.testing.assert_allclose(ctl.compute(DT, m1, r1).diagnostics["s"], sigma1, rtol=1e-9)
    # reset re-arms the initialisation
    ctl.reset()
    np.testing.assert_array_equal(ctl.e_int, np.zeros(3))
    np.testing.assert_allclose(ctl.compute(0.0, m0, r0).diagnostics["e_int"], i0, rtol=1e-12)


def test_tsmc_default_has_a_reaching_phase() -> None:
    d = TSMC(NOM, DT).compute(0.0, meas(), ref()).diagnostics
    e, edot = hand_e_edot()
    np.testing.assert_array_equal(d["e_int"], np.zeros(3))
    np.testing.assert_allclose(d["s"], [edot[i] + 45.0 * e[i] for i in range(3)], rtol=1e-12)


def test_tsmc_anti_windup_freezes_the_integral_on_saturated_steps() -> None:
    """Conditional integration: I_{k+1} = I_k if a wheel saturated at step k, else I_k + e_k dt."""
    ctl = TSMC(NOM, DT, TSMCGains(anti_windup=True))
    free = TSMC(NOM, DT)  # default: integrates every step
    zero = [0.0, 0.0, 0.0]
    small = [Q[0] + 1e-3, Q[1] - 2e-3, Q[2] + 1e-3]  # e ≈ mm: request well inside ±Vs
    large = [Q[0] + 0.5, Q[1] - 0.5, Q[2]]  # e = 0.5 m: request far beyond ±Vs
    integ = [0.0, 0.0, 0.0]
    for step, (qr, expect_sat) in enumerate([(small, False), (large, True), (small, False)]):
        m, r = meas(qd=zero, ws=[0.0] * 4), ref(q=qr, qd=zero, qdd=zero)
        e, _ = hand_e_edot(q=Q, qd=zero, qr=qr, qdr=zero)
        d = ctl.compute(step * DT, m, r).diagnostics
        free_before = free.e_int
        free.compute(step * DT, m, r)
        np.testing.assert_allclose(d["e_int"], integ, rtol=1e-12, atol=1e-18)
        assert bool(np.any(d["saturated"])) is expect_sat
        assert bool(np.any(np.abs(d["voltage_request"]) > P.Vs)) is expect_sat
        if expect_sat:
            np.testing.assert_array_equal(ctl.e_int, d["e_int"])  # unchanged
        else:
            integ = [integ[i] + DT * e[i] for i in range(3)]
            np.testing.assert_allclose(ctl.e_int, integ, rtol=1e-12)
        # the default law advances by e·dt whatever the saturation
        np.testing.assert_allclose(free.e_int, free_before + DT * np.array(e), rtol=1e-12)


# --- RBF-SMC --------------------------------------------------------------------------------


def test_rbf_smc_law_and_weight_step_by_hand() -> None:
    ctl = RBFSMC(NOM, DT)
    np.testing.assert_array_equal(ctl.w_hat, np.zeros((3, 7)))
    e, edot = hand_e_edot()
    h = hand_h(e, edot)
    s = [edot[i] + 45.0 * e[i] for i in range(3)]
    T0 = [0.0 + 100.0 * s[i] + 0.7 * sgn(s[i]) for i in range(3)]  # ŵ_0 = 0
    np.testing.assert_allclose(ctl.compute(0.0, meas(), ref()).diagnostics["T"], T0, rtol=1e-12)
    # ŵ̇_i = Γ s_i h_i, Euler: ŵ_1 = dt·300·s_i·h_i
    w1 = [[DT * 300.0 * s[i] * h[i][j] for j in range(7)] for i in range(3)]
    np.testing.assert_allclose(ctl.w_hat, w1, rtol=1e-12)
    q2 = [0.11, -0.19, 0.29]
    e2, edot2 = hand_e_edot(q=q2)
    h2 = hand_h(e2, edot2)
    s2 = [edot2[i] + 45.0 * e2[i] for i in range(3)]
    T1 = [
        sum(w1[i][j] * h2[i][j] for j in range(7)) + 100.0 * s2[i] + 0.7 * sgn(s2[i])
        for i in range(3)
    ]
    np.testing.assert_allclose(ctl.compute(DT, meas(q=q2), ref()).diagnostics["T"], T1, rtol=1e-12)


# --- CTC ------------------------------------------------------------------------------------


def test_ctc_law_by_hand() -> None:
    ctl = CTC(NOM, DT, CTCGains(Kp=(25.0, 36.0, 49.0), Kd=(10.0, 12.0, 14.0)))
    e, edot = hand_e_edot()
    Kp, Kd = [25.0, 36.0, 49.0], [10.0, 12.0, 14.0]
    a = [QDDREF[i] + Kd[i] * edot[i] + Kp[i] * e[i] for i in range(3)]
    # T = D̂(q) a + Ĉ(q, q̇) q̇ at the measured q, q̇ (not at q_d, q̇_d)
    Da, Cq = matvec(hand_D(Q), a), matvec(hand_C(Q, QD), QD)
    d = ctl.compute(0.0, meas(), ref()).diagnostics
    np.testing.assert_allclose(d["T"], [Da[i] + Cq[i] for i in range(3)], rtol=1e-12)
    np.testing.assert_allclose(d["s"], [edot[i] + Kp[i] / Kd[i] * e[i] for i in range(3)])
    assert CTCGains().Kp == (100.0,) * 3 and CTCGains().Kd == (20.0,) * 3  # ζ = 1, ω_n = 10


# --- common behaviour -----------------------------------------------------------------------


def test_voltage_is_the_allocation_of_t() -> None:
    out = SPAC(NOM, DT).compute(0.0, meas(), ref())
    d = out.diagnostics
    B = NOM.B(np.array(Q))
    np.testing.assert_allclose(B @ d["tau"], d["T"], atol=1e-9)
    v = (0.611 / (0.0259 * 22)) * d["tau"] + 0.0259 * 22 * np.array(WS)
    np.testing.assert_allclose(d["voltage_request"], v, rtol=1e-12)
    np.testing.assert_allclose(out.voltage, np.clip(v, -24, 24))
    np.testing.assert_array_equal(d["saturated"], np.abs(v) > 24)


NOMINALS = {
    "fake": NOM,
    "derived": make_nominal("derived", P),
    "derived_bemf": make_nominal("derived", P, back_emf=True),
    "paper": make_nominal("paper", P),
}


@pytest.mark.parametrize("name", available())
@pytest.mark.parametrize("nominal", sorted(NOMINALS))
def test_every_controller_has_the_common_diagnostics(name: str, nominal: str) -> None:
    ctl = make_controller(name, NOMINALS[nominal], DT)
    out = ctl.compute(0.0, meas(), ref())
    d = out.diagnostics
    for key in COMMON_DIAGNOSTICS:
        assert key in d, key
    for key in ("e", "edot", "s", "T"):
        assert np.shape(d[key]) == (3,)
    for key in ("tau", "voltage_request", "saturated"):
        assert np.shape(d[key]) == (4,)
    assert d["saturated"].dtype == bool
    assert out.voltage.shape == (4,) and np.all(np.abs(out.voltage) <= P.Vs)
    if name == "spac":
        assert isinstance(d["phi_hat"], float) and np.shape(d["h_norm2"]) == (3,)


@pytest.mark.parametrize("name", available())
def test_reset_restores_the_initial_state(name: str) -> None:
    ctl = make_controller(name, NOM, DT)
    fresh = make_controller(name, NOM, DT)
    rng = np.random.default_rng(5)
    for k, (m, r) in enumerate(random_inputs(rng, 50)):
        ctl.compute(k * DT, m, r)
    if name == "spac":
        assert ctl.phi_hat > 0
    if name == "rbf_smc":
        assert np.any(ctl.w_hat != 0)
    ctl.reset()
    if name == "spac":
        assert ctl.phi_hat == 0.0
    if name == "rbf_smc":
        np.testing.assert_array_equal(ctl.w_hat, np.zeros((3, 7)))
    if name == "tsmc":
        np.testing.assert_array_equal(ctl.e_int, np.zeros(3))
    a = ctl.compute(0.0, meas(), ref())
    b = fresh.compute(0.0, meas(), ref())
    for key in ("T", "s"):
        np.testing.assert_array_equal(a.diagnostics[key], b.diagnostics[key])
    np.testing.assert_array_equal(a.voltage, b.voltage)


def test_spac_reset_restores_phi0() -> None:
    ctl = SPAC(NOM, DT, SPACGains(phi0=3.0))
    ctl.compute(0.0, meas(), ref())
    assert ctl.phi_hat > 3.0
    ctl.reset()
    assert ctl.phi_hat == 3.0


# --- gains and registry errors --------------------------------------------------------------


@pytest.mark.parametrize(
    ("cls", "kwargs", "message"),
    [
        (SPACGains, {"gamma": 0.0}, "SPACGains.gamma must be a finite number > 0, got 0.0"),
        (SPACGains, {"gamma": math.inf}, "SPACGains.gamma must be a finite number > 0, got inf"),
        (SPACGains, {"eps_N": -0.1}, "SPACGains.eps_N must be a finite number ≥ 0, got -0.1"),
        (SPACGains, {"b_d": "x"}, "SPACGains.b_d must be a finite number ≥ 0, got 'x'"),
        (SPACGains, {"leakage": -1.0}, "SPACGains.leakage must be a finite number ≥ 0, got -1.0"),
        (SPACGains, {"feedforward": 1}, "SPACGains.feedforward must be a bool, got 1"),
        (
            SPACGains,
            {"K": (100.0, 0.0, 100.0)},
            "SPACGains.K must be a scalar or 3 finite numbers > 0, got (100.0, 0.0, 100.0)",
        ),
        (
            SPACGains,
            {"Lambda": (1.0, 2.0)},
            "SPACGains.Lambda must be a scalar or 3 finite numbers > 0, got (1.0, 2.0)",
        ),
        (TSMCGains, {"k_sw": -1.0}, "TSMCGains.k_sw must be a finite number ≥ 0, got -1.0"),
        (
            TSMCGains,
            {"Lambda_I": -5.0},
            "TSMCGains.Lambda_I must be a scalar or 3 finite numbers > 0, got -5.0",
        ),
        (RBFSMCGains, {"Gamma": -2.0}, "RBFSMCGains.Gamma must be a finite number > 0, got -2.0"),
        (
            CTCGains,
            {"Kd": math.nan},
            "CTCGains.Kd must be a scalar or 3 finite numbers > 0, got nan",
        ),
    ],
)
def test_bad_gains_raise_clear_errors(cls, kwargs, message: str) -> None:
    with pytest.raises(ValueError, match="^" + __import__("re").escape(message) + "$"):
        cls(**kwargs)


def test_gains_accept_scalar_or_sequence_and_store_tuples() -> None:
    g = SPACGains(K=7, Lambda=[1, 2, 3])
    assert g.K == (7.0, 7.0, 7.0) and g.Lambda == (1.0, 2.0, 3.0)
    assert SPACGains() == SPACGains(K=100, Lambda=45, gamma=300, eps_N=0.5, b_d=0.2)


def test_make_controller_registry_and_errors() -> None:
    assert available() == ("ctc", "lqr", "mpc", "pid_ff", "rbf_smc", "spac", "tsmc")
    for name in available():  # one registry: each class names itself and its gains class
        cls = controller_class(name)
        assert cls.name == name and type(make_gains(name)) is cls.gains_type
    ctl = make_controller("spac", NOM, DT, {"gamma": 10.0})
    assert isinstance(ctl, SPAC) and ctl.gains.gamma == 10.0
    with pytest.raises(
        ValueError, match=r"unknown controller 'pid'; allowed: ctc, lqr, mpc, pid_ff, rbf_smc"
    ):
        make_controller("pid", NOM, DT)
    with pytest.raises(ValueError, match=r"unknown gain 'gama' for SPACGains; allowed: K, Lambda"):
        make_controller("spac", NOM, DT, {"gama": 1.0})
    with pytest.raises(ValueError, match=r"SPACGains.gamma must be a finite number > 0, got -1"):
        make_controller("spac", NOM, DT, {"gamma": -1})
    with pytest.raises(ValueError, match=r"SPAC: dt must be a finite number > 0, got 0.0"):
        make_controller("spac", NOM, 0.0)


def test_measurement_and_reference_validate_shapes() -> None:
    with pytest.raises(ValueError, match=r"Measurement.wheel_speed must have shape \(4,\)"):
        Measurement(q=np.zeros(3), qdot=np.zeros(3), wheel_speed=np.zeros(3))
    with pytest.raises(ValueError, match=r"Reference.qddot must have shape \(3,\)"):
        Reference(q=np.zeros(3), qdot=np.zeros(3), qddot=np.zeros(2))


def test_register_adds_a_controller_that_experiments_can_name(monkeypatch) -> None:
    monkeypatch.setattr(registry, "_CLASSES", dict(registry._CLASSES))  # undone after the test

    class SlowCTC(CTC):
        name = "slow_ctc"

    register("slow_ctc", SlowCTC)
    register("slow_ctc", SlowCTC)  # the same class again: a no-op
    assert "slow_ctc" in available()
    ctl = make_controller("slow_ctc", NOM, DT, {"Kp": 4.0})
    assert type(ctl) is SlowCTC and ctl.gains == CTCGains(Kp=4.0)
    doc = {"controllers": [{"type": "slow_ctc", "gains": {"Kd": 3.0}}]}
    cfg = config.parse({**doc, "timing": {"duration": 1.0}, "metrics": {"settle_time": 0.5}})
    assert cfg.controllers[0] == config.ControllerConfig("slow_ctc", "slow_ctc", {"Kd": 3.0})


@pytest.mark.parametrize(
    ("name", "cls", "message"),
    [
        ("spac", CTC, "controller name 'spac' is taken by omni_mj.controllers.spac.SPAC"),
        ("pid", dict, "controller 'pid' must be a Controller subclass, got <class 'dict'>"),
        ("../pid", CTC, "controller name must be 1–64 letters, digits"),
    ],
)
def test_register_refuses_what_it_cannot_build(monkeypatch, name, cls, message) -> None:
    monkeypatch.setattr(registry, "_CLASSES", dict(registry._CLASSES))
    with pytest.raises(ConfigError, match="^" + __import__("re").escape(message)):
        register(name, cls)
    assert name not in available() or controller_class(name) is not cls


def test_register_needs_a_gains_dataclass(monkeypatch) -> None:
    monkeypatch.setattr(registry, "_CLASSES", dict(registry._CLASSES))

    class NoGains(CTC):
        gains_type = object

    with pytest.raises(ConfigError, match=r"NoGains.gains_type must be a dataclass of its gains"):
        register("no_gains", NoGains)
