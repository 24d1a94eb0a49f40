"""A faulty plugin controller through the CLI: its run fails, the others' results are saved.

Each plugin of ``tests/faulty_controllers.py`` runs beside ``ctc`` in one experiment file
(``omni-mj run``) and in a sweep (``omni-mj sweep``, on the process pool and on Ray): the exit
status is 1, nothing but one line per failure and no traceback reaches the terminal, the run
folder (or the sweep's cells and table) holds every run, the failed one ``failed`` with its
reason and its traceback in a file, ``ctc`` completed as if alone.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import pytest

import faulty_controllers
from omni_mj import cli

BASE = (cli.EXPERIMENTS_DIR / "paper_a_exact.toml").read_text(encoding="utf-8")
TESTS = Path(faulty_controllers.__file__).parent
FAULTS = {  # plugin → (the cause its reason names, whether a traceback file is written)
    "Raises": ("raised ZeroDivisionError: the plugin's own bug at t = 0.100 s", True),
    "ThreeVolts": ("got shape (3,) at t = 0.100 s", False),
    "NaNVolts": ("got [nan nan nan nan] at t = 0.100 s", False),
    "Mutates": ("wrote into its inputs", True),
    "NoGainsArgument": ("broke the constructor contract cls(nominal, dt, gains): TypeError", True),
    "NotAnOutput": ("must return a ControlOutput from compute, got ndarray", False),
}


def _experiment(folder: Path, *types: str, duration: float = 0.3) -> Path:
    text = BASE[: BASE.index("[[controllers]]")]
    text = text.replace("duration = 20.0", f"duration = {duration}")
    text = text.replace("settle_time = 5.0", "settle_time = 0.05")
    text += "".join(f'[[controllers]]\ntype = "{t}"\n\n' for t in types)
    path = folder / "faulty.toml"
    path.write_text(text + "[outputs]\nrecord = false\nfigures = false\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("name", sorted(FAULTS))
def test_run_saves_the_other_controller_and_names_the_fault(name, tmp_path, capsys) -> None:
    cause, has_traceback = FAULTS[name]
    out = tmp_path / "run"
    code = cli.main(["run", str(_experiment(tmp_path, f"faulty_controllers:{name}", "ctc")),
                     "--out", str(out)])  # fmt: skip
    printed = capsys.readouterr()
    assert code == 1
    assert "Traceback" not in printed.out + printed.err
    failed = [line.strip() for line in printed.out.splitlines() if "failed:" in line]
    assert len(failed) == 1 and failed[0].startswith(
        f"failed: controller {name!r} (faulty_controllers:{name}) "
    )
    assert cause in failed[0]
    status = json.loads((out / "status.json").read_text())
    assert status == {"status": "complete", "runs": {name: "failed", "ctc": "completed"}}
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics[name]["status"] == "failed" and metrics[name]["reason"] in failed[0]
    assert metrics["ctc"]["status"] == "completed" and metrics["ctc"]["position_rmse"] < 1.0
    assert (out / "timeseries" / f"{name}.npz").is_file()
    saved = out / "tracebacks" / f"{name}.txt"
    assert saved.is_file() == has_traceback
    if has_traceback:
        text = saved.read_text()
        assert text.startswith(metrics[name]["reason"]) and "Traceback (most recent" in text
        assert f"traceback: {saved}" in printed.out


def test_check_warns_of_a_constructor_that_breaks_the_contract(tmp_path, capsys) -> None:
    path = _experiment(tmp_path, "faulty_controllers:NoGainsArgument", "ctc")
    assert cli.main(["check", str(path)]) == 1
    printed = capsys.readouterr()
    assert printed.err.startswith(
        "omni-mj: warning: controller 'NoGainsArgument' (faulty_controllers:NoGainsArgument) "
        "broke the constructor contract cls(nominal, dt, gains): TypeError: "
    )
    assert printed.err.rstrip().endswith(": its run will fail") and "valid" in printed.out
    assert cli.main(["check", str(path), "--json"]) == 1
    broken = json.loads(capsys.readouterr().out)["broken_controllers"]
    assert list(broken) == ["NoGainsArgument"]


def test_json_output_says_failed_with_exit_status_1(tmp_path, capsys) -> None:
    path = _experiment(tmp_path, "faulty_controllers:Raises", "ctc")
    code = cli.main(["run", str(path), "--out", str(tmp_path / "run"), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 1 and summary["status"] == "failed"
    assert summary["runs"]["Raises"]["status"] == "failed"
    assert summary["runs"]["ctc"]["status"] == "completed"


def test_1e6_volts_are_clipped_not_a_fault(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    code = cli.main(["run", str(_experiment(tmp_path, "faulty_controllers:HugeVolts")),
                     "--out", str(out)])  # fmt: skip
    assert code == 0 and "Traceback" not in capsys.readouterr().err
    metrics = json.loads((out / "metrics.json").read_text())["HugeVolts"]
    assert metrics["status"] == "completed" and metrics["saturation_fraction"] == 1.0


def _sweep(folder: Path, *controllers: str) -> Path:
    base = _experiment(folder, *controllers)
    text = (
        f'name = "faulty"\nbase = "{base}"\nseeds = 1\nduration = 0.3\n\n'
        '[[axes]]\nfield = "uncertainty"\nvalues = [1.0, 1.5]\n'
    )
    path = folder / "sweep.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _sweep_outcome(out: Path) -> tuple[list[dict], list[dict]]:
    cells = [json.loads(p.read_text()) for p in sorted((out / "cells").glob("*.json"))]
    with open(out / "table.csv", newline="", encoding="utf-8") as fh:
        return cells, list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def ctc_sweep(tmp_path_factory) -> tuple[list[dict], list[dict]]:
    """The sweep with ctc alone: what ctc's rows must be when a faulty plugin runs beside it."""
    folder = tmp_path_factory.mktemp("ctc")
    assert cli.main(["sweep", str(_sweep(folder, "ctc")), "--out", str(folder / "out"),
                     "--workers", "1", "--quiet"]) == 0  # fmt: skip
    return _sweep_outcome(folder / "out")


@pytest.mark.parametrize(
    "backend", ["process", pytest.param("ray", marks=pytest.mark.slow)], ids=["pool", "ray"]
)
def test_a_sweep_records_the_failed_cells_and_finishes(
    backend, ctc_sweep, tmp_path, capsys, monkeypatch
) -> None:
    """Two workers (the pool's, or Ray's), which find the plugin on their PYTHONPATH."""
    path = os.pathsep.join(p for p in (str(TESTS), os.environ.get("PYTHONPATH")) if p)
    monkeypatch.setenv("PYTHONPATH", path)
    out = tmp_path / "out"
    code = cli.main(["sweep", str(_sweep(tmp_path, "faulty_controllers:Raises", "ctc")),
                     "--out", str(out), "--workers", "2", "--backend", backend,
                     "--batch", "1"])  # fmt: skip
    printed = capsys.readouterr()
    assert code == 1 and "Traceback" not in printed.out + printed.err
    assert "runs: completed 2, failed 2" in printed.out
    reason = "controller 'Raises' (faulty_controllers:Raises) raised ZeroDivisionError"
    assert printed.err.count(f"failed: {reason}") == 2
    cells, table = _sweep_outcome(out)
    ctc_cells, ctc_table = ctc_sweep
    assert [c["status"] for c in cells] == ["failed", "failed"]
    for cell, alone in zip(cells, ctc_cells, strict=True):
        assert cell["reason"].startswith(reason) and cell["runs"]["Raises"]["status"] == "failed"
        assert cell["runs"]["ctc"] == alone["runs"]["ctc"]  # bit for bit as without the plugin
        assert "ZeroDivisionError: the plugin's own bug" in cell["tracebacks"]["Raises"]
    assert [r["status"] for r in table] == ["failed", "completed"] * 2
    assert [r for r in table if r["controller"] == "ctc"] == ctc_table


@pytest.mark.slow
@pytest.mark.parametrize("name", ["NotAnOutput", "Raises"])  # no step at all, and 100 steps
def test_figures_and_the_recording_draw_the_failed_run_as_far_as_it_got(name, tmp_path, capsys):
    path = _experiment(tmp_path, f"faulty_controllers:{name}", "ctc")
    path.write_text(path.read_text().replace("= false", "= true"), encoding="utf-8")
    out = tmp_path / "run"
    assert cli.main(["run", str(path), "--out", str(out)]) == 1
    assert "Traceback" not in capsys.readouterr().err
    assert json.loads((out / "status.json").read_text())["status"] == "complete"
    assert (out / "recording.rrd").stat().st_size > 0
    assert len(list((out / "figures").glob("*.png"))) >= 5
