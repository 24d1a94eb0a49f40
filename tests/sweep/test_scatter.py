"""Sweep [scatter]: start-pose and parameter scatter drawn from the seed, deterministic, paired."""

from __future__ import annotations

import numpy as np
import pytest

from omni_mj import resources
from omni_mj.errors import ConfigError
from omni_mj.sweep.scatter import SCATTER_STREAM, Scatter
from omni_mj.sweep.spec import TABLE_METRICS, TABLE_UNITS, parse_sweep


def _sweep(scatter, values=(1.0, 1.5), seeds=3):
    data = {
        "base": "../paper_b_uncertain.toml",
        "seeds": seeds,
        "duration": 1.0,
        "override": {"metrics": {"settle_time": 0.5}},
        "axes": [{"field": "uncertainty", "values": list(values)}],
    }
    if scatter is not None:
        data["scatter"] = scatter
    return parse_sweep(data, "test.toml", resources.experiments_dir() / "sweeps")


def test_scatter_is_drawn_from_the_seed_alone():
    sweep = _sweep({"pose": [0.1, 0.1, 0.1], "params": 0.05})
    by = {(c.axes["uncertainty"], c.seed): c.document for c in sweep.cells}
    for seed in range(3):
        u = np.random.default_rng([SCATTER_STREAM, seed]).uniform(-1, 1, 7)
        for k in (1.0, 1.5):
            doc = by[(k, seed)]
            assert doc["initial"]["q"] == pytest.approx(0.5 + 0.1 * u[:3], rel=1e-12)
            assert doc["plant"]["base_mass_scale"] == pytest.approx(k * (1 + 0.05 * u[3]))
            assert doc["plant"]["axle_friction_scale"] == pytest.approx(k * (1 + 0.05 * u[6]))
    # the same seed is the same scatter in every condition; another seed another one
    assert by[(1.0, 0)]["initial"] == by[(1.5, 0)]["initial"]
    assert by[(1.0, 0)]["initial"] != by[(1.0, 1)]["initial"]
    again = _sweep({"pose": [0.1, 0.1, 0.1], "params": 0.05})
    assert [c.document for c in again.cells] == [c.document for c in sweep.cells]


def test_the_preset_scales_are_scattered_when_the_document_sets_none():
    doc = {"plant": {"variant": "1.5F"}}
    Scatter(params=0.05).apply(doc, 0)
    u = np.random.default_rng([SCATTER_STREAM, 0]).uniform(-1, 1, 7)
    assert doc["plant"]["armature_scale"] == pytest.approx(1.5 * (1 + 0.05 * u[5]))


def test_no_scatter_leaves_the_documents_alone():
    sweep = _sweep(None)
    assert sweep.scatter is None
    assert all(c.document["initial"]["q"] == [0.5, 0.5, 0.5] for c in sweep.cells)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"pose": [0.1, 0.1]}, r"scatter.pose must be"),
        ({"pose": [0.1, -0.1, 0.0]}, r"scatter.pose half-widths must be within"),
        ({"params": 0.7}, r"scatter.params must be ≤ 0.5"),
        ({"params": 0.1, "size": 2}, r"scatter"),
    ],
)
def test_bad_scatter_is_refused(table, message):
    with pytest.raises(ConfigError, match=message):
        _sweep(table)


def test_every_table_metric_has_a_unit():
    assert set(TABLE_UNITS) == set(TABLE_METRICS)
