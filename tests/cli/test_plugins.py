"""A controller plugin installed for real: the example package ``examples/omni_mj_sta``.

The session fixture pip-installs the example (no dependencies: omni_mj is the one under test)
into a temporary ``--target`` folder, which only the subprocesses below get on their
``PYTHONPATH``: this interpreter's registry stays as it is, and every ``omni-mj`` run, every
process-pool worker and every Ray worker must find the plugin by itself, by its entry-point
name (``type = "sta"``) or by ``type = "omni_mj_sta:SuperTwisting"``, never through a
registration made at run time.
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from omni_mj import cli

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "omni_mj_sta"
BASE = (cli.EXPERIMENTS_DIR / "paper_a_exact.toml").read_text(encoding="utf-8")
STA = 'type = "sta"'
BY_PATH = 'type = "omni_mj_sta:SuperTwisting"'


@pytest.fixture(scope="session")
def plugin_path(tmp_path_factory) -> Path:
    """The example plugin, built and installed by pip into a folder of its own."""
    target = tmp_path_factory.mktemp("plugin")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--target",
            str(target),
            str(EXAMPLE),
        ],
        check=True,
        capture_output=True,
    )
    assert (target / "omni_mj_sta").is_dir()
    return target


def omni_mj(plugin_path: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``omni-mj ARGS`` in a fresh interpreter that has the plugin on its path."""
    path = os.pathsep.join(p for p in (str(plugin_path), os.environ.get("PYTHONPATH")) if p)
    return subprocess.run(
        [sys.executable, "-m", "omni_mj.cli", *args],
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": path},
        capture_output=True,
        text=True,
        timeout=600,
    )


def experiment(folder: Path, duration: float, settle: float, *types: str) -> Path:
    """paper_a_exact with the given controllers, ``duration`` s, metrics after ``settle`` s."""
    text = BASE[: BASE.index("[[controllers]]")]
    text = text.replace("duration = 20.0", f"duration = {duration}")
    text = text.replace("settle_time = 5.0", f"settle_time = {settle}")
    text += "".join(f"[[controllers]]\n{t}\n\n" for t in types)
    text += "[outputs]\nrecord = false\nfigures = false\n"
    path = folder / "plugin.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.slow
def test_run_builds_the_plugin_by_its_entry_point_name(plugin_path: Path, tmp_path: Path):
    """2 s of scenario A with ``type = "sta"``: the plugin's controller runs and tracks.

    Tolerance, as in the example's own closed-loop test: on SPAC's sliding surface
    s = ė + Λe the paper's ultimate bound ‖s‖ ≤ √(3/200) (eq. 31) gives ‖e‖ ≤ ‖s‖/Λ = 2.7 mm
    once the transient from the 0.71 m initial error has decayed (≈ 0.7 s, see there); the
    RMSE over t ≥ 1.5 s is bounded by that maximum.
    """
    path = experiment(tmp_path, 2.0, 1.5, STA)
    assert omni_mj(plugin_path, "check", str(path), cwd=tmp_path).returncode == 0
    done = omni_mj(plugin_path, "run", str(path), "--json", "--out", "r", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)  # stdout is the one JSON object; progress went to stderr
    assert summary["status"] == "completed" and summary["run_folder"] == "r"
    assert list(summary["runs"]) == ["sta"] and summary["runs"]["sta"]["type"] == "sta"
    assert summary["runs"]["sta"]["position_rmse_after_settle"] <= math.sqrt(3 / 200) / 45.0
    meta = json.loads((tmp_path / "r" / "meta.json").read_text(encoding="utf-8"))
    assert meta["controllers"]["sta"] == {  # the plugin's provenance, as for omni_mj itself
        "class": "omni_mj_sta.super_twisting.SuperTwisting",
        "distribution": "omni-mj-sta",
        "version": "0.1.0",
    }
    env = meta["fingerprint"]  # what the numbers were made with, for a cross-machine check
    assert env["packages"]["mujoco"] and env["packages"]["omni-mj-sta"] == "0.1.0"
    assert env["cpu"] and env["numpy_simd"]["dispatched"] is not None


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["process", "ray"])
def test_sweep_workers_find_the_plugin_by_name_and_by_module_path(
    plugin_path: Path, tmp_path: Path, backend: str
):
    """A 2-cell sweep on 2 workers (fresh processes) with the plugin under both of its names.

    The two entries are the same class with the same gains on the same cell, so their metrics
    must be identical; labels: the entry-point name, and for ``module:Class`` the class name.
    """
    base = experiment(tmp_path, 0.5, 0.25, STA, BY_PATH)
    (tmp_path / "sweep.toml").write_text(
        f'name = "plugin"\nbase = "{base.name}"\nseeds = 1\n\n'
        '[[axes]]\nfield = "uncertainty"\nvalues = [1.0, 1.5]\n',
        encoding="utf-8",
    )
    args = ("sweep", "sweep.toml", "--workers", "2", "--backend", backend, "--out", "s")
    done = omni_mj(plugin_path, *args, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "s" / "table.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted(r["controller"] for r in rows) == ["SuperTwisting", "SuperTwisting", "sta", "sta"]
    assert {r["status"] for r in rows} == {"completed"}
    for cell in {r["cell_id"] for r in rows}:
        by_name, by_path = (
            {k: v for k, v in r.items() if k != "controller"} for r in rows if r["cell_id"] == cell
        )
        assert by_name == by_path
    assert len({r["position_rmse_after_settle"] for r in rows}) == 2  # the cells differ


@pytest.mark.slow
def test_the_example_passes_its_own_tests_once_installed(plugin_path: Path, tmp_path: Path):
    path = os.pathsep.join(p for p in (str(plugin_path), os.environ.get("PYTHONPATH")) if p)
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(EXAMPLE / "tests")],
        cwd=tmp_path,  # not the example's folder: its source must not shadow the installed copy
        env={**os.environ, "PYTHONPATH": path},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout[-3000:]


def readme_controller() -> str:
    """docs/controllers.md's "Bring your own controller" example module, as printed there."""
    text = (ROOT / "docs" / "controllers.md").read_text(encoding="utf-8")
    after = text[text.index("Save this as `my_pd.py`") :]
    return after[after.index("```python\n") + 10 : after.index("\n```\n")] + "\n"


@pytest.mark.slow
def test_the_readme_controller_runs_as_printed(tmp_path: Path):
    """docs/controllers.md's steps: my_pd.py on PYTHONPATH, ``type = "my_pd:PD"``, check, run."""
    (tmp_path / "my_pd.py").write_text(readme_controller(), encoding="utf-8")
    path = experiment(tmp_path, 1.0, 0.5, 'type = "my_pd:PD"\ngains = { Kp = 64.0, Kd = 16.0 }')
    done = omni_mj(tmp_path, "run", str(path), "--json", "--out", "r", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    runs = json.loads(done.stdout)["runs"]
    assert list(runs) == ["PD"] and runs["PD"]["status"] == "completed"
    path.write_text(path.read_text(encoding="utf-8").replace("Kp = 64.0", "Kp = -1"))
    done = omni_mj(tmp_path, "check", str(path), cwd=tmp_path)
    assert (done.returncode, done.stderr) == (
        2,
        "omni-mj: error: controllers[0].gains: PDGains.Kp must be a scalar or 3 finite numbers "
        "> 0, got -1\n",
    )


def test_a_name_that_is_no_controller_lists_the_names_and_the_module_form(tmp_path, capsys):
    path = experiment(tmp_path, 0.5, 0.25, 'type = "stb"')
    assert cli.main(["check", str(path)]) == 2
    assert capsys.readouterr().err == (
        "omni-mj: error: controllers[0].type must be one of "
        "['ctc', 'lqr', 'mpc', 'pid_ff', 'rbf_smc', 'spac', 'tsmc'] "
        "or 'package.module:Class', got 'stb'\n"
    )
