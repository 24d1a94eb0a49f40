"""Resolving a scorecard's contenders, and the suite's cells (built, not run)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from omni_mj.bench import cells, contenders
from omni_mj.bench.suite import CONDITIONS, FAST, FULL, TRAJECTORIES, Suite
from omni_mj.controllers import available, controller_class
from omni_mj.errors import ArgumentError
from omni_mj.paper.report.settings import VARIANTS


def test_the_as_printed_set_is_every_bundled_controller():
    bundled = {n for n in available() if controller_class(n).__module__.startswith("omni_mj.")}
    assert set(contenders.AS_PRINTED) == bundled


@pytest.mark.parametrize(
    ("name", "argument", "fragment"),
    [
        ("pid", "controller", "unknown controller 'pid'; allowed: ctc, lqr, mpc, pid_ff"),
        ("no_such.module:Cls", "controller", "no module named 'no_such'"),
        ("omni_mj.controllers:Nope", "against", "module omni_mj.controllers has no 'Nope'"),
        ("omni_mj.errors:ConfigError", "against", "must be a Controller subclass"),
    ],
)
def test_a_bad_name_names_its_argument(name: str, argument: str, fragment: str):
    with pytest.raises(ArgumentError) as exc:
        contenders.resolve(name, argument)
    assert exc.value.argument == argument
    assert fragment in str(exc.value)


def test_unknown_names_list_the_named_variants_too():
    with pytest.raises(ArgumentError) as exc:
        contenders.resolve("sta2", "against")
    for variant in VARIANTS:
        assert variant in str(exc.value)
    assert "'package.module:Class'" in str(exc.value)


@pytest.mark.parametrize("text", ["", "ctc,", "ctc,,lqr", " , "])
def test_an_against_list_with_an_empty_entry_is_refused(text: str):
    with pytest.raises(ArgumentError, match="comma-separated list") as exc:
        contenders.parse_against(text)
    assert exc.value.argument == "against"


def test_defaults_a_self_comparison_and_a_name_given_twice():
    me, others = contenders.resolve_all("spac", None)
    assert [c.label for c in others] == ["tsmc", "rbf_smc", "ctc", "pid_ff", "lqr", "mpc"]
    me, others = contenders.resolve_all("ctc", ["ctc", "tsmc_aw"])
    assert others[0] is me  # the same runs: compared with themselves
    assert others[1].gains == {"anti_windup": True} and others[1].origin == "named variant"
    with pytest.raises(ArgumentError, match="names lqr twice") as exc:
        contenders.resolve_all("ctc", ["lqr", "lqr"])
    assert exc.value.argument == "against"


def test_a_plugin_class_carries_the_hash_of_its_source(tmp_path: Path, monkeypatch):
    """Its cells are other experiments once its code changes (the hash is in their name)."""
    source = "from omni_mj.controllers import CTC\n\nclass Mine(CTC):\n    pass\n"
    (tmp_path / "bench_plugin_x.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    first = contenders.resolve("bench_plugin_x:Mine", "controller")
    assert first.origin == "module:Class" and first.label == "Mine" and len(first.code) == 12
    (tmp_path / "bench_plugin_x.py").write_text(source + "# edited\n")
    assert contenders._source_hash(controller_class("bench_plugin_x:Mine")) != first.code
    sys.modules.pop("bench_plugin_x", None)


def test_the_suites_cells_are_paired_and_validated():
    """One cell per contender × trajectory × condition × seed; a seed's cells differ only in
    the controller table (the same scatter, noise seed, plant and reference)."""
    suite = Suite("fast", tuple(TRAJECTORIES), CONDITIONS, 6, 3.0, 1.0)
    pair = [contenders.resolve("ctc", "controller"), contenders.resolve("lqr", "against")]
    built = cells.build_cells(suite, pair)
    assert len(built.cells) == 2 * len(TRAJECTORIES) * len(CONDITIONS) * 6
    by_id = {c.cell_id: c.document for c in built.cells}
    for t in TRAJECTORIES:
        for cond in CONDITIONS:
            for seed in (0, 5):
                docs = [by_id[built.index[(p.label, t, cond.name, seed)]] for p in pair]
                a, b = ({k: v for k, v in d.items() if k != "controllers"} for d in docs)
                assert a == b and a["seed"] == seed
                assert a["reference"] == TRAJECTORIES[t]
    assert FAST.conditions == CONDITIONS[:2] and FULL.seeds == 16 and FAST.seeds == 9
