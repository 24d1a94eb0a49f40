"""Sweep files: a base experiment, axes and seeds, parsed into a grid of validated cells.

A sweep file (TOML) names a base experiment and the axes to vary::

    name = "uncertainty"                 # optional (default: the file's stem)
    description = "..."                  # optional: what ``omni-mj experiments`` shows
    base = "../paper_b_uncertain.toml"   # relative to the sweep file
    seeds = 3                            # seeds 0, 1, 2 (or a list: [0, 7, 42])
    duration = 10.0                      # optional: timing.duration of every cell
    controllers = ["spac", "tsmc"]       # optional: keep only these controller labels
    figure_metrics = ["position_rmse_after_settle"]   # optional: one figure per axis × metric

    [override]                           # optional: merged into the base document
    disturbances.noise.q = [0.001, 0.001, 0.002]

    [[axes]]
    field = "uncertainty"                # plant.{base_mass,wheel_mass,armature,axle_friction}_scale
    values = [1.0, 1.5, 2.0]             # mode = "set" | "scale"; name = table column (optional)

    [scatter]                            # optional: drawn per seed (see Scatter)
    pose = [0.1, 0.1, 0.1]               # ± m, m, rad added to initial.q
    params = 0.05                        # ± fraction: each of the four plant scales × (1 + u)

An axis ``field`` is a dotted path into the experiment document (``plant.payload_mass``,
``disturbances.forces[0].value``) or ``uncertainty`` (the paper's F → kF). With ``mode =
"scale"`` each value multiplies the base value (a number or a list of numbers, e.g. the noise
``disturbances.noise.q``) instead of replacing it; ``name`` sets the table column (default: the
field). The grid is the cartesian product of the axes × the seeds.

A cell's document is built in this order: the base file, ``[override]`` merged in (tables merge,
other values replace), ``duration``, the kept ``controllers``, outputs off (cells record
nothing), then the axis values, then the seed's ``[scatter]`` (:class:`Scatter`), then
``seed``. Every cell is validated by
:func:`omni_mj.experiment.config.parse` before anything runs; an error names the sweep field
(``axes[1].field 'plant.payload_mass' = -1.0: plant.payload_mass must be ...``).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import re
from pathlib import Path
from typing import Any, Literal, get_args

from omni_mj import checks
from omni_mj.errors import ConfigError
from omni_mj.experiment import config
from omni_mj.experiment.metrics import metric_names
from omni_mj.experiment.tables import Table, read_toml
from omni_mj.sweep.scatter import UNCERTAINTY_FIELDS, Scatter, scatter_from_table

SWEEP_KEYS = (
    *("axes", "base", "controllers", "description", "duration"),
    *("figure_metrics", "name", "override", "scatter", "seeds"),
)
"""The keys of a sweep file."""


Task = dict[str, Any]
"""A cell as plain data, for :func:`omni_mj.sweep.cells.run_cell`: ``cell_id``,
``fingerprint``, ``seed``, ``axes``, ``document`` (the parsed experiment file) and ``source``
(a dict, not a TypedDict: the claim map's tools build partial ones to key an experiment)."""

TABLE_METRICS = metric_names(
    (
        "position_rmse_after_settle",
        "position_max_error_after_settle",
        "heading_rmse_after_settle",
        "saturation_fraction",
        "chattering_v_per_s",
        "control_effort_v2s",
        "s_norm_max_after_settle",
        "phi_hat_final",
    ),
    field="TABLE_METRICS",
)
"""Metric columns of ``table.csv`` (and the metrics a figure may show): :class:`RunMetrics`
fields."""
TABLE_UNITS = {
    "position_rmse_after_settle": "m",
    "position_max_error_after_settle": "m",
    "heading_rmse_after_settle": "rad",
    "saturation_fraction": "fraction of wheel-steps",
    "chattering_v_per_s": "V/s",
    "control_effort_v2s": "V² s",
    "s_norm_max_after_settle": "m/s on x, y; rad/s on θ",
    "phi_hat_final": "N·s/m on x, y; N·m·s/rad on θ",
}
"""The unit of each :data:`TABLE_METRICS` column, for the figures' axis labels."""
MAX_CELLS = 100_000
"""Most cells (grid points × seeds) a sweep may have; each is validated before anything runs."""
AxisMode = Literal["set", "scale"]
"""How an axis writes its values: as they are, or as factors on the base experiment's value."""
AXIS_MODES: tuple[AxisMode, ...] = get_args(AxisMode)
_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?")


@dataclasses.dataclass(frozen=True)
class Axis:
    """One swept field: its table column ``name``, dotted ``field``, ``mode`` and ``values``."""

    name: str
    field: str
    mode: AxisMode
    values: tuple[Any, ...]

    def paths(self) -> list[list[str | int]]:
        """The document paths this axis writes."""
        if self.field == "uncertainty":
            return [["plant", f] for f in UNCERTAINTY_FIELDS]
        parts: list[str | int] = []
        for seg in self.field.split("."):
            m = _SEGMENT.fullmatch(seg)
            if m is None:
                raise ConfigError(
                    f"a field must be 'uncertainty' or a dotted path like 'plant.payload_mass' or "
                    f"'disturbances.forces[0].value', got {self.field!r}"
                )
            parts += [m[1]] if m[2] is None else [m[1], int(m[2])]
        return [parts]

    def apply(self, doc: dict[str, Any], value: Any) -> None:
        """Write ``value`` (or base × ``value`` in scale mode) into the document ``doc``."""
        for path in self.paths():
            _assign(doc, path, value if self.mode == "set" else lambda old: _scaled(old, value))


@dataclasses.dataclass(frozen=True)
class Cell:
    """One grid point × seed: the experiment ``document`` it runs, and its stable id."""

    cell_id: str
    seed: int
    index: tuple[int, ...]
    axes: dict[str, Any]
    document: dict[str, Any]

    @property
    def fingerprint(self) -> str:
        """Hash of the whole document: a cell file with another fingerprint is stale."""
        return _hash(self.document)


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A parsed sweep file: the axes, seeds, kept controllers and every (validated) cell."""

    name: str
    source: str
    base: Path
    axes: tuple[Axis, ...]
    seeds: tuple[int, ...]
    controllers: tuple[str, ...]
    figure_metrics: tuple[str, ...]
    cells: tuple[Cell, ...]
    scatter: Scatter | None = None

    def tasks(self, cells: list[Cell] | None = None) -> list[Task]:
        """Plain-data tasks for :func:`omni_mj.sweep.cells.run_cell`."""
        return [
            {"cell_id": c.cell_id, "fingerprint": c.fingerprint, "seed": c.seed, "axes": c.axes,
             "document": c.document, "source": f"{self.source} cell {c.cell_id}"}
            for c in (self.cells if cells is None else cells)
        ]  # fmt: skip


def _hash(data: object) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _assign(doc: dict[str, Any], path: list[str | int], value: Any) -> None:
    """Set ``doc[path]`` (tables created on the way); a callable ``value`` maps the old value."""
    node: Any = doc
    for depth, key in enumerate(path):
        where = ".".join(map(str, path[:depth])) or "the experiment"
        if isinstance(key, int):
            if not isinstance(node, list) or key >= len(node):
                raise ConfigError(f"{where} has no element [{key}] in the base experiment")
        elif not isinstance(node, dict):
            raise ConfigError(f"{where} is not a table in the base experiment")
        if depth == len(path) - 1:
            old = node[key] if isinstance(key, int) or key in node else None
            node[key] = value(old) if callable(value) else copy.deepcopy(value)
        elif isinstance(key, str) and key not in node:
            node = node.setdefault(key, {})
        else:
            node = node[key]


def _scaled(old: Any, k: float) -> Any:
    if isinstance(old, (int, float)) and not isinstance(old, bool):
        return old * k
    if isinstance(old, list) and old and all(isinstance(v, (int, float)) for v in old):
        return [v * k for v in old]
    raise ConfigError(
        f"mode 'scale' needs a number or list of numbers in the base experiment, found {old!r}; "
        "set it in the base file or [override], or use mode = 'set'"
    )


def _merge(doc: dict[str, Any], extra: dict[str, Any]) -> None:
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(doc.get(key), dict):
            _merge(doc[key], value)
        else:
            doc[key] = copy.deepcopy(value)


def _axes(value: object) -> tuple[Axis, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError("axes must be a non-empty list of [[axes]] tables with field and values")
    out: list[Axis] = []
    for i, item in enumerate(value):
        t = Table(item, f"axes[{i}]")
        field, values = t.get("field"), t.get("values")
        mode = t.choice("mode", "set", AXIS_MODES)
        name = t.get("name", field)
        t.finish(["field", "mode", "name", "values"])
        if not isinstance(field, str) or not field:
            raise ConfigError(
                f"axes[{i}].field must be 'uncertainty' or a dotted path, got {field!r}"
            )
        if field == "seed":
            raise ConfigError(f"axes[{i}].field 'seed' cannot be swept; use seeds = N")
        if field == "uncertainty" and mode != "set":
            raise ConfigError(f"axes[{i}].mode must be 'set' for field 'uncertainty', got {mode!r}")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"axes[{i}].values must be a non-empty list, got {values!r}")
        if mode == "scale":
            for j, v in enumerate(values):
                checks.nonnegative(f"axes[{i}].values[{j}]", v)
        if (
            not isinstance(name, str)
            or not name
            or name in ("seed", "controller", "status", "cell_id")
        ):
            raise ConfigError(
                f"axes[{i}].name must be a string other than seed/controller/status/cell_id"
            )
        axis = Axis(name, field, mode, tuple(values))
        try:
            mine = axis.paths()
        except ConfigError as exc:
            raise ConfigError(f"axes[{i}].field: {exc}") from None
        for j, other in enumerate(out):
            clash = any(p[: len(q)] == q[: len(p)] for p in mine for q in other.paths())
            if clash or other.name == name:
                raise ConfigError(f"axes[{i}] ({field!r}) overlaps axes[{j}] ({other.field!r})")
        out.append(axis)
    return tuple(out)


def _seeds(value: object) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= MAX_CELLS:
        return tuple(range(value))
    if (
        isinstance(value, list) and value
        and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value)
        and len(set(value)) == len(value)
    ):  # fmt: skip
        return tuple(value)
    if isinstance(value, int) and not isinstance(value, bool) and value > MAX_CELLS:
        raise ConfigError(f"seeds must be at most {MAX_CELLS} (the cell limit), got {value}")
    raise ConfigError(
        f"seeds must be a count ≥ 1 or a list of distinct whole numbers ≥ 0, got {value!r}"
    )


def _base_document(root: Table, base_dir: Path) -> tuple[Path, dict[str, Any]]:
    """The base experiment's document with the sweep's ``[override]`` merged in, its
    ``duration`` and the outputs off."""
    base_file = root.get("base")
    if not isinstance(base_file, str) or not base_file:
        raise ConfigError(f"base must be the path of an experiment file, got {base_file!r}")
    base_path = (base_dir / base_file).resolve()
    try:
        doc = read_toml(base_path, "experiment file")
    except ConfigError as exc:
        raise ConfigError(f"base: {exc}") from None
    override = root.get("override", {})
    if not isinstance(override, dict):
        raise ConfigError(f"override must be a table, got {override!r}")
    _merge(doc, override)
    if root.has("duration"):
        doc.setdefault("timing", {})["duration"] = checks.positive("duration", root.get("duration"))
    doc["outputs"] = {**doc.get("outputs", {}), "record": False, "figures": False}
    return base_path, doc


def _keep_controllers(keep: object, doc: dict[str, Any], base_path: Path) -> tuple[str, ...]:
    """Validate the base with the sweep's settings; keep only the ``controllers`` labels."""
    try:
        base_cfg = config.parse(doc, str(base_path))
    except ConfigError as exc:
        raise ConfigError(f"base experiment with the sweep's settings: {exc}") from None
    labels = [c.label for c in base_cfg.controllers]
    keep = labels if keep is None else keep
    if (
        not isinstance(keep, list)
        or not keep
        or any(k not in labels for k in keep)
        or len(set(keep)) != len(keep)
    ):
        raise ConfigError(
            f"controllers must be a non-empty list of distinct labels from {labels}, got {keep!r}"
        )
    doc["controllers"] = [
        c for c, label in zip(doc["controllers"], labels, strict=True) if label in keep
    ]
    return tuple(keep)


def _figure_metrics(value: object) -> tuple[str, ...]:
    if not isinstance(value, list) or any(m not in TABLE_METRICS for m in value):
        raise ConfigError(
            f"figure_metrics must be a list from {list(TABLE_METRICS)}, got {value!r}"
        )
    return tuple(value)


def _check_size(axes: tuple[Axis, ...], seeds: tuple[int, ...]) -> None:
    n_cells = math.prod(len(a.values) for a in axes) * len(seeds)
    if n_cells > MAX_CELLS:
        shape = " × ".join(str(len(a.values)) for a in axes)
        raise ConfigError(
            f"the sweep has {n_cells} cells ({shape} axis values × {len(seeds)} seeds), more than "
            f"the limit of {MAX_CELLS}; use fewer values or seeds, or split it into several sweeps"
        )


def _check_each_value(axes: tuple[Axis, ...], doc: dict[str, Any], source: str) -> None:
    """Each axis value alone on the base, so that an error names the axis and the value."""
    for i, axis in enumerate(axes):
        for value in axis.values:
            trial = copy.deepcopy(doc)
            try:
                axis.apply(trial, value)
                config.parse(trial, source)
            except ConfigError as exc:
                raise ConfigError(f"axes[{i}].field {axis.field!r} = {value!r}: {exc}") from None


def _cells(
    axes: tuple[Axis, ...],
    seeds: tuple[int, ...],
    doc: dict[str, Any],
    source: str,
    scatter: Scatter | None = None,
) -> tuple[Cell, ...]:
    """Every grid point × seed, each document validated."""
    cells = []
    for index in itertools.product(*(range(len(a.values)) for a in axes)):
        values = {a.name: a.values[j] for a, j in zip(axes, index, strict=True)}
        for seed in seeds:
            cell_doc = copy.deepcopy(doc)
            for axis, j in zip(axes, index, strict=True):
                axis.apply(cell_doc, axis.values[j])
            if scatter is not None:
                scatter.apply(cell_doc, seed)
            cell_doc["seed"] = seed
            try:
                config.parse(cell_doc, source)
            except ConfigError as exc:
                raise ConfigError(f"cell {values} seed {seed}: {exc}") from None
            key = sorted([a.field, a.mode, a.values[j]] for a, j in zip(axes, index, strict=True))
            cell_id = _hash({"overrides": key, "seed": seed})
            cells.append(Cell(cell_id, seed, index, values, cell_doc))
    return tuple(cells)


def parse_sweep(data: dict[str, Any], source: str, base_dir: Path) -> Sweep:
    """Validate a sweep document and every cell it makes. Raises ConfigError naming the field."""
    checks.nesting("the sweep", data)
    root = Table(data, "sweep")
    name = checks.name("name", root.get("name", Path(source).stem or "sweep"))
    base_path, doc = _base_document(root, base_dir)
    seeds = _seeds(root.get("seeds", 1))
    keep = _keep_controllers(root.get("controllers"), doc, base_path)
    figure_metrics = _figure_metrics(root.get("figure_metrics", ["position_rmse_after_settle"]))
    axes = _axes(root.get("axes"))
    scatter = scatter_from_table(root.get("scatter"))
    _check_size(axes, seeds)
    checks.text("description", root.get("description", ""))
    root.finish(sorted(SWEEP_KEYS))
    _check_each_value(axes, doc, source)
    cells = _cells(axes, seeds, doc, source, scatter)
    return Sweep(name, source, base_path, axes, seeds, keep, figure_metrics, cells, scatter)


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file (``base`` is relative to it)."""
    path = Path(path)
    return parse_sweep(read_toml(path, "sweep file"), str(path), path.parent)
