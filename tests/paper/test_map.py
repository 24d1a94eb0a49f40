"""The claim map: its definition file, its cells (paired, scattered), its verdicts and outputs."""

from __future__ import annotations

import math
import re
from typing import Any

import pytest

from omni_mj import cli
from omni_mj.experiment import storage
from omni_mj.paper.map import floor as map_floor
from omni_mj.paper.map import rules as map_rules
from omni_mj.paper.map.cells import map_cells
from omni_mj.paper.map.judge import measure_values
from omni_mj.paper.map.render import cell_text, render_map
from omni_mj.paper.map.spec import OPERATING_POINT, Measure, Predicate, load_map
from omni_mj.paper.report import reproduce
from omni_mj.paper.stats.exact import exact_fraction

SPEC = load_map()


def test_the_map_has_every_axis_value_grid_point_and_rung():
    ids = [c.id for c in SPEC.conditions]
    assert ids[0] == OPERATING_POINT
    assert SPEC.seeds >= 16
    groups = {c.group for c in SPEC.conditions}
    assert {"ladder", "control period [ms]", "supply [V]", "floor friction μ"} <= groups
    axis_points = [c for c in SPEC.conditions if len(c.settings) == 1 and c.group != "ladder"]
    assert len(axis_points) == 5 + 4 + 3 + 4 + 3 + 3 + 3
    grid_points = [c for c in SPEC.conditions if len(c.settings) == 2 and c.group != "ladder"]
    assert len(grid_points) == 5 * 4 + 4 * 3
    rungs = [c for c in SPEC.conditions if c.group == "ladder"]
    assert len(rungs) == 5 and dict(rungs[0].settings)["plant.backend"] == "ode"
    assert "plant.backend" not in dict(rungs[-1].settings)  # the MuJoCo rung
    claims = {c.id: len(c.measures) for c in SPEC.claims}
    assert claims["smaller_error"] == 3  # both windows of §IV.A and the whole run's IAE
    assert claims["faster"] == 5  # the settle band swept: 5, 2, 3, 7, 10 cm


def test_cells_are_paired_and_the_scatter_is_the_seeds():
    cells = map_cells(SPEC)
    by_id = {c.cell_id: c for c in cells.cells}
    op = by_id[cells.index[(OPERATING_POINT, "A", 3)]].document
    slow = by_id[cells.index[("control period [ms] = 5", "A", 3)]].document
    assert [c["type"] for c in op["controllers"]] == ["spac", "tsmc"]  # one document: paired
    assert op["initial"] == slow["initial"] and op["plant"] == slow["plant"]
    assert op["initial"] != by_id[cells.index[(OPERATING_POINT, "A", 4)]].document["initial"]
    assert slow["timing"]["control_period"] == 0.005 and slow["timing"]["physics_step"] == 0.001
    fine = by_id[cells.index[("control period [ms] = 0.2", "B", 0)]].document["timing"]
    assert fine["physics_step"] == pytest.approx(0.0002)
    # B's operating point is mass scale 1.5: the same cell
    assert (
        cells.index[("plant mass scale k (F → kF) = 1.5", "B", 0)]
        == cells.index[(OPERATING_POINT, "B", 0)]
    )
    for cid, msg in cells.unavailable.items():  # only rungs this installation cannot express
        assert cid.startswith("ladder") and msg


def _runs(spac, tsmc, key="position_rmse_after_settle", **extra):
    return [
        {
            "spac": {key: s, "status": "completed", **extra},
            "tsmc": {key: t, "status": "completed", **extra},
        }
        for s, t in zip(spac, tsmc, strict=True)
    ]


def test_paired_log_ratio_by_hand():
    m = Measure("A", "paired", "w", metric="position_rmse_after_settle", compare="log_ratio",
                lower="spac", than="tsmc")  # fmt: skip
    d = measure_values(m, _runs([0.01, 0.02, 0.0], [0.1, 0.02, 0.1]))
    assert d[:2] == pytest.approx([math.log(10), 0.0])
    assert math.isnan(d[2])  # a zero error has no logarithm: the pair is left out


def test_never_counts_as_the_end_of_the_run():
    m = Measure("A", "paired", "w", metric="convergence_time", never_as_end=True,
                lower="spac", than="tsmc")  # fmt: skip
    d = measure_values(m, _runs([2.0, None], [None, 3.0], key="convergence_time", t_end=20.0))
    assert d == pytest.approx([18.0, -17.0])


def test_components_are_summed():
    m = Measure("A", "paired", "w", metric="chattering_T_per_s", components=(0, 1),
                lower="spac", than="tsmc")  # fmt: skip
    d = measure_values(m, _runs([[1.0, 2.0, 100.0]], [[5.0, 7.0, 0.0]], key="chattering_T_per_s"))
    assert d == pytest.approx([12.0 - 3.0])


def test_fraction_events_need_every_predicate():
    m = Measure("B", "fraction", "w", holds=(
        Predicate("tsmc", "position_max_error_after_settle", 0.5, None),
        Predicate("spac", "position_max_error_after_settle", None, 0.1),
    ))  # fmt: skip
    runs = _runs(
        [0.05, 0.05, 0.2, None], [1.0, 0.3, 1.0, 1.0], key="position_max_error_after_settle"
    )
    events = measure_values(m, runs)
    assert events[:3].tolist() == [1.0, 0.0, 0.0] and math.isnan(events[3])
    f = exact_fraction(events, 0.5)
    assert (f.k, f.n) == (1, 3)


def test_cell_text_states_the_interval_in_the_measure_s_units():
    paired = {"kind": "paired", "compare": "log_ratio"}
    assert cell_text(paired, {"verdict": "confirmed", "interval": [0.0, math.log(2)]}) == (
        "**confirmed** ×[1, 2]"
    )
    times = {"kind": "paired", "compare": "difference"}
    assert cell_text(times, {"verdict": "refuted", "interval": [-2.5, -0.75]}) == (
        "**refuted** [-2.5, -0.75]"
    )
    frac = {"kind": "fraction", "threshold": 0.5}
    cell = {"verdict": "refuted", "interval": [0.0, 0.21], "k": 0, "n": 16}
    assert cell_text(frac, cell) == "**refuted** 0/16 [0, 0.21]"
    assert cell_text(frac, {"verdict": "not available"}) == "**not available**"


@pytest.mark.slow
def test_fast_map_check_reproduces_the_committed_subset(capsys):
    """``omni-mj reproduce --map --check --fast``: the stated subset agrees with map.json."""
    assert cli.main(["reproduce", "--map", "--check", "--fast"]) == 0
    assert "map numbers reproduced" in capsys.readouterr().out


def test_committed_map_names_every_condition_and_claim():
    from omni_mj.experiment import storage

    committed = storage.read_json(reproduce.report_dir() / "map.json")
    shown = committed["full"] or committed["fast"]
    text = (reproduce.report_dir() / "MAP.md").read_text(encoding="utf-8")
    assert render_map(shown, {}, committed["full"] is not None).splitlines()[0] in text
    for c in shown["conditions"]:
        assert f"| {c['id']} |" in text
    for row in shown["rows"]:
        assert row["claim"] in text
        for cell in row["cells"].values():
            assert cell["verdict"] in (*map_rules.VERDICTS, "not available")
    if committed["full"] is None:
        assert "fast subset only" in text


def test_mechanisms_are_medians_over_seeds():
    from omni_mj.paper.map.cells import MapCells
    from omni_mj.paper.map.judge import mechanisms
    from omni_mj.paper.map.spec import Condition

    runs = [
        {"spac": {"status": "completed", "saturation_fraction_after_settle": s,
                  "slip_fraction_per_wheel": [0.0, w, 0.1, 0.0]},
         "tsmc": {"status": st, "saturation_fraction_after_settle": None}}
        for s, w, st in ((0.1, 0.5, "completed"), (0.3, 0.2, "diverged"), (0.9, 0.3, "completed"))
    ]  # fmt: skip
    records = {f"c{i}": {"runs": r} for i, r in enumerate(runs)}
    index = {("op", k, i): f"c{i}" for k in SPEC.scenarios for i in range(3)}
    cells = MapCells((), index, {}, (Condition("op", "op", ()),), (0, 1, 2), 20.0, None)
    got = mechanisms(SPEC, cells, records)["op"]["A"]
    assert got["spac"]["saturation_fraction_after_settle"] == 0.3
    assert got["spac"]["slip_fraction_max"] == 0.3  # max over wheels, then the median
    assert got["spac"]["not_completed"] == 0
    assert got["tsmc"]["saturation_fraction_after_settle"] is None
    assert got["tsmc"]["not_completed"] == 1


def test_estimate_counts_physics_and_control_steps():
    """One MuJoCo cell of 20 s at 5 ms control / 1 ms physics, two controllers, one worker:
    2 · (20000 · c_phys + 4000 · c_ctrl); an ode cell at 1 ms: 2 · 20000 · c_ode."""
    from omni_mj.paper.map.cells import MapCells
    from omni_mj.sweep.spec import Cell

    timing = {"duration": 20.0, "physics_step": 0.001, "control_period": 0.005}
    mj = Cell("a", 0, (0,), {}, {"timing": timing})
    ode = Cell("b", 0, (0,), {}, {"timing": {**timing, "control_period": 0.001},
                                  "plant": {"backend": "ode"}})  # fmt: skip
    cells = MapCells((mj, ode), {}, {}, (), (0,), 20.0, None)
    c = map_floor.STEP_COST_S
    expect = (
        2 * (20000 * c["physics"] + 4000 * c["control"]) + 2 * 20000 * map_floor.ODE_STEP_COST_S
    )
    assert map_floor.estimate_seconds(cells, 2, 1) == pytest.approx(expect)
    assert map_floor.estimate_seconds(cells, 2, 2) == pytest.approx(expect / 2)


def test_estimate_counts_one_experiment_once() -> None:
    """The operating point and "supply = 24 V" (its value, written out) are one experiment
    (``omni_mj.sweep.plan``): the map runs it once, and the estimate counts it once."""
    from omni_mj.paper.map.cells import MapCells

    cells = map_cells(SPEC)
    pick = [next(c for c in cells.cells if c.axes == {"condition": cond, "scenario": "A"}
                 and c.seed == cells.seeds[0])
            for cond in (OPERATING_POINT, "supply [V] = 24", "supply [V] = 36")]  # fmt: skip
    one = MapCells(tuple(pick[:1]), {}, {}, (), cells.seeds, 20.0, None)
    same = MapCells(tuple(pick[:2]), {}, {}, (), cells.seeds, 20.0, None)
    other = MapCells((pick[0], pick[2]), {}, {}, (), cells.seeds, 20.0, None)
    assert map_floor.estimate_seconds(same, 2, 1) == map_floor.estimate_seconds(one, 2, 1) > 0
    assert map_floor.estimate_seconds(other, 2, 1) == 2 * map_floor.estimate_seconds(one, 2, 1)


def _listed(text: str, ids: list[str]) -> list[str]:
    """The condition ids named in ``text`` (each as ``"<id> ("``), in the order they appear; a
    longer id that contains a shorter one is taken whole."""
    taken = [False] * len(text)
    found = []
    for cid in sorted(ids, key=len, reverse=True):
        for m in re.finditer(re.escape(f"{cid} ("), text):
            if not any(taken[m.start() : m.start() + len(cid)]):
                taken[m.start() : m.start() + len(cid)] = [True] * len(cid)
                found.append((m.start(), cid))
    return [cid for _, cid in sorted(found)]


def test_map_md_lists_conditions_in_map_order_whatever_the_json_key_order() -> None:
    """MAP.md is rendered from map.json, whose keys are written sorted: the mechanisms, the
    windows' disagreements and the verdict changes still follow the map's condition order."""
    full = storage.read_json(reproduce.report_dir() / "map.json")["full"]

    def reversed_keys(x: Any) -> Any:
        if isinstance(x, dict):
            return {k: reversed_keys(x[k]) for k in reversed(list(x))}
        return [reversed_keys(v) for v in x] if isinstance(x, list) else x

    text = render_map(full, {}, True)
    assert render_map(reversed_keys(full), {}, True) == text
    ids = [c["id"] for c in full["conditions"]]
    section = text.split("## Verdicts that change across the map")[1].split("\n## ")[0]
    counted = 0
    for line in section.split("\n- ")[1:]:
        for part in re.split(r"changes significantly at |no significant change at ", line)[1:]:
            listed = _listed(part.split("; a different verdict")[0], ids)
            positions = [ids.index(cid) for cid in listed]
            assert positions == sorted(positions)
            counted += len(positions)
    assert counted > 5


def test_map_md_states_the_run_time_and_its_processes() -> None:
    full = storage.read_json(reproduce.report_dir() / "map.json")["full"]
    text = render_map({**full, "workers": 3, "cores": 4}, {}, True)
    run = text.split("## Run", 1)[1]
    assert f"{full['wall_time_s']:.0f} s wall in this invocation." in run
    assert "3 worker processes on a machine with 4 cores." in run


def test_the_physics_floor_counts_each_mujoco_experiment_once() -> None:
    """Each run's t_end over its cell's physics step: 20 s and a run stopped at 12.5 s at 1 ms
    (32 500 steps), two 20 s runs at 0.2 ms (200 000); a cell run as another cell's experiment,
    an ode cell and a cell without a record count nothing."""
    from omni_mj.paper.map.floor import physics_steps
    from omni_mj.sweep.spec import Cell

    def cell(cid: str, h: float, **more: Any) -> Cell:
        return Cell(cid, 0, (0,), {}, {"timing": {"duration": 20.0, "physics_step": h}, **more})

    cells = (cell("a", 1e-3), cell("b", 1e-3), cell("c", 2e-4),
             cell("d", 1e-3, plant={"backend": "ode"}), cell("e", 1e-3))  # fmt: skip
    runs = {"spac": {"t_end": 20.0}, "tsmc": {"t_end": 12.5}}
    records = {
        "a": {"runs": runs},
        "b": {"runs": runs, "same_as": "a"},
        "c": {"runs": {"spac": {"t_end": 20.0}, "tsmc": {"t_end": 20.0}}, "same_as": "c"},
        "d": {"runs": runs},
    }
    got = physics_steps(cells, records)
    assert got == 32_500 + 200_000


def test_the_floor_sentence_sets_the_wall_against_the_floor() -> None:
    """2 000 000 steps × 50 µs ÷ 2 workers = 50 s; a 60 s wall is 1.20× it."""
    from omni_mj.paper.map.floor import floor_sentence

    floor, text = floor_sentence(2_000_000, 50.0, 2, 60.0)
    assert floor == pytest.approx(50.0)
    assert "= 50 s; the wall time is 1.20× the floor." in text
    assert floor_sentence(0, 50.0, 2, 60.0) == (0.0, "It simulated no MuJoCo physics steps: "
                                                 "it has no physics floor.")  # fmt: skip
