"""TSMC's switching gain against the uncertainty of F → 1.5F (omni_mj.paper.report.switching_bound).

The bound is checked against the closed form of the module docstring: on the paper's circle with
θ_d = 0, D and C are constant matrices, q̇_d and q̈_d are in quadrature, and each axis' maximum
is the length of a phasor sum.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj import resources
from omni_mj.experiment import config
from omni_mj.experiment.runner import prepare
from omni_mj.paper.report.settings import TSMC_KSW, VARIANTS
from omni_mj.paper.report.switching_bound import PRINTED_K_SW, switching_gain, uncertainty_bound
from omni_mj.robot.dynamics import make_nominal
from omni_mj.robot.params import Params

# the nominal MJCF robot's dynamic parameters, rounded (Params read from the compiled model)
NOMINAL = Params.table1().replace(m=23.0, J=0.49, Jw=0.0114, Fv=1.86)
W, R = 0.5, 1.0  # the paper's circle: rate [rad/s], radius [m]
DT = 1e-3


def circle(duration: float = 4 * math.pi / W, dt: float = DT) -> tuple[np.ndarray, ...]:
    """q_d = [R cos ωt, R sin ωt, 0] and its derivatives over one period and more, (N, 3)."""
    t = np.arange(0.0, duration, dt)
    c, s, z = np.cos(W * t), np.sin(W * t), np.zeros_like(t)
    q = np.stack([R * c, R * s, z], axis=1)
    qd = np.stack([-R * W * s, R * W * c, z], axis=1)
    qdd = np.stack([-R * W * W * c, -R * W * W * s, z], axis=1)
    return q, qd, qdd


def hand_bound(p: Params, scale: float = 0.5) -> tuple[float, float, float]:
    """The closed form (module docstring), Δ = scale · (D̂, Ĉ)."""
    r2 = p.r**2
    x = scale * W * R * math.hypot(W * (p.m + 1.5 * p.Jw / r2), 1.5 * p.Fv / r2)
    y = scale * W * R * math.hypot(W * (p.m + 2.5 * p.Jw / r2), 2.5 * p.Fv / r2)
    th = scale * W * R * abs(math.sqrt(2) - math.sqrt(3)) * p.l / r2 * math.hypot(W * p.Jw, p.Fv)
    return x, y, th


def test_the_bound_of_1_5f_on_the_circle_is_the_closed_form() -> None:
    nominal = make_nominal("derived", NOMINAL)
    plant = make_nominal("derived", NOMINAL.scaled(1.5))
    got = uncertainty_bound(plant, nominal, *circle())
    want = hand_bound(NOMINAL)
    # Sampling at dt misses a phasor's peak by at most A (1 − cos(ω dt / 2)) ≈ A (ω dt)² / 8 =
    # 3.1e-8 A; the floating-point sums of a few terms of ~10² add ~1e-13 relative.
    sampling = (W * DT) ** 2 / 8
    for g, w in zip(got, want, strict=True):
        assert w * (1 - sampling) - 1e-12 * w <= g <= w * (1 + 1e-12)
    # the numbers the docstrings quote (x, y, θ), to their printed digits
    assert [round(v, 1) for v in got[:2]] == [69.8, 116.3] and round(got[2], 2) == 3.33


def test_a_scaled_plant_differs_by_half_the_nominal_model() -> None:
    """F is linear in (m, J, Jw, Fv): 1.5F − F = 0.5 F, to the last bits of the two products."""
    nominal = make_nominal("derived", NOMINAL)
    q, qd, qdd = circle(6.0, 0.01)
    half = np.max(np.abs([0.5 * nominal.inverse(*x) for x in zip(q, qd, qdd, strict=True)]), 0)
    got = uncertainty_bound(make_nominal("derived", NOMINAL.scaled(1.5)), nominal, q, qd, qdd)
    # each of the two inverses rounds ≤ 6 products and sums of terms up to 1.5× the result, and
    # the difference of two such numbers (1.5 and 1 of it) triples their relative error: ≤ 64 ε
    np.testing.assert_allclose(got, half, rtol=64 * np.finfo(float).eps)
    assert uncertainty_bound(nominal, nominal, q, qd, qdd) == (0.0, 0.0, 0.0)


def test_switching_gain_is_the_largest_axis_plus_the_printed_gain_rounded_up() -> None:
    assert PRINTED_K_SW == 0.7
    assert switching_gain((69.818, 116.29495, 3.325)) == 117.0  # 116.99495 → 117.0
    assert switching_gain((69.818, 116.30001, 3.325)) == 117.1  # rounded up, never down
    assert switching_gain((0.0, 0.0, 0.0)) == 0.7  # no mismatch: the printed law
    assert switching_gain((1.0, 2.0, 3.0), floor=0.0, decimals=0) == 3.0


def test_bad_reference_arrays_raise_one_clear_error() -> None:
    nominal = make_nominal("derived", NOMINAL)
    q, qd, qdd = circle(1.0)
    with pytest.raises(ValueError, match=r"^q_d, qdot_d, qddot_d must have one shape \(N, 3\)"):
        uncertainty_bound(nominal, nominal, q, qd[:-1], qdd)
    with pytest.raises(ValueError, match=r"N ≥ 1, got \(0, 3\)"):
        uncertainty_bound(nominal, nominal, q[:0], qd[:0], qdd[:0])


def test_tsmc_ksw_is_sized_to_scenario_b() -> None:
    """The committed gain is the bound recomputed from scenario B as it is built: its plant's
    parameters (the compiled 1.5F MJCF) against its controllers' nominal model, along the
    sampled reference."""
    prepared = prepare(config.load(resources.experiments_dir() / "paper_b_uncertain.toml"))
    plant = make_nominal("derived", prepared.plant_params)
    s = prepared.samples
    bound = uncertainty_bound(plant, prepared.nominal, s.q, s.qdot, s.qddot)
    assert switching_gain(bound) == TSMC_KSW
    assert VARIANTS["tsmc_ksw"].gains == {"k_sw": TSMC_KSW}
    assert TSMC_KSW - 0.1 < max(bound) + PRINTED_K_SW <= TSMC_KSW
