"""Physics of the MJCF robot. Tolerances come from the physics:

* kinematics: with rollers, the effective rolling radius varies by the roller-envelope ripple
  (< 0.05 mm of 100 mm by geometry, README) and soft contacts creep; 2 % of speed is the bound
  the model promises, far above both.
* motor: MuJoCo's dcmotor is eq. (5) exactly, so stall torque and no-load speed are compared at
  1 %, the residual being only the time to settle.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from omni_mj.robot import constants as c
from omni_mj.sim import plant
from omni_mj.sim.physics import OmniPhysics


def g_matrix(theta: float) -> np.ndarray:
    """Eq. (2), written out here independently of the package's kinematics."""
    a = c.WHEEL_ANGLES + theta
    return np.stack([-np.sin(a), np.cos(a), np.full(4, c.WHEEL_DISTANCE)], axis=1)


def feedforward_voltage(qdot: np.ndarray, theta: float) -> np.ndarray:
    """Steady-state voltage for a body velocity: τ = Fv φ̇ (no acceleration), V from eq. (5)."""
    phid = g_matrix(theta) @ qdot / c.WHEEL_RADIUS
    return c.MOTOR_RA / (c.MOTOR_KT * c.GEAR_RATIO) * c.TABLE1_FV * phid + (
        c.MOTOR_KB * c.GEAR_RATIO * phid
    )


def has_warnings(physics: OmniPhysics) -> bool:
    return bool(np.any(physics.data.warning.number > 0))


def test_scene_loads_and_random_voltages_raise_no_warning(physics, rng):
    assert physics.model.nu == 4
    assert [physics.model.actuator(i).name for i in range(4)] == list(plant.WHEEL_NAMES)
    steps_per_hold = 50  # piecewise-constant voltages, 50 ms each
    with physics.suppress_physics_errors():  # count warnings instead of raising
        for _ in range(2000 // steps_per_hold):
            physics.data.ctrl[:] = rng.uniform(-c.SUPPLY_VOLTAGE, c.SUPPLY_VOLTAGE, 4)
            for _ in range(steps_per_hold):
                physics.step()
    assert not has_warnings(physics)
    assert np.all(np.isfinite(physics.data.qpos))


def test_rest_drift(physics):
    q0 = physics.pose()
    physics.data.ctrl[:] = 0.0
    for _ in range(5000):
        physics.step()
    q1 = physics.pose()
    assert np.linalg.norm(q1[:2] - q0[:2]) < 1e-3
    assert abs(np.rad2deg(q1[2] - q0[2])) < 0.1


DIRECTIONS = [(np.cos(a), np.sin(a), 0.0) for a in np.deg2rad(np.arange(0, 360, 45))]
RIM_SPEED = 0.4  # m/s: the same rim-speed scale for translations and the pure rotation
ROW_OFFSET = 0.012  # m: axial offset of each roller row from the wheel mid-plane (omni4.xml)


@pytest.mark.parametrize(
    "direction", [*DIRECTIONS, (0.0, 0.0, 1.0)], ids=lambda d: str(np.round(d, 2))
)
def test_commanded_direction_and_wheel_kinematics(physics, direction):
    """Direction within 2°, and q̇ = g⁺(θ) r φ̇ within 2 % of the speed.

    Speeds are compared in rim-speed units (θ̇ scaled by l). Averages over 1 s (≥ 4 roller
    periods) are compared at 2 %. Instantaneously, translations hold 2 % as well; a pure rotation
    cannot: the contact alternates between the two roller rows, ±12 mm along the axle, so the
    lever arm about the centre alternates between l ∓ 12 mm and the rim speed needed for a
    given θ̇ by ±12/225 = ±5.3 %. That physical bound (plus 20 %) is asserted instead.
    """
    is_rotation = direction[2] != 0.0
    scale = np.array([1.0, 1.0, c.WHEEL_DISTANCE])
    qdot_cmd = RIM_SPEED * np.asarray(direction) / scale
    physics.data.ctrl[:] = feedforward_voltage(qdot_cmd, 0.0)
    for _ in range(1500):  # transient: the mechanical time constant is ~0.1 s
        physics.step()
    measured, kinematic = [], []
    for _ in range(1000):
        physics.step()
        theta = physics.pose()[2]
        measured.append(physics.velocity() * scale)
        wheels = c.WHEEL_RADIUS * physics.wheel_speeds()
        kinematic.append(np.linalg.pinv(g_matrix(theta)) @ wheels * scale)
    measured, kinematic = np.asarray(measured), np.asarray(kinematic)
    speed = np.linalg.norm(measured.mean(axis=0))
    assert speed == pytest.approx(RIM_SPEED, rel=0.1)
    mean_error = np.linalg.norm(measured.mean(axis=0) - kinematic.mean(axis=0))
    assert mean_error < 0.02 * speed
    instant_error = np.linalg.norm(measured - kinematic, axis=1).max()
    if is_rotation:
        assert instant_error < 1.2 * ROW_OFFSET / c.WHEEL_DISTANCE * speed
        assert np.all(measured[:, 2] > 0)
        assert np.linalg.norm(measured[:, :2], axis=1).max() < 0.02 * speed
    else:
        assert instant_error < 0.02 * speed
        heading = np.arctan2(measured[:, 1], measured[:, 0])
        target = np.arctan2(direction[1], direction[0])
        assert np.abs(np.rad2deg(np.angle(np.exp(1j * (heading - target))))).max() < 2.0
        assert np.abs(measured[:, 2]).max() < 0.02 * speed


def fixed_base_model() -> mujoco.MjModel:
    """The robot welded 0.5 m above the floor (free joint deleted): wheels spin in the air."""
    spec = plant.build_spec()
    spec.delete(spec.joint("base_joint"))
    spec.body("base").pos = [0, 0, 0.5]
    return spec.compile()


def test_single_wheel_stall_torque_and_no_load_speed():
    physics = OmniPhysics.from_mj_model(fixed_base_model())
    physics.data.ctrl[:] = [c.SUPPLY_VOLTAGE, 0, 0, 0]
    physics.forward()
    stall = c.MOTOR_KT * c.GEAR_RATIO * c.SUPPLY_VOLTAGE / c.MOTOR_RA  # eq. (5) at φ̇ = 0
    assert physics.motor_torques()[0] == pytest.approx(stall, rel=0.01)
    assert stall == pytest.approx(22.38, abs=0.01)
    for _ in range(5000):  # time constant Jw/(Fv + Kt Kb n²/Ra) ≈ 5 ms
        physics.step()
    # No load: τ(φ̇) = Fv φ̇  ⇒  φ̇ = (Kt n Vs / Ra) / (Fv + Kt Kb n² / Ra) ≈ 9.36 rad/s.
    no_load = stall / (c.TABLE1_FV + c.MOTOR_KT * c.MOTOR_KB * c.GEAR_RATIO**2 / c.MOTOR_RA)
    assert physics.wheel_speeds()[0] == pytest.approx(no_load, rel=0.01)
    assert physics.wheel_speeds()[1:] == pytest.approx(0.0, abs=1e-9)


def test_steady_translation_ripple(physics):
    qdot_cmd = np.array([0.5, 0.0, 0.0])
    physics.data.ctrl[:] = feedforward_voltage(qdot_cmd, 0.0)
    for _ in range(2000):
        physics.step()
    heights, speeds = [], []
    for _ in range(3000):
        physics.step()
        heights.append(physics.height())
        speeds.append(np.linalg.norm(physics.velocity()[:2]))
    speeds = np.asarray(speeds)
    assert np.ptp(heights) < 1e-3
    assert speeds.std() / speeds.mean() < 0.02
    assert speeds.mean() == pytest.approx(0.5, rel=0.05)


def test_center_of_mass_on_wheel_geometry_centre(physics):
    com = physics.robot_com()
    base = physics.data.xpos[physics.model.body("base").id]
    assert np.linalg.norm(com[:2] - base[:2]) < 1e-3
    assert mujoco.mj_getTotalmass(physics.model.ptr) == pytest.approx(c.TABLE1_MASS, abs=1e-9)


def test_wheel_placement_matches_eq2(nominal_model):
    for k, name in enumerate(plant.WHEEL_NAMES):
        pos = nominal_model.body(name).pos
        assert np.hypot(pos[0], pos[1]) == pytest.approx(c.WHEEL_DISTANCE, abs=1e-6)
        assert np.arctan2(pos[1], pos[0]) % (2 * np.pi) == pytest.approx(
            c.WHEEL_ANGLES[k], abs=1e-6
        )


def test_1p5f_variant_scales_exactly(nominal_model):
    heavy = plant.load_model("1.5F")
    np.testing.assert_allclose(heavy.body_mass, 1.5 * nominal_model.body_mass, rtol=1e-12)
    np.testing.assert_allclose(heavy.body_inertia, 1.5 * nominal_model.body_inertia, rtol=1e-12)
    np.testing.assert_allclose(heavy.dof_damping, 1.5 * nominal_model.dof_damping, rtol=1e-12)
    np.testing.assert_allclose(heavy.dof_armature, 1.5 * nominal_model.dof_armature, rtol=1e-12)
    np.testing.assert_allclose(heavy.body_ipos, nominal_model.body_ipos, atol=1e-15)


def test_other_variants_apply():
    m = plant.load_model(
        plant.variant(payload_mass=5.0, floor_friction=0.5, supply_voltage=12.0, inductance=1e-3)
    )
    assert mujoco.mj_getTotalmass(m) == pytest.approx(28.0)
    assert m.geom_friction[m.geom("floor").id, 0] == 0.5
    assert np.all(m.actuator_ctrlrange == [-12.0, 12.0])
    assert m.na == 4  # one current state per motor: eq. (4) with La


def test_inductance_current_step_response():
    """Eq. (4) with La on a blocked wheel: a 24 V step gives i(t) = (V/Ra)(1 − e^{−t/τ}), τ = La/Ra.

    Wheel 1 is held still by an enormous armature (1e6 kg m²): by t = τ its speed is at most
    stall torque·τ/armature ≈ 4e-8 rad/s, so the back-EMF Kb n φ̇ ≈ 2e-8 V (1e-9 of V) is
    negligible and the circuit is a pure RL step. The timestep is τ/32 (≈ 0.05 ms) so that t = τ
    falls on a step. Tolerance: a first-order integration of di/dt = (V − Ra i)/La is off at
    t = τ by (h/2τ)·e⁻¹·V/Ra to leading order (0.6 % of V/Ra here); an exact integrator does better,
    and a τ wrong by 2 % would already move i(τ) by 0.7 % of V/Ra.
    """
    inductance = 1e-3
    tau = inductance / c.MOTOR_RA  # ≈ 1.64 ms
    spec = plant.build_spec(plant.variant(inductance=inductance))
    spec.delete(spec.joint("base_joint"))
    spec.body("base").pos = [0, 0, 0.5]
    spec.joint("wheel1_joint").armature = 1e6
    steps = 32
    spec.option.timestep = tau / steps
    physics = OmniPhysics.from_mj_model(spec.compile())
    physics.data.ctrl[:] = [c.SUPPLY_VOLTAGE, 0, 0, 0]
    for _ in range(steps):
        physics.step()
    assert physics.data.time == pytest.approx(tau, rel=1e-12)
    back_emf = c.MOTOR_KB * c.GEAR_RATIO * abs(physics.wheel_speeds()[0])
    assert back_emf < 1e-6 * c.SUPPLY_VOLTAGE  # the wheel is blocked
    final = c.SUPPLY_VOLTAGE / c.MOTOR_RA
    tolerance = 0.5 / steps * np.exp(-1.0) * final
    assert physics.currents()[0] == pytest.approx(final * (1 - np.exp(-1.0)), abs=tolerance)
    assert physics.currents()[1:] == pytest.approx(0.0, abs=1e-9)  # 0 V, wheels at rest


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"mass_scale": 2.0}, r"unknown plant field 'mass_scale'; allowed: \["),
        ({"base_mass_scale": 0.0}, r"plant.base_mass_scale must be a finite number > 0, got 0.0"),
        ({"wheel_mass_scale": -1}, r"plant.wheel_mass_scale must be a finite number > 0, got -1"),
        ({"floor_friction": float("nan")}, r"plant.floor_friction must be a finite number > 0"),
        ({"supply_voltage": float("inf")}, r"supply_voltage = 'unlimited' .*only allowed with"),
        ({"supply_voltage": float("nan")}, r"plant.supply_voltage must be a finite number > 0"),
        ({"payload_mass": -2.0}, r"plant.payload_mass must be a finite number ≥ 0, got -2.0"),
        ({"payload_offset": (0, 0)}, r"plant.payload_offset must be a list of 3 finite numbers"),
        ({"payload_offset": (0, 2, 0)}, r"plant.payload_offset must be within ±1 m .*got \[0.0, 2"),
        ({"floor_friction": 1e308}, r"plant.floor_friction must be ≤ 10 \(rubber on concrete"),
        ({"armature_scale": "big"}, r"plant.armature_scale must be a finite number > 0, got 'big'"),
    ],
)
def test_bad_variant_arguments(kwargs, message):
    with pytest.raises(plant.ConfigError, match=message):
        plant.variant(**kwargs)


def test_unknown_preset():
    with pytest.raises(
        plant.ConfigError, match=r"plant.variant must be one of \['1.5F', 'nominal'\]"
    ):
        plant.variant("2F")
