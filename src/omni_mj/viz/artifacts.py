"""What a run folder gets besides its data: the figures and the Rerun recording; and the live
stream of a run to a Rerun viewer while it goes.

:func:`omni_mj.experiment.pipeline.run_and_save` writes the data and calls the writers it is
given; this module makes them from the experiment's ``[outputs]`` table (or the CLI's flags), so
the experiment layer never imports the drawing code. Rerun is imported only when a recording is
written or a live stream opened.
"""

from __future__ import annotations

import urllib.parse
from collections.abc import Mapping, Sequence

from omni_mj.experiment.config import ExperimentConfig
from omni_mj.experiment.metrics import sliding_bound
from omni_mj.experiment.pipeline import Artifact
from omni_mj.experiment.runner import ExperimentResult
from omni_mj.experiment.storage import RunFolder
from omni_mj.experiment.trace import OnChunk
from omni_mj.viz import figures

__all__ = [
    "GRPC_SCHEMES",
    "artifacts",
    "grpc_url",
    "live_stream",
    "sliding_bounds",
    "write_figures",
    "write_recording",
]

GRPC_SCHEMES = ("rerun", "rerun+http", "rerun+https")
"""URL schemes of a Rerun viewer's gRPC endpoint (its path is always ``/proxy``)."""


def sliding_bounds(gains: Mapping[str, object]) -> dict[str, float]:
    """Per controller label, eq. (31)'s bound √(n / 2K_min) for the controllers that have a K
    (the gains are each controller's own dataclass)."""
    return {
        label: sliding_bound(K)
        for label, g in gains.items()
        if (K := getattr(g, "K", None)) is not None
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


def grpc_url(address: str) -> str:
    """The gRPC URL of a Rerun viewer given as ``PORT``, ``HOST:PORT`` or a URL.

    ``PORT`` means 127.0.0.1; a URL must have a scheme of :data:`GRPC_SCHEMES`, a host and the
    path ``/proxy`` (e.g. ``rerun+http://127.0.0.1:9876/proxy``, what ``rerun`` prints).

    Raises:
        ValueError: Anything else (the message says what is allowed).
    """
    allowed = f"PORT, HOST:PORT or rerun+http://HOST:PORT/proxy, got {address!r}"
    text = address.strip()
    if "://" not in text:
        host, _, port_text = text.rpartition(":")
        host = host.strip("[]") or "127.0.0.1"
        if not port_text.isdigit() or not 0 < int(port_text) < 65536 or not host:
            raise ValueError(f"expected {allowed} (ports 1–65535)")
        host = f"[{host}]" if ":" in host else host  # an IPv6 address
        return f"rerun+http://{host}:{int(port_text)}/proxy"
    parts = urllib.parse.urlsplit(text)
    try:
        port = parts.port
    except ValueError:
        port = -1
    if parts.scheme not in GRPC_SCHEMES or not parts.hostname or parts.path != "/proxy":
        raise ValueError(f"expected {allowed} (schemes {', '.join(GRPC_SCHEMES)}, path /proxy)")
    if port is not None and not 0 < port < 65536:
        raise ValueError(f"expected {allowed} (ports 1–65535)")
    return text


def live_stream(labels: Sequence[str], url: str | None = None) -> OnChunk:
    """An ``on_chunk`` for :func:`~omni_mj.experiment.pipeline.run_and_save` that streams each
    run to the Rerun viewer at ``url`` (from :func:`grpc_url`), or to a native viewer spawned
    on 127.0.0.1 if ``url`` is None (see :func:`omni_mj.viz.live.open_live`).

    Raises:
        ConfigError: No viewer to spawn (no display) or nothing listens at ``url``.
    """
    from omni_mj.viz import recording  # rerun is heavy: imported only when a stream is opened

    return recording.open_live(labels, url)
