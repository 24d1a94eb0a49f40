"""The report's named variants: each one of the paper's controllers with one gain changed."""

from __future__ import annotations

import dataclasses
import re

import pytest

from omni_mj.controllers import make_gains
from omni_mj.paper.report.runs import scenario_config
from omni_mj.paper.report.settings import TSMC_KSW, VARIANTS, Variant


@pytest.mark.parametrize("label", sorted(VARIANTS))
def test_each_variant_changes_exactly_one_gain(label: str) -> None:
    v = VARIANTS[label]
    printed = dataclasses.asdict(make_gains(v.kind))
    changed = dataclasses.asdict(make_gains(v.kind, v.gains))
    assert [k for k in printed if printed[k] != changed[k]] == [v.field]
    assert label.startswith(v.kind + "_") and v.gains == {v.field: v.value}


def test_the_fair_baselines_are_named_variants() -> None:
    """Each a single change (the bundled boundary layer + leakage is two variants)."""
    expect = {
        "spac_bl": ("spac", "boundary_layer", 0.05),
        "spac_leak": ("spac", "leakage", 0.01),
        "spac_ff": ("spac", "feedforward", True),
        "spac_k10": ("spac", "K", 1000.0),  # × 10 of the paper's 100
        "tsmc_aw": ("tsmc", "anti_windup", True),
        "tsmc_rf": ("tsmc", "reaching_free", True),
        "tsmc_ksw": ("tsmc", "k_sw", TSMC_KSW),
    }
    assert {k: (v.kind, v.field, v.value) for k, v in VARIANTS.items()} == expect
    assert make_gains("spac", VARIANTS["spac_k10"].gains).K == (1000.0, 1000.0, 1000.0)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ("tsmc", "k_sw", 0.7),
            "Variant tsmc.k_sw = 0.7 is the default: a variant changes one gain",
        ),
        (
            ("spac", "K", 100.0),  # the default K as a scalar is the default too
            "Variant spac.K = 100.0 is the default: a variant changes one gain",
        ),
        (
            ("tsmc", "k_sw", -1.0),
            "TSMCGains.k_sw must be a finite number ≥ 0, got -1.0",
        ),
        (
            ("spac", "feedforward", 1),
            "SPACGains.feedforward must be a bool, got 1",
        ),
        (
            ("tsmc", "kk", 1.0),
            "unknown gain 'kk' for TSMCGains; allowed: K, Lambda, Lambda_I, k_sw, "
            "boundary_layer, reaching_free, anti_windup",
        ),
    ],
)
def test_a_bad_variant_raises_one_clear_error(args, message: str) -> None:
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        Variant(*args, name="x", change="x")


@pytest.mark.parametrize("key", ["A", "B"])
def test_every_scenario_runs_every_variant_beside_the_printed_controllers(key: str) -> None:
    cfg = scenario_config(key)
    labels = [c.label for c in cfg.controllers]
    assert labels[:4] == ["spac", "tsmc", "rbf_smc", "ctc"]
    assert labels[4:] == list(VARIANTS)
    for c in cfg.controllers[4:]:
        assert (c.type, dict(c.gains)) == (VARIANTS[c.label].kind, VARIANTS[c.label].gains)
    assert [c.label for c in scenario_config(key, ("tsmc", "tsmc_rf")).controllers] == [
        "tsmc",
        "tsmc_rf",
    ]
