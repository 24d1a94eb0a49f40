"""Cells that are one experiment run once (``omni_mj.sweep.plan``): what makes two cells the
same experiment, that the copy is what running the cell itself gives, bit for bit, how a
resumed sweep reuses a finished copy, and the order the cells run in (most physics first)."""

from __future__ import annotations

import copy
import dataclasses
import shutil
from pathlib import Path

import pytest

from omni_mj.experiment import storage
from omni_mj.sweep import backends
from omni_mj.sweep.backends import batches
from omni_mj.sweep.plan import experiment_key, plan, shared_record
from omni_mj.sweep.run import parse_sweep, run_sweep
from omni_mj.sweep.spec import Cell

ROOT = Path(__file__).resolve().parents[2]
SHORT = {  # 2 cells × 2 controllers × 0.2 s, with noise: the seed matters
    "name": "same",
    "base": str(ROOT / "experiments" / "paper_b_uncertain.toml"),
    "duration": 0.2,
    "controllers": ["spac", "tsmc"],
    "override": {
        "metrics": {"settle_time": 0.1},
        "disturbances": {"noise": {"q": [0.001, 0.001, 0.002]}},
    },
    "axes": [{"field": "uncertainty", "values": [1.0, 1.5]}],
}


def _spelled_out(cell: Cell) -> Cell:
    """The cell with the defaults of its supply and delay written out: the same experiment."""
    doc = copy.deepcopy(cell.document)
    doc.setdefault("plant", {})["supply_voltage"] = 24.0
    doc.setdefault("disturbances", {})["delay_steps"] = 0
    return Cell("spelled" + cell.cell_id[7:], cell.seed, cell.index, dict(cell.axes), doc)


@pytest.fixture(scope="module")
def sweep():
    """The short sweep plus a third cell: the first one, its defaults spelled out."""
    base = parse_sweep(SHORT, "same.toml", ROOT)
    return dataclasses.replace(base, cells=(*base.cells, _spelled_out(base.cells[0])))


@pytest.fixture(scope="module")
def ran(sweep, tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("same") / "run"
    return run_sweep(sweep, out, workers=1)


def test_the_key_is_the_parsed_configuration(sweep) -> None:
    """Spelled-out defaults and another source do not change the experiment; the seed, a plant
    field and the noise do; a document the parser refuses is its own experiment."""
    tasks = sweep.tasks()
    same = {**tasks[2], "source": "elsewhere.toml"}
    assert experiment_key(tasks[0]) == experiment_key(tasks[2]) == experiment_key(same)
    assert experiment_key(tasks[0]) != experiment_key(tasks[1])  # 1.5F
    for path, value in (("seed", 1), ("plant.supply_voltage", 36.0),
                        ("disturbances.noise.q", [0.002, 0.001, 0.002])):  # fmt: skip
        doc = copy.deepcopy(tasks[0]["document"])
        *parents, leaf = path.split(".")
        node = doc
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
        assert experiment_key({**tasks[0], "document": doc}) != experiment_key(tasks[0]), path
    bad = {**tasks[0], "document": {**tasks[0]["document"], "seed": -1}}
    assert experiment_key(bad) == f"cell {tasks[0]['cell_id']}"


def test_one_experiment_runs_once_and_its_copy_is_the_cell_run_itself(sweep, ran) -> None:
    assert (ran.computed, ran.skipped, ran.same) == (3, 0, 1)
    first, _, spelled = ran.records
    assert spelled["same_as"] == first["cell_id"] and "same_as" not in first
    assert spelled["wall_time_s"] == 0.0 < first["wall_time_s"]
    assert (spelled["cell_id"], spelled["fingerprint"]) == (
        sweep.cells[2].cell_id,
        sweep.cells[2].fingerprint,
    )
    alone = backends.run_cell(sweep.tasks()[2])  # what sharing stands for: the cell itself
    assert storage.jsonable(alone["runs"]) == spelled["runs"]  # as written: NaN as null
    assert alone["status"] == spelled["status"] == "completed"


def test_a_resumed_sweep_reuses_a_finished_copy(sweep, ran, tmp_path: Path) -> None:
    """The cell that ran is lost; its copy is on disk: nothing runs, the cell is rewritten from
    the copy (its own ids), naming the copy as the record that holds the run."""
    out = tmp_path / "resumed"
    shutil.copytree(ran.out, out)
    (out / "cells" / f"{sweep.cells[0].cell_id}.json").unlink()
    resumed = run_sweep(sweep, out, workers=1)
    assert (resumed.computed, resumed.skipped, resumed.same) == (1, 2, 1)
    restored = resumed.records[0]
    assert restored["cell_id"] == sweep.cells[0].cell_id
    assert restored["same_as"] == sweep.cells[2].cell_id and restored["wall_time_s"] == 0.0
    assert restored["runs"] == ran.records[0]["runs"]


def test_a_copy_never_names_a_cell_that_is_another_experiment_now(sweep, tmp_path) -> None:
    """c0 ran, s1 and s2 copied it; then c0's document changes (another supply) and s2's file is
    lost: c0 runs again, and s2 is copied from s1 (the old experiment), naming s1, not c0."""
    c0, s1 = sweep.cells[0], _spelled_out(sweep.cells[0])
    s2 = dataclasses.replace(s1, cell_id="second" + s1.cell_id[6:], document=copy.deepcopy(
        s1.document))  # fmt: skip
    s2.document["plant"]["supply_voltage"] = 24  # yet another spelling of the same experiment
    three = dataclasses.replace(sweep, cells=(c0, s1, s2))
    out = tmp_path / "changed"
    first = run_sweep(three, out, workers=1)
    assert [r.get("same_as") for r in first.records] == [None, c0.cell_id, c0.cell_id]
    doc = copy.deepcopy(c0.document)
    doc.setdefault("plant", {})["supply_voltage"] = 30.0
    (out / "cells" / f"{s2.cell_id}.json").unlink()
    changed = dataclasses.replace(c0, document=doc)
    resumed = run_sweep(dataclasses.replace(three, cells=(changed, s1, s2)), out, workers=1)
    assert (resumed.computed, resumed.same) == (2, 1)
    new_c0, kept_s1, new_s2 = resumed.records
    assert "same_as" not in new_c0 and new_c0["runs"] != kept_s1["runs"]  # 30 V
    assert new_s2["same_as"] == s1.cell_id and new_s2["runs"] == kept_s1["runs"]


def test_the_costliest_batches_go_first_and_a_batch_holds_consecutive_cells(sweep) -> None:
    """The plan keeps the sweep's order and counts each cell's physics steps; the backends cut
    consecutive batches (cells alike stay together) and hand out the costliest first."""
    tasks = sweep.tasks()[:2]
    longer = copy.deepcopy(tasks[1])
    longer["cell_id"] = "longer"
    longer["document"]["timing"]["duration"] = 0.4
    finer = copy.deepcopy(tasks[1])
    finer["cell_id"] = "finer"  # 0.2 s at a 0.25 ms physics step and control period
    finer["document"]["timing"].update(physics_step=0.00025, control_period=0.00025)
    work = plan([*tasks, longer, finer])
    ids = [t["cell_id"] for t in work.run]
    assert ids == [tasks[0]["cell_id"], tasks[1]["cell_id"], "longer", "finer"]
    assert [work.steps[i] for i in ids] == [400, 400, 800, 1600]  # two runs each
    one_each = batches(list(work.run), 2, None, work.steps)  # one batch per worker
    assert [[t["cell_id"] for t in b] for b in one_each] == [["longer", "finer"], ids[:2]]
    singles = batches(list(work.run), 2, 1, work.steps)
    assert [b[0]["cell_id"] for b in singles] == ["finer", "longer", *ids[:2]]  # stable
    assert batches(list(work.run), 2, 1) == [[t] for t in work.run]  # no cost: in order


def test_a_shared_record_names_the_cell_that_ran() -> None:
    ran = {"cell_id": "a", "fingerprint": "fa", "seed": 0, "axes": {"x": 1}, "runs": {},
           "status": "completed", "reason": "", "wall_time_s": 2.0}  # fmt: skip
    task = {"cell_id": "b", "fingerprint": "fb", "seed": 0, "axes": {"x": 2}}
    copy_b = shared_record(ran, task)
    assert copy_b == {**ran, **task, "same_as": "a", "wall_time_s": 0.0, "cpu_time_s": 0.0}
    task_c = {**task, "cell_id": "c"}
    assert shared_record(copy_b, task_c)["same_as"] == "a"  # a copy of a copy: still a


def test_the_cli_says_which_cells_were_one_experiment(tmp_path: Path, capsys) -> None:
    """An axis holding one value twice (24 and 24.0 V): two cells, one run, both said."""
    from omni_mj import cli

    sweep_file = tmp_path / "twice.toml"
    sweep_file.write_text(
        f'name = "twice"\nbase = "{ROOT / "experiments" / "paper_b_uncertain.toml"}"\n'
        'duration = 0.2\ncontrollers = ["spac"]\n[override]\nmetrics.settle_time = 0.1\n'
        '[[axes]]\nfield = "plant.supply_voltage"\nvalues = [24, 24.0]\n',
        encoding="utf-8",
    )
    code = cli.main(["sweep", str(sweep_file), "--out", str(tmp_path / "out"), "--workers", "1"])
    out, err = capsys.readouterr()
    assert code == 0
    assert "2 cells computed, 0 already done (1 of those computed now the same experiment as" in out
    first, second = (line for line in err.splitlines() if line.startswith("  ["))
    assert first.endswith(" s)") and "same experiment as" in second
