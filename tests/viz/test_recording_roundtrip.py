"""A real run's recording read back: position RMSE from the logged e equals metrics.json."""

from __future__ import annotations

import numpy as np
import pytest

from omni_mj.experiment import config, pipeline, storage
from omni_mj.viz import recording
from omni_mj.viz.artifacts import write_figures, write_recording

EXPERIMENT = """
name = "rec"
seed = 3
[reference]
kind = "circle"
radius = 1.0
rate = 0.5
[initial]
q = [1.0, 0.1, 0.0]
[timing]
control_period = 0.002
duration = 2.0
[metrics]
settle_time = 1.0
[[controllers]]
type = "spac"
[[controllers]]
type = "ctc"
"""


@pytest.mark.slow  # a run with figures and a recording
def test_rmse_from_recording_matches_metrics(tmp_path):
    path = tmp_path / "rec.toml"
    path.write_text(EXPERIMENT)
    cfg = config.load(path)
    folder = pipeline.run_and_save(
        cfg, tmp_path / "run", artifacts=[write_figures, write_recording]
    ).folder
    rrd = folder / "recording.rrd"
    assert rrd.is_file()
    metrics = storage.read_json(folder / "metrics.json")
    entities = recording.recorded_entity_paths(rrd)
    for label in ("spac", "ctc"):
        t, e = recording.read_error_series(rrd, label)
        assert len(t) == 1000
        rmse = float(np.sqrt(np.mean(np.sum(e[:, :2] ** 2, axis=1))))
        assert abs(rmse - metrics[label]["position_rmse"]) < 1e-6
        assert any(p.startswith(f"/{label}/robot") for p in entities)
    assert sorted(p.name for p in (folder / "figures").iterdir()) == [
        "errors.png",
        "generalized_forces.png",
        "paths.png",
        "sliding.png",
        "voltages.png",
    ]
    assert storage.read_json(folder / "status.json")["status"] == "complete"
