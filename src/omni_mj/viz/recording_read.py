"""Read-back of the Rerun recordings written by :mod:`omni_mj.viz.recording`.

The entity layout is described in :mod:`omni_mj.viz.recording`. The few layout names both sides need
(``TIMELINE``, ``AXES``, ``controller_root``) are defined here, and the writer imports them, so
that this module never imports the writer: :mod:`omni_mj.viz.recording` re-exports the readers, and
either module can be imported first. Reading needs neither MuJoCo nor ``rerun_loader_mjcf``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr

__all__ = [
    "AXES",
    "TIMELINE",
    "controller_root",
    "path_part",
    "read_error_series",
    "read_scalar_series",
    "recorded_entity_paths",
]

TIMELINE = "sim_time"
"""The (duration) timeline everything is logged on."""
AXES = ("x", "y", "theta")
"""Components of the 3-vector series (``e``, ``s``, ``T``), one entity each."""


def controller_root(controller: str) -> str:
    """Entity path of a controller's subtree, e.g. ``"pid baseline"`` -> ``"/pid_baseline"``.

    Characters other than ``[A-Za-z0-9_-]`` become ``_``: plain names keep the loader's
    ``tf#/<entity path>`` frame ids free of escaping.
    """
    return "/" + path_part(controller)


def path_part(name: str) -> str:
    """``name`` made a plain entity-path part (no escaping needed)."""
    return re.sub(r"[^A-Za-z0-9_\-]", "_", name) or "_"


def read_scalar_series(
    path: str | os.PathLike[str], entity_path: str
) -> tuple[np.ndarray, np.ndarray]:
    """Read back the ``Scalars`` logged at one entity of a recording.

    Args:
        path: The ``.rrd`` file.
        entity_path: e.g. ``"/spac/series/e/x"`` (leading slash optional).

    Returns:
        ``(t, values)``: times [s] (n,) in increasing order and values (n,) for one scalar per
        step or (n, k) for k.

    Raises:
        KeyError: The recording has no scalars at ``entity_path``.
    """
    return _read_scalars(path, [entity_path])[0]


def read_error_series(
    path: str | os.PathLike[str], controller: str
) -> tuple[np.ndarray, np.ndarray]:
    """Read back the tracking error ``e = q_ref − q`` of one controller: ``(t (n,), e (n, 3))``."""
    base = f"{controller_root(controller)}/series/e"
    series = _read_scalars(path, [f"{base}/{axis}" for axis in AXES])
    return series[0][0], np.column_stack([values for _, values in series])


def _read_scalars(
    path: str | os.PathLike[str], entity_paths: Sequence[str]
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(t, values)`` of several Scalars entities, read through one local catalog server.

    ``rr.server.Server(datasets={name: [rrd]})``, then
    ``dataset.filter_contents(entities).reader(index="sim_time").to_arrow_table()``.
    """
    entities = ["/" + e.lstrip("/") for e in entity_paths]
    with rr.server.Server(host="127.0.0.1", datasets={"recording": [Path(path).resolve()]}) as srv:
        dataset = srv.client().get_dataset("recording").filter_contents(entities)
        table = dataset.reader(index=TIMELINE).to_arrow_table()
    t_all = table.column(TIMELINE).cast(pa.int64()).to_numpy()
    out = []
    for entity in entities:
        column = f"{entity}:Scalars:scalars"
        if column not in table.column_names:
            raise KeyError(f"no Scalars at {entity!r} in {path}")
        cells = table.column(column).combine_chunks()
        valid = cells.is_valid().to_numpy(zero_copy_only=False)
        cells, t_ns = cells.filter(pa.array(valid)), t_all[valid]
        widths = set(cells.value_lengths().to_numpy().tolist())
        if len(widths) > 1:
            raise ValueError(f"{entity!r}: the number of scalars per step varies: {widths}")
        order = np.argsort(t_ns, kind="stable")
        values = cells.flatten().to_numpy().reshape(len(t_ns), -1)[order]
        out.append((t_ns[order] * 1e-9, values[:, 0] if values.shape[1] == 1 else values))
    return out


def recorded_entity_paths(path: str | os.PathLike[str]) -> list[str]:
    """Entity paths that hold data in a recording (sorted, unique)."""
    with rr.server.Server(host="127.0.0.1", datasets={"recording": [Path(path).resolve()]}) as srv:
        schema = srv.client().get_dataset("recording").schema()
        return sorted({c.entity_path for c in schema.component_columns()})
