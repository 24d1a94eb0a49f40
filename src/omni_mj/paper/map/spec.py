"""The claim map's definition: ``experiments/map/claim_map.toml`` parsed and turned into cells.

The file (annotated; a user reads and edits it) holds the operating point (the paper's two
scenario files), the seeds and the scatter, the stated sensor of "1× noise", the claims and the
measures that judge them, the ladder, the one-axis-at-a-time axes, the grids and the fast
subset of ``--check --fast``. :func:`map_cells` makes one sweep cell per condition × scenario ×
seed (each validated by :func:`omni_mj.experiment.config.parse`); a condition that this
installation cannot express (e.g. the ``ode`` backend before it exists) is reported as not
available, with the parser's message, instead of failing the map.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from omni_mj import checks, resources
from omni_mj.errors import ConfigError
from omni_mj.experiment.metrics import metric_names
from omni_mj.experiment.tables import Table, read_toml
from omni_mj.paper.map.margins import margin_of, threshold_of
from omni_mj.sweep.scatter import Scatter, scatter_from_table

__all__ = [
    "CONDITION_KINDS",
    "MAP_FILE",
    "OPERATING_POINT",
    "Claim",
    "Condition",
    "FastSubset",
    "MapSpec",
    "Measure",
    "Predicate",
    "StatedContrast",
    "load_map",
]

MAP_FILE = resources.experiments_dir() / "map" / "claim_map.toml"
"""The committed map definition."""
OPERATING_POINT = "operating point"
"""Id of the condition that changes nothing (the scenario files as they are)."""
MAX_PHYSICS_STEP = 0.001
"""The physics step of the map's cells: min(1 ms, control period) [s]."""


@dataclasses.dataclass(frozen=True)
class Predicate:
    """One part of a per-seed event: ``controller``'s ``metric`` ≥ ``at_least`` / ≤ ``at_most``."""

    controller: str
    metric: str
    at_least: float | None
    at_most: float | None


@dataclasses.dataclass(frozen=True)
class Measure:
    """How one window of a claim is judged (see the map file's comments)."""

    scenario: str
    kind: str
    window: str
    metric: str = ""
    components: tuple[int, ...] = ()
    compare: str = "difference"
    never_as_end: bool = False
    lower: str = ""
    than: str = ""
    holds: tuple[Predicate, ...] = ()
    short: str = ""
    """A short name of the window for table headers (``{settle}`` etc. filled in too)."""
    margin: float = 0.0
    """Paired: the minimum important difference (:mod:`omni_mj.paper.map.margins`)."""
    threshold: float = 0.5
    """Fraction: the fraction of seeds the claim states."""

    def window_text(self, settle: float, duration: float) -> str:
        """The window with its times filled in (``{settle}``, ``{half}``, ``{end}``)."""
        return _times(self.window, settle, duration)

    def short_text(self, settle: float, duration: float) -> str:
        """The short name with its times filled in."""
        return _times(self.short, settle, duration)


def _times(text: str, settle: float, duration: float) -> str:
    return text.format(settle=f"{settle:g}", half=f"{duration / 2:g}", end=f"{duration:g}")


@dataclasses.dataclass(frozen=True)
class Claim:
    """A claim of the paper and the measures (windows) that judge it."""

    id: str
    claim: str
    measures: tuple[Measure, ...]


CONDITION_KINDS = ("operating point", "ladder", "axes", "grids")
"""The kinds of condition a map has."""


@dataclasses.dataclass(frozen=True)
class Condition:
    """A column of the map: the operating point with the fields ``settings`` changed."""

    id: str
    group: str
    settings: tuple[tuple[str, Any], ...]

    @property
    def kind(self) -> str:
        """Which of :data:`CONDITION_KINDS` it is."""
        if self.group in (OPERATING_POINT, "ladder"):
            return self.group
        return "grids" if " × " in self.group else "axes"


@dataclasses.dataclass(frozen=True)
class StatedContrast:
    """A change between two conditions that a claim's evidence rests on, tested whatever the
    two verdicts (:mod:`omni_mj.paper.map.contrasts`)."""

    claim_id: str
    measure: int
    """The index of the claim's measure (the map file names it by its ``short``)."""
    base: str
    other: str
    why: str


@dataclasses.dataclass(frozen=True)
class FastSubset:
    """What ``--check --fast`` recomputes: a few conditions, few seeds, short runs."""

    seeds: int
    duration: float
    settle_time: float
    conditions: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class MapSpec:
    """A parsed map file."""

    name: str
    source: str
    seeds: int
    duration: float
    controllers: tuple[str, ...]
    scenarios: dict[str, Path]
    scatter: Scatter
    sensor: dict[str, tuple[float, float, float]]
    claims: tuple[Claim, ...]
    conditions: tuple[Condition, ...]
    fast: FastSubset
    borderline_seeds: int = 64
    """Seeds for a fraction cell that the map's seeds leave undecided or fragile."""
    borderline_in: tuple[str, ...] = ("operating point", "ladder")
    """The kinds of condition (:data:`CONDITION_KINDS`) whose borderline cells get
    :attr:`borderline_seeds`."""
    contrasts: tuple[StatedContrast, ...] = ()

    def condition(self, cid: str) -> Condition:
        """The condition ``cid``; ConfigError naming the known ones otherwise."""
        for c in self.conditions:
            if c.id == cid:
                return c
        raise ConfigError(
            f"no map condition {cid!r}; conditions: {[c.id for c in self.conditions]}"
        )


def _predicate(value: Any, where: str, controllers: tuple[str, ...]) -> Predicate:
    t = Table(value, where)
    p = Predicate(
        t.choice("controller", "", controllers),
        metric_names([t.get("metric", "")], field=f"{where}.metric")[0],
        t.number("at_least", None) if t.has("at_least") else None,
        t.number("at_most", None) if t.has("at_most") else None,
    )
    t.finish()
    if (p.at_least is None) == (p.at_most is None):
        raise ConfigError(f"{where} needs exactly one of at_least, at_most")
    return p


def _measure(value: Any, where: str, scenarios: dict[str, Path], ctrls: tuple[str, ...]) -> Measure:
    t = Table(value, where)
    kind = t.choice("kind", "paired", ("paired", "fraction"))
    t.unused_by("kind", kind, {"margin": ("paired",), "threshold": ("fraction",)})
    scenario = t.choice("scenario", "", tuple(scenarios))
    window = checks.text(f"{where}.window", t.get("window", ""))
    short = checks.text(f"{where}.short", t.get("short", ""))
    if kind == "fraction":
        holds = t.get("holds", [])
        if not isinstance(holds, list) or not holds:
            raise ConfigError(f"{where}.holds must be a non-empty list of tables")
        preds = tuple(_predicate(h, f"{where}.holds[{i}]", ctrls) for i, h in enumerate(holds))
        threshold = threshold_of(t, where)
        t.finish()
        return Measure(scenario, kind, window, holds=preds, short=short, threshold=threshold)
    compare = t.choice("compare", "difference", ("difference", "log_ratio"))
    m = Measure(
        scenario,
        kind,
        window,
        metric=metric_names([t.get("metric", "")], field=f"{where}.metric")[0],
        components=tuple(checks.whole(f"{where}.components", c) for c in t.get("components", [])),
        compare=compare,
        never_as_end=t.boolean("never_as_end", False),
        lower=t.choice("lower", "", ctrls),
        than=t.choice("than", "", ctrls),
        short=short,
        margin=margin_of(t, where, compare),
    )
    t.finish()
    if m.lower == m.than:
        raise ConfigError(f"{where}: lower and than must be two controllers, got {m.lower!r} twice")
    return m


def _claims(value: Any, scenarios: dict[str, Path], ctrls: tuple[str, ...]) -> tuple[Claim, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError("claims must be a non-empty list of [[claims]] tables")
    out = []
    for i, item in enumerate(value):
        t = Table(item, f"claims[{i}]")
        measures = t.get("measures", [])
        if not isinstance(measures, list) or not measures:
            raise ConfigError(f"claims[{i}].measures must be a non-empty list of tables")
        out.append(
            Claim(
                checks.name(f"claims[{i}].id", t.get("id", "")),
                checks.text(f"claims[{i}].claim", t.get("claim", "")),
                tuple(
                    _measure(m, f"claims[{i}].measures[{j}]", scenarios, ctrls)
                    for j, m in enumerate(measures)
                ),
            )
        )
        t.finish()
    return tuple(out)


def _axes(value: Any) -> list[tuple[str, str, list[Any]]]:
    """``[[axes]]``: (field, display name, values)."""
    out = []
    for i, item in enumerate(value if isinstance(value, list) else []):
        t = Table(item, f"axes[{i}]")
        field, values = t.get("field", ""), t.get("values", [])
        name = checks.text(f"axes[{i}].name", t.get("name", field))
        t.finish()
        if not isinstance(values, list) or not values:
            raise ConfigError(f"axes[{i}].values must be a non-empty list")
        out.append((checks.text(f"axes[{i}].field", field), name, values))
    return out


def _conditions(root: Table) -> tuple[Condition, ...]:
    """The operating point, the ladder's rungs, each axis value, each grid point (no repeats of
    the same settings: the first name wins)."""
    conds = [Condition(OPERATING_POINT, OPERATING_POINT, ())]
    for i, rung in enumerate(root.get("ladder", [])):
        t = Table(rung, f"ladder[{i}]")
        settings = t.get("set", {})
        name = checks.text(f"ladder[{i}].name", t.get("name", f"rung {i}"))
        t.finish()
        conds.append(Condition(f"ladder {name}", "ladder", tuple(sorted(settings.items()))))
    axes = _axes(root.get("axes", []))
    by_field = {field: (name, values) for field, name, values in axes}
    for field, name, values in axes:
        conds += [Condition(f"{name} = {v:g}", name, ((field, v),)) for v in values]
    for i, grid in enumerate(root.get("grids", [])):
        t = Table(grid, f"grids[{i}]")
        pair = t.get("axes", [])
        t.finish()
        if not isinstance(pair, list) or len(pair) != 2 or any(p not in by_field for p in pair):
            raise ConfigError(f"grids[{i}].axes must name two fields of [[axes]], got {pair!r}")
        (n1, v1), (n2, v2) = by_field[pair[0]], by_field[pair[1]]
        group = f"{n1} × {n2}"
        conds += [
            Condition(f"{n1} = {a:g}, {n2} = {b:g}", group, ((pair[0], a), (pair[1], b)))
            for a in v1
            for b in v2
        ]
    return tuple(conds)


def _fast(value: Any, conditions: tuple[Condition, ...]) -> FastSubset:
    t = Table(value, "fast")
    ids = [c.id for c in conditions]
    fast = FastSubset(
        t.whole("seeds", 3, minimum=2),
        t.positive("duration", 4.0),
        t.positive("settle_time", 1.0),
        tuple(t.get("conditions", [OPERATING_POINT])),
    )
    t.finish()
    unknown = [c for c in fast.conditions if c not in ids]
    if unknown:
        raise ConfigError(f"fast.conditions {unknown} are not conditions of the map: {ids}")
    return fast


def load_map(path: str | Path = MAP_FILE) -> MapSpec:
    """Read and validate a map file (scenario paths relative to it)."""
    path = Path(path)
    root = Table(read_toml(path, "map file"), "map")
    scen = root.get("scenarios", {})
    if not isinstance(scen, dict) or not scen:
        raise ConfigError("scenarios must be a table of scenario key = experiment file")
    scenarios = {k: (path.parent / v).resolve() for k, v in scen.items()}
    ctrls = tuple(root.get("controllers", ["spac", "tsmc"]))
    sensor_t = Table(root.get("sensor", {}), "sensor")
    sensor = {k: sensor_t.vector(k, (0.0, 0.0, 0.0), 3) for k in ("q", "qdot")}
    sensor_t.finish()
    conditions = _conditions(root)
    spec = MapSpec(
        name=checks.name("name", root.get("name", path.stem)),
        source=str(path),
        seeds=(seeds := root.whole("seeds", 16, minimum=2)),
        duration=root.positive("duration", 20.0),
        controllers=ctrls,
        scenarios=scenarios,
        scatter=scatter_from_table(root.get("scatter", {})) or Scatter(),
        sensor=sensor,
        claims=_claims(root.get("claims"), scenarios, ctrls),
        conditions=conditions,
        fast=_fast(root.get("fast", {}), conditions),
        borderline_seeds=root.whole("borderline_seeds", 64, minimum=seeds),
        borderline_in=tuple(
            checks.choice(f"borderline_in[{i}]", k, CONDITION_KINDS)
            for i, k in enumerate(root.get("borderline_in", ["operating point", "ladder"]))
        ),
    )
    spec = dataclasses.replace(spec, contrasts=_stated(root.get("contrasts", []), spec))
    root.finish()
    return spec


def _stated(value: Any, spec: MapSpec) -> tuple[StatedContrast, ...]:
    """The ``[[contrasts]]`` entries: ``claim`` (a claim id), ``short`` (its measure's short
    name), ``base`` and ``other`` (condition ids), ``why``."""
    if not isinstance(value, list):
        raise ConfigError("contrasts must be a list of tables ([[contrasts]])")
    out = []
    ids = [c.id for c in spec.conditions]
    for i, entry in enumerate(value):
        where = f"contrasts[{i}]"
        t = Table(entry, where)
        claim = t.choice("claim", "", tuple(c.id for c in spec.claims))
        measures = next(c for c in spec.claims if c.id == claim).measures
        shorts = tuple(m.short for m in measures)
        index = shorts.index(t.choice("short", shorts[0], shorts))
        base, other = t.choice("base", "", tuple(ids)), t.choice("other", "", tuple(ids))
        why = checks.text(f"{where}.why", t.get("why", ""))
        t.finish()
        if base == other:
            raise ConfigError(f"{where}: base and other must be two conditions, got {base!r} twice")
        out.append(StatedContrast(claim, index, base, other, why))
    return tuple(out)
