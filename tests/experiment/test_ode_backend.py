"""``[plant] backend = "ode"`` in experiment files: validation of the plant table, and runs through
the unchanged runner (the paper's world: no slip, four wheels down, no tilt)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_mj import resources
from omni_mj.errors import ConfigError
from omni_mj.experiment import config, runner
from omni_mj.experiment.tables import read_toml
from omni_mj.sim import plant as plant_mod


def _doc(plant: dict, duration: float = 0.4) -> dict:
    doc = read_toml(resources.experiments_dir() / "paper_a_exact.toml", "experiment file")
    doc["plant"] = plant
    doc["timing"]["duration"] = duration
    doc["metrics"]["settle_time"] = duration / 2
    doc["controllers"] = doc["controllers"][:2]  # spac, tsmc
    return doc


@pytest.mark.parametrize(
    ("plant", "message"),
    [
        ({"backend": "bullet"}, r"plant.backend must be one of \['mujoco', 'ode'\], got 'bullet'"),
        ({"backend": "ode", "floor_friction": 1.0}, "plant.floor_friction is only used with"),
        ({"backend": "ode", "inductance": 0.0}, "plant.inductance is only used with"),
        ({"ode_model": "paper"}, "plant.ode_model is only used with plant.backend = 'ode'"),
        ({"ode_params": "table1"}, "plant.ode_params is only used with plant.backend = 'ode'"),
        ({"backend": "ode", "ode_model": "x"}, r"plant.ode_model must be one of \['derived'"),
        ({"backend": "ode", "ode_params": "mjcf"}, r"plant.ode_params must be one of \['plant'"),
        ({"supply_voltage": "unlimited"}, "only allowed with plant.backend = 'ode'"),
        ({"supply_voltage": math.inf}, "only allowed with plant.backend = 'ode'"),
        ({"backend": "ode", "supply_voltage": "lots"}, "or 'unlimited' .ode backend only"),
        ({"backend": "ode", "supply_voltage": -math.inf}, "plant.supply_voltage must be a finite"),
    ],
)
def test_bad_plant_tables_are_refused_naming_the_field(plant, message):
    with pytest.raises(ConfigError, match=message):
        config.parse(_doc(plant))


def test_a_key_of_the_other_backend_is_refused_with_the_keys_of_this_one():
    with pytest.raises(ConfigError) as exc:
        config.parse(_doc({"backend": "ode", "inductance": 1e-3}))
    assert str(exc.value) == (
        "plant.inductance is only used with plant.backend = 'mujoco', not 'ode'; remove it (the "
        "keys of backend 'ode': ['armature_scale', 'axle_friction_scale', 'backend', "
        "'base_mass_scale', 'ode_model', 'ode_params', 'payload_mass', 'payload_offset', "
        "'supply_voltage', 'variant', 'wheel_mass_scale'])"
    )


@pytest.mark.parametrize(
    ("plant", "cls"),
    [({}, plant_mod.MujocoVariant), ({"backend": "ode"}, plant_mod.OdeVariant)],
)
def test_the_plant_table_parses_to_its_backends_variant(plant, cls):
    variant = config.parse(_doc(plant)).plant
    assert type(variant) is cls and variant.backend == (plant.get("backend") or "mujoco")


@pytest.mark.parametrize("value", ["unlimited", math.inf])
def test_an_unlimited_supply_is_infinite_for_the_ode_backend(value):
    cfg = config.parse(_doc({"backend": "ode", "supply_voltage": value}))
    assert cfg.plant.unlimited_supply and cfg.plant.supply_voltage == math.inf


def test_table1_parameters_are_refused_for_their_stiffness_at_prepare():
    cfg = config.parse(_doc({"backend": "ode", "ode_params": "table1"}))
    with pytest.raises(ConfigError, match=r"too long for the ode plant .*fastest time constant"):
        runner.prepare(cfg)


def test_an_ode_run_goes_through_the_runner_without_slip_with_the_limits_it_has():
    cfg = config.parse(_doc({"backend": "ode", "variant": "1.5F"}))
    prepared = runner.prepare(cfg)
    assert prepared.plant_params.m == pytest.approx(1.5 * 23.0, rel=1e-3)  # ×1.5 carried over
    assert prepared.feasibility.traction_limit == math.inf  # no floor to slip on
    run = runner.run_controller(prepared, cfg.controllers[0])
    assert run.status == "completed" and run.n_steps == 400
    # Rim speed = ground speed by construction, up to the MJCF's 6-digit wheel positions
    # (≈ 1e-6 relative to the ≈ 0.5 m/s rim speeds).
    assert np.abs(run.slip).max() < 1e-5
    assert np.abs(run.voltage).max() <= 24.0  # the 24 V battery clips


def test_with_an_unlimited_supply_neither_plant_nor_controller_clips():
    cfg = config.parse(_doc({"backend": "ode", "supply_voltage": "unlimited"}))
    prepared = runner.prepare(cfg)
    assert prepared.nominal.params.Vs == math.inf and prepared.plant_params.Vs == math.inf
    run = runner.run_controller(prepared, cfg.controllers[1])  # tsmc: asks for > 24 V at start
    assert np.abs(run.voltage).max() > 24.0
    assert not run.diagnostics["saturated"].any()
    assert np.isinf(run.supply_voltage).all()
