"""What a run folder gets besides its data: the figures and the Rerun recording.

:func:`omni_mj.experiment.pipeline.run_and_save` writes the data and calls the writers it is
given; this module makes them from the experiment's ``[outputs]`` table (or the CLI's flags), so
the experiment layer never imports the drawing code.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from omni_mj.experiment.config import ExperimentConfig
from omni_mj.experiment.metrics import sliding_bound
from omni_mj.experiment.pipeline import Artifact
from omni_mj.experiment.runner import ExperimentResult
from omni_mj.experiment.storage import RunFolder
from omni_mj.viz import figures

__all__ = ["artifacts", "sliding_bounds", "write_figures", "write_recording"]


def sliding_bounds(gains: Mapping[str, Any]) -> dict[str, float]:
    """Per controller label, eq. (31)'s bound √(n / 2K_min) for the controllers that have a K."""
    return {
        label: sliding_bound(g.K) for label, g in gains.items() if getattr(g, "K", None) is not None
    }


def write_figures(result: ExperimentResult, folder: RunFolder) -> None:
    """Every static figure of the experiment into ``figures/``."""
    figures.make_all(
        result.runs,
        folder.file("figures"),
        vs=result.config.plant.supply_voltage,
        s_bounds=sliding_bounds(result.prepared.gains),
        settle_time=result.config.metrics.settle_time,
        params=result.plant_params,
    )


def write_recording(result: ExperimentResult, folder: RunFolder) -> None:
    """The Rerun recording ``recording.rrd`` (3D playback and every time series)."""
    from omni_mj.viz import recording  # rerun is heavy: imported only when a recording is made

    recording.write_recording(folder.file("recording.rrd"), result.model, result.runs)


def artifacts(
    cfg: ExperimentConfig, *, record: bool | None = None, figures: bool | None = None
) -> list[Artifact]:
    """The writers ``cfg``'s ``[outputs]`` asks for; ``record``/``figures`` override it."""
    record = cfg.outputs.record if record is None else record
    figures = cfg.outputs.figures if figures is None else figures
    return [w for w, on in ((write_figures, figures), (write_recording, record)) if on]
