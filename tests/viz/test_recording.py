"""Tests of the Rerun recording layer: write a recording of two runs, read it back."""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import rerun as rr

from omni_mj.experiment.results import RunResult
from omni_mj.viz.recording import (
    controller_root,
    read_error_series,
    read_scalar_series,
    recorded_entity_paths,
    viewer_command,
    write_recording,
)

_TINY_MJCF = """
<mujoco model="tiny">
  <worldbody>
    <geom name="floor" type="plane" size="3 3 0.1" rgba="0.8 0.8 0.8 1"/>
    <body name="base" pos="0 0 0.1">
      <freejoint/>
      <geom type="box" size="0.2 0.15 0.05" rgba="0.2 0.4 0.8 1"/>
      <body name="wheel" pos="0.2 0 0">
        <joint name="spin" type="hinge" axis="1 0 0"/>
        <geom type="cylinder" size="0.05 0.02" euler="0 90 0" rgba="0.1 0.1 0.1 1"/>
        <geom type="sphere" size="0.01" pos="0 0.05 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
DT = 1e-3
N = 2000


@pytest.fixture(scope="module")
def model_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("model") / "tiny.xml"
    path.write_text(_TINY_MJCF)
    return path


def _synthetic_run(controller: str, scale: float, with_spac: bool) -> RunResult:
    """A circle reference tracked with an analytic error e(t)."""
    t = np.arange(N) * DT
    q_ref = np.column_stack([np.cos(t), np.sin(t), t + np.pi / 2])
    decay = np.exp(-t)
    e = scale * np.column_stack(
        [0.1 * decay * np.sin(3 * t), 0.05 * decay * np.cos(2 * t), 0.02 * np.sin(t)]
    )
    q = q_ref - e
    frames = np.arange(0, N, 10)  # qpos decimated to 100 Hz, as the runner does
    qpos = np.zeros((len(frames), 8))
    qpos[:, 0:2], qpos[:, 2] = q[frames, :2], 0.1
    qpos[:, 3], qpos[:, 6] = np.cos(q[frames, 2] / 2), np.sin(q[frames, 2] / 2)
    qpos[:, 7] = 5.0 * t[frames]
    wheels = np.column_stack([np.sin(t + k) for k in range(4)])
    diagnostics = {"s": 2.0 * e, "T": 3.0 * e, "saturated": wheels > 0.9, "gain": 1.0 + t}
    if with_spac:
        diagnostics["phi_hat"] = 0.5 * t
    zeros3 = np.zeros((N, 3))
    return RunResult(
        controller=controller,
        t=t,
        q=q,
        qdot=zeros3,
        q_ref=q_ref,
        qdot_ref=zeros3,
        qddot_ref=zeros3,
        wheel_speed=wheels,
        voltage=12.0 * wheels,
        torque=wheels,
        current=wheels,
        slip=0.01 * wheels,
        qpos=qpos,
        qpos_t=t[frames],
        diagnostics=diagnostics,
        compute_us=np.ones(N),
        control_period=DT,
        wheel_contact=(wheels > -0.95).astype(float),  # a wheel off now and then
        tilt=0.01 * np.abs(np.sin(t)),
    )


@pytest.fixture(scope="module")
def recording(model_path: Path, tmp_path_factory: pytest.TempPathFactory):
    results = [_synthetic_run("spac", 1.0, True), _synthetic_run("pid baseline", 2.5, False)]
    out = tmp_path_factory.mktemp("rec") / "experiment.rrd"
    written = write_recording(out, model_path, results)
    return written, results


def _position_rmse(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2)))


def test_file_written_atomically(recording) -> None:
    path, _ = recording
    assert path.is_file() and path.stat().st_size > 0
    assert sorted(p.name for p in path.parent.iterdir()) == ["experiment.rrd"]


def test_error_series_round_trip(recording) -> None:
    path, results = recording
    for r in results:
        t, e = read_error_series(path, r.controller)
        assert e.shape == (N, 3)
        np.testing.assert_allclose(t, r.t, atol=1e-9)
        assert abs(_position_rmse(e) - _position_rmse(r.e)) < 1e-6
        np.testing.assert_allclose(e, r.e, rtol=0, atol=1e-12)


def test_wheel_and_diagnostic_series(recording) -> None:
    path, results = recording
    t, v = read_scalar_series(path, "/spac/series/voltage")
    assert v.shape == (N, 4) and np.all(np.diff(t) > 0)
    np.testing.assert_allclose(v, results[0].voltage)
    _, sat = read_scalar_series(path, "spac/series/saturated")
    np.testing.assert_array_equal(sat, results[0].diagnostics["saturated"].astype(float))
    _, phi = read_scalar_series(path, "/spac/series/phi_hat")
    np.testing.assert_allclose(phi, results[0].diagnostics["phi_hat"])
    with pytest.raises(KeyError):
        read_scalar_series(path, f"{controller_root('pid baseline')}/series/phi_hat")


def test_contact_series_one_plot_each(recording) -> None:
    path, results = recording
    _, down = read_scalar_series(path, "/spac/series/wheels_down")
    np.testing.assert_array_equal(down, results[0].wheels_down)
    assert down.min() == 3 and down.max() == 4
    _, tilt = read_scalar_series(path, "/spac/series/tilt_deg")
    np.testing.assert_allclose(tilt, np.degrees(results[0].tilt), rtol=1e-12)


def test_plots_draw_the_min_max_envelope(recording) -> None:
    """A plot must not average a ±24 V bang-bang voltage into a calm line near 0 V."""
    path, _ = recording
    entities = ["/spac/series/voltage", "/spac/series/e/x", "/spac/series/phi_hat"]
    with rr.server.Server(host="127.0.0.1", datasets={"recording": [path.resolve()]}) as srv:
        dataset = srv.client().get_dataset("recording").filter_contents(entities)
        table = dataset.reader(index="sim_time").to_arrow_table()
    for entity in entities:
        column = table.column(f"{entity}:SeriesLines:aggregation_policy").combine_chunks()
        policies = set(column.drop_null().flatten().to_pylist())
        assert policies == {rr.components.AggregationPolicy.MinMax.value}, (entity, policies)


def test_entities_for_both_controllers(recording) -> None:
    path, _ = recording
    entities = recorded_entity_paths(path)
    assert controller_root("pid baseline") == "/pid_baseline"
    for root in ("/spac", "/pid_baseline"):
        assert f"{root}/robot/bodies/base" in entities
        assert f"{root}/robot/bodies/wheel" in entities
        assert any(p.startswith(f"{root}/robot/visual_geometries/") for p in entities)
        for suffix in ("paths/reference", "paths/actual", "series/e/x", "series/s/theta",
                       "series/T/y", "series/slip", "series/diag/gain"):  # fmt: skip
            assert f"{root}/{suffix}" in entities
    assert "/spac/series/phi_hat" in entities


def test_rejects_mismatched_qpos(model_path: Path, tmp_path: Path) -> None:
    run = _synthetic_run("bad", 1.0, False)
    run.qpos = run.qpos[:, :5]
    with pytest.raises(ValueError, match="qpos"):
        write_recording(tmp_path / "bad.rrd", mujoco.MjModel.from_xml_path(str(model_path)), [run])
    assert list(tmp_path.iterdir()) == []


def test_viewer_command(tmp_path: Path) -> None:
    rrd = tmp_path / "x.rrd"
    native, web = viewer_command(rrd), viewer_command(rrd, web=True, port=9191)
    assert Path(native[0]).name.lower().startswith("rerun") or native[0] == sys.executable
    local = [str(rrd.resolve()), "--bind", "127.0.0.1"]  # never listens on other interfaces
    assert native[-4:] == [*local, "--new"]
    # the web viewer on the port asked for; its gRPC data port any free one if 9876 is taken
    assert web[-8:] == [*local, "--serve-web", "--web-viewer-port", "9191", "--port", "auto"]


SCENE = Path(__file__).resolve().parents[2] / "models" / "omni4" / "scene.xml"


def test_robot_scene_loads(tmp_path: Path) -> None:
    """rerun-loader-mjcf handles every geom of the robot model (it rejects hfield/SDF geoms)."""
    model = mujoco.MjModel.from_xml_path(str(SCENE))
    run = _synthetic_run("spac", 1.0, True)
    run.qpos = np.tile(model.qpos0, (len(run.qpos_t), 1))
    path = write_recording(tmp_path / "omni4.rrd", model, [run])
    entities = recorded_entity_paths(path)
    for body_id in range(model.nbody):
        name = model.body(body_id).name or f"body_{body_id}"
        assert f"/spac/robot/bodies/{name}" in entities


def test_poses_decimated(recording) -> None:
    """qpos rows at 100 Hz are logged at ~POSE_RATE_HZ (every 3rd row), ending on the last row."""
    path, results = recording
    entity = "/spac/robot/bodies/base"
    with rr.server.Server(host="127.0.0.1", datasets={"d": [path]}) as server:
        dataset = server.client().get_dataset("d").filter_contents([entity])
        table = dataset.reader(index="sim_time").to_arrow_table()
    column = table.column(f"{entity}:Transform3D:translation").combine_chunks()
    t_ns = table.column("sim_time").cast("int64").to_numpy()[column.is_valid().to_numpy(False)]
    expected = results[0].qpos_t[np.r_[0 : len(results[0].qpos_t) : 3, -1]]
    np.testing.assert_allclose(np.unique(t_ns) * 1e-9, np.unique(expected), atol=1e-9)
