"""Sweeps: the process pool and Ray give the same table; reruns resume; bad input is one message.

The Ray test needs the optional dependency ``ray`` (``pip install 'omni_mj[ray]'``); it fails,
not skips, when ray is missing, so that CI always exercises the Ray backend.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from omni_mj.errors import ArgumentError, ConfigError
from omni_mj.experiment import config
from omni_mj.sweep import backends as sweep_backends
from omni_mj.sweep.run import TABLE_METRICS, load_sweep, parse_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "experiments" / "sweeps" / "smoke.toml"
BASE = str(ROOT / "experiments" / "paper_b_uncertain.toml")


@pytest.fixture(scope="module")
def pool_run(tmp_path_factory: pytest.TempPathFactory):
    """The smoke sweep (2 cells × 2 controllers × 2 s) on a process pool of 2 workers."""
    out = tmp_path_factory.mktemp("sweep") / "pool"
    sweep = load_sweep(SMOKE)
    return sweep, run_sweep(sweep, out, workers=2, backend="process")


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_pool_writes_table_cells_and_figures(pool_run) -> None:
    sweep, result = pool_run
    assert (result.computed, result.skipped) == (2, 0)
    rows = _rows(result.table)
    assert len(rows) == len(sweep.cells) * len(sweep.controllers) == 4
    assert list(rows[0]) == [
        "uncertainty",
        "seed",
        "controller",
        *TABLE_METRICS,
        "status",
        "cell_id",
    ]
    assert {(r["uncertainty"], r["controller"]) for r in rows} == {
        (u, c) for u in ("1.0", "1.5") for c in ("spac", "ctc")
    }
    assert all(r["status"] == "completed" for r in rows)
    assert all(float(r["position_rmse_after_settle"]) < 0.5 for r in rows)
    assert rows[0]["phi_hat_final"] != "" and rows[1]["phi_hat_final"] == ""  # spac has φ̂, ctc not
    assert sorted(p.name for p in (result.out / "cells").iterdir()) == sorted(
        f"{c.cell_id}.json" for c in sweep.cells
    )
    assert [p.name for p in result.figures] == ["position_rmse_after_settle__vs__uncertainty.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in result.figures)
    assert not list(result.out.rglob("*.tmp"))


def test_rerun_recomputes_only_the_missing_cell(pool_run, tmp_path: Path) -> None:
    sweep, first = pool_run
    out = tmp_path / "resumed"
    shutil.copytree(first.out, out)
    gone, kept = (out / "cells" / f"{c.cell_id}.json" for c in sweep.cells)
    gone.unlink()
    kept_mtime = kept.stat().st_mtime_ns
    computed: list[str] = []
    result = run_sweep(
        sweep, out, workers=1, progress=lambda i, n, rec: computed.append(rec["cell_id"])
    )
    assert computed == [sweep.cells[0].cell_id]
    assert (result.computed, result.skipped) == (1, 1)
    assert kept.stat().st_mtime_ns == kept_mtime
    assert gone.is_file()
    # Same config + seed ⇒ same metrics: the recomputed cell reproduces the table exactly.
    assert result.table.read_text() == first.table.read_text()


def test_stale_cell_file_is_recomputed(pool_run, tmp_path: Path, monkeypatch) -> None:
    """A cell file computed from another document (e.g. another duration) is not reused."""
    sweep, first = pool_run
    out = tmp_path / "stale"
    shutil.copytree(first.out, out)
    stale = out / "cells" / f"{sweep.cells[1].cell_id}.json"
    stale.write_text(stale.read_text().replace(sweep.cells[1].fingerprint, "0" * 16))
    calls: list[str] = []
    real = sweep_backends.run_cells

    def counted(tasks, nthread=1, on_record=None):  # type: ignore[no-untyped-def]
        calls.extend(task["cell_id"] for task in tasks)
        return real(tasks, nthread, on_record)

    monkeypatch.setattr(sweep_backends, "run_cells", counted)
    run_sweep(sweep, out, workers=1)
    assert calls == [sweep.cells[1].cell_id]
    assert (out / "table.csv").read_text() == first.table.read_text()


@pytest.mark.slow  # starts a local Ray instance
def test_ray_backend_gives_the_process_pool_table(pool_run, tmp_path: Path) -> None:
    import ray  # a missing ray fails this test on purpose (CI must have the 'ray' extra)

    sweep, pool = pool_run
    nodes: list[str] = []
    result = run_sweep(
        sweep, tmp_path / "ray", workers=2, backend="ray",
        progress=lambda i, n, rec: nodes.append(ray.util.get_node_ip_address()),
    )  # fmt: skip
    assert result.computed == 2
    assert nodes and set(nodes) <= {"127.0.0.1", "::1"}  # the local instance is loopback-only
    assert not ray.is_initialized()  # the instance the sweep started is stopped again
    assert result.table.read_text() == pool.table.read_text()


def _sweep_text(
    extra: str = "", axes: str = '[[axes]]\nfield = "uncertainty"\nvalues = [1.0]\n'
) -> str:
    """A sweep file on the paper_b experiment: top-level ``extra`` keys, then tables, then axes."""
    head = f'base = "{BASE}"\n{extra}' + ("" if "duration" in extra else "duration = 2.0\n")
    return head + "[override.metrics]\nsettle_time = 1.0\n" + axes


def _axis(field: str, values: str = "[1.0]", extra: str = "") -> str:
    return f'[[axes]]\nfield = "{field}"\nvalues = {values}\n{extra}'


@pytest.mark.parametrize(
    ("axes", "match"),
    [
        (_axis("plant.nonexistent"), r"axes\[0\]\.field 'plant\.nonexistent'.*unknown plant field"),
        (_axis("nothing.here"), r"axes\[0\]\.field 'nothing\.here' = 1\.0: .*unknown key"),
        (
            _axis("plant.payload_mass", "[1.0, -2.0]"),
            r"axes\[0\]\.field .* = -2\.0: plant\.payload",
        ),
        (_axis("uncertainty", "[]"), r"axes\[0\]\.values must be a non-empty list"),
        (_axis("uncertainty", extra='mode = "scale"\n'), r"axes\[0\]\.mode must be 'set'"),
        (_axis("plant.payload_mass", "[-1.0]", 'mode = "scale"'), r"axes\[0\]\.values\[0\]"),
        (_axis("disturbances.noise.q", extra='mode = "scale"'), r"axes\[0\].*mode 'scale' needs"),
        (_axis("plant..x"), r"axes\[0\]\.field: .*dotted path"),
        (_axis("seed", "[1]"), r"axes\[0\]\.field 'seed' cannot be swept"),
        (_axis("uncertainty", extra="step = 2\n"), r"axes\[0\]: unknown key 'step'"),
        (_axis("uncertainty") + _axis("plant.armature_scale"), r"axes\[1\] .* overlaps axes\[0\]"),
        ("", r"axes must be a non-empty list"),
    ],
)
def test_bad_axes_name_the_field(tmp_path: Path, axes: str, match: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(_sweep_text(axes=axes))
    with pytest.raises(ConfigError, match=match):
        load_sweep(path)


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ("seeds = 0\n", r"seeds must be a count ≥ 1"),
        ("seeds = -3\n", r"seeds must be a count ≥ 1"),
        ('seeds = "3"\n', r"seeds must be a count ≥ 1"),
        ("seeds = [1, 1]\n", r"seeds .* distinct"),
        ("seeds = [[1]]\n", r"seeds must be a count ≥ 1 or a list of distinct whole numbers"),
        ("seeds = 1180591620717411303424\n", r"seeds must be at most 100000 \(the cell limit\)"),
        (
            'controllers = ["spac", "lqr"]\n',
            r"controllers must be a non-empty list of distinct labels",
        ),
        ("duration = -1.0\n", r"duration must be a finite number > 0"),
        ("colour = 1\n", r"sweep: unknown key 'colour'"),
        ('figure_metrics = ["speed"]\n', r"figure_metrics must be a list from"),
    ],
)
def test_bad_sweep_keys_name_the_field(tmp_path: Path, extra: str, match: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(_sweep_text(extra=extra))
    with pytest.raises(ConfigError, match=match):
        load_sweep(path)


def test_a_sweep_beyond_the_cell_limit_is_refused_before_any_cell_is_built(tmp_path) -> None:
    path = tmp_path / "big.toml"
    axes = _axis("uncertainty", "[1.0, 1.5]") + _axis("plant.payload_mass", "[0.0, 1.0, 2.0]")
    path.write_text(_sweep_text(extra="seeds = 20000\n", axes=axes))
    with pytest.raises(ConfigError, match=r"^the sweep has 120000 cells \(2 × 3 axis values × "):
        load_sweep(path)


def test_bad_base_and_settings() -> None:
    with pytest.raises(ConfigError, match=r"base: cannot read experiment file"):
        parse_sweep({"base": "missing.toml", "axes": []}, "x.toml", ROOT)
    with pytest.raises(
        ConfigError, match=r"base experiment with the sweep's settings: metrics\.settle_time"
    ):
        parse_sweep({"base": BASE, "duration": 2.0, "axes": []}, "x.toml", ROOT)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"backend": "dask"}, r"^unknown backend 'dask'; backends: process, ray$"),
        ({"workers": 0}, r"^the worker count must be a whole number ≥ 1, got 0$"),
        ({"address": "127.0.0.1:6379"}, r"^a cluster address is only used by the ray backend"),
    ],
)
def test_bad_run_options_name_the_argument(tmp_path: Path, options: dict, match: str) -> None:
    with pytest.raises(ArgumentError, match=match) as exc:
        run_sweep(load_sweep(SMOKE), tmp_path, **options)
    assert exc.value.argument == next(iter(options))  # the CLI turns it into the flag
    assert not (tmp_path / "cells").exists()  # rejected before anything ran


def test_missing_ray_is_one_message(monkeypatch) -> None:
    import builtins

    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray":
            raise ImportError("No module named 'ray'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(
        ConfigError,
        match=r"^backend 'ray' needs the optional dependency: pip install 'omni_mj\[ray\]'$",
    ):
        sweep_backends.execute([{"cell_id": "x"}], print, backend="ray")


def test_cell_ids_are_stable_and_documents_complete() -> None:
    sweep = load_sweep(SMOKE)
    again = load_sweep(SMOKE)
    assert [c.cell_id for c in sweep.cells] == [c.cell_id for c in again.cells]
    assert len({c.cell_id for c in sweep.cells}) == len(sweep.cells)
    doc = sweep.cells[1].document
    assert {
        doc["plant"][k]
        for k in ("base_mass_scale", "wheel_mass_scale", "armature_scale", "axle_friction_scale")
    } == {1.5}
    assert doc["timing"]["duration"] == 2.0 and doc["outputs"]["record"] is False
    assert [c["type"] for c in doc["controllers"]] == ["spac", "ctc"]
    shipped = load_sweep(ROOT / "experiments" / "sweeps" / "uncertainty.toml")
    assert len(shipped.cells) == 15 and shipped.controllers == ("spac", "tsmc")


def test_seeds_without_noise_warn(tmp_path, capsys):
    """Seeds drive only the measurement noise: with none, several seeds are the same run."""
    from omni_mj import cli

    sweep_file = tmp_path / "quiet.toml"
    sweep_file.write_text(
        f'base = "{(cli.EXPERIMENTS_DIR / "paper_a_exact.toml").as_posix()}"\n'
        'seeds = 2\nduration = 0.2\ncontrollers = ["ctc"]\n'
        "[override.metrics]\nsettle_time = 0.1\n"
        '[[axes]]\nfield = "plant.payload_mass"\nvalues = [0.0]\n'
    )
    code = cli.main(["sweep", str(sweep_file), "--out", str(tmp_path / "out"), "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 0
    assert "every seed gives the same numbers" in err


def test_axes_address_the_nested_tables_by_their_dotted_paths(tmp_path: Path) -> None:
    axes = _axis("initial.q", "[[0.5, 0.5, 0.5], [0.2, -0.1, 0.0]]") + _axis(
        "metrics.slip_threshold", "[0.01, 0.05]"
    )
    path = tmp_path / "nested.toml"
    path.write_text(_sweep_text(axes=axes))
    sweep = load_sweep(path)
    parsed = [config.parse(c.document) for c in sweep.cells]
    assert {(p.initial.q, p.metrics.slip_threshold) for p in parsed} == {
        (q, s) for q in ((0.5, 0.5, 0.5), (0.2, -0.1, 0.0)) for s in (0.01, 0.05)
    }
    assert {p.metrics.settle_time for p in parsed} == {1.0}  # from the sweep's [override]
    assert not any(p.outputs.record or p.outputs.figures for p in parsed)  # cells record nothing


def test_cells_batched_together_give_the_pool_table(pool_run, tmp_path: Path) -> None:
    """Both cells in one mujoco.batch.Batch (in this process) or one cell per pool worker: the
    same numbers, bit for bit (a cell's result does not depend on how work was scheduled)."""
    sweep, pool = pool_run
    batched = run_sweep(sweep, tmp_path / "batched", workers=1, batch=2)
    assert batched.table.read_text() == pool.table.read_text()
    for cell in sweep.cells:
        a = json.loads((pool.out / "cells" / f"{cell.cell_id}.json").read_text())
        b = json.loads((batched.out / "cells" / f"{cell.cell_id}.json").read_text())
        assert json.dumps(a["runs"]) == json.dumps(b["runs"]) and a["status"] == b["status"]


def test_batch_size_is_validated(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="the batch size must be a whole number ≥ 1, got 0"):
        run_sweep(load_sweep(SMOKE), tmp_path / "x", batch=0)


@pytest.mark.slow
def test_an_ode_cell_runs_alone_and_the_others_batched() -> None:
    """An ode plant writes mjData itself (no mujoco.batch): its cell runs alone, the MuJoCo
    cells around it share a batch; every record equals the cell run alone."""
    import tomllib

    source = Path(__file__).resolve().parents[2] / "experiments" / "paper_a_exact.toml"
    base = tomllib.loads(source.read_text(encoding="utf-8"))
    base["timing"]["duration"], base["metrics"] = 0.4, {"settle_time": 0.2}
    base["controllers"] = [c for c in base["controllers"] if c["type"] in ("spac", "ctc")]
    ode = {**base, "plant": {**base.get("plant", {}), "backend": "ode"}}
    tasks = [
        {"cell_id": f"c{i}", "fingerprint": "f", "seed": 0, "axes": {}, "document": d,
         "source": str(source)}
        for i, d in enumerate([base, ode, base])
    ]  # fmt: skip
    together = sweep_backends.run_cells(tasks)
    for task, record in zip(tasks, together, strict=True):
        alone = sweep_backends.run_cell(task)
        same = json.dumps(record["runs"], sort_keys=True) == json.dumps(
            alone["runs"], sort_keys=True
        )
        assert same and record["status"] == alone["status"]  # (as text: NaN equals NaN)
    assert {r["status"] for r in together} == {"completed"}


def test_cells_that_differ_in_seed_and_start_share_one_setup(monkeypatch) -> None:
    """A map's seeds: the plant, reference and gains are prepared once for the cells that
    differ only in seed and start pose, and each cell's record is still the one it gives
    alone (its own seed's noise, its own start)."""
    import tomllib

    from omni_mj.experiment import runner

    source = ROOT / "experiments" / "paper_b_uncertain.toml"
    base = tomllib.loads(source.read_text(encoding="utf-8"))
    base["timing"]["duration"], base["metrics"] = 0.3, {"settle_time": 0.1}
    base["controllers"] = [c for c in base["controllers"] if c["type"] in ("spac", "tsmc")]
    base["disturbances"] = {"noise": {"q": [0.001, 0.001, 0.001]}}
    documents = [
        {**base, "seed": seed, "initial": {"q": [0.5 + 0.01 * seed, 0.5, 0.5]}}
        for seed in (1, 2, 3)
    ]
    tasks = [
        {"cell_id": f"c{i}", "fingerprint": "f", "seed": d["seed"], "axes": {}, "document": d,
         "source": str(source)}
        for i, d in enumerate(documents)
    ]  # fmt: skip
    prepared = []
    real = runner.prepare
    monkeypatch.setattr(runner, "prepare", lambda cfg: prepared.append(cfg) or real(cfg))
    together = sweep_backends.run_cells(tasks)
    assert len(prepared) == 1
    records = [json.dumps(r["runs"], sort_keys=True) for r in together]
    assert len(set(records)) == 3  # three seeds, three starts: three different cells
    for task, record in zip(tasks, records, strict=True):
        assert record == json.dumps(sweep_backends.run_cell(task)["runs"], sort_keys=True)


def test_setups_made_on_threads_are_the_setups_made_one_by_one() -> None:
    """Cells of distinct setups (three payloads) have them made on the batch's threads; each
    cell's record is the one a single thread gives."""
    import tomllib

    source = ROOT / "experiments" / "paper_a_exact.toml"
    base = tomllib.loads(source.read_text(encoding="utf-8"))
    base["timing"]["duration"], base["metrics"] = 0.3, {"settle_time": 0.1}
    base["controllers"] = [c for c in base["controllers"] if c["type"] in ("spac", "tsmc")]
    documents = [
        {**base, "plant": {**base.get("plant", {}), "payload_mass": mass}}
        for mass in (0.0, 0.5, 1.0)
    ]
    tasks = [
        {"cell_id": f"c{i}", "fingerprint": "f", "seed": 0, "axes": {}, "document": d,
         "source": str(source)}
        for i, d in enumerate(documents)
    ]  # fmt: skip
    one, two = (sweep_backends.run_cells(tasks, nthread=n) for n in (1, 2))
    runs = [[json.dumps(r["runs"], sort_keys=True) for r in records] for records in (one, two)]
    assert runs[0] == runs[1]
    assert len(set(runs[0])) == 3  # three plants, three different cells
    assert all(r["status"] == "completed" for r in two)
