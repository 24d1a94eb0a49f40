"""Hypothesis strategies that mutate the shipped input files and the command line.

A mutated document is a shipped experiment or sweep document with 1–4 edits drawn from
:data:`EDITS`: a value replaced (another type, sign, NaN/±inf, huge, tiny, unicode, a long
string, a list of the wrong length, deep nesting), a key deleted, a known field set (valid or
not; the fields come from the config dataclasses and the controllers' gains), an unknown key or
table added, a list element duplicated (two controllers with one label), a valid choice swapped
for another. :func:`raw_bytes` mutates the file text itself; :mod:`argv` builds command lines.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import typing
from typing import Any

from hypothesis import strategies as st

from omni_mj.controllers.registry import available, controller_class
from omni_mj.experiment import schema
from omni_mj.sim.plant import PRESETS, PlantVariant

Path_ = tuple[str | int, ...]

DEEP = 40  # > omni_mj.checks.MAX_DEPTH


def _nested_list(depth: int) -> Any:
    v: Any = []
    for _ in range(depth):
        v = [v]
    return v


def _nested_table(depth: int) -> Any:
    v: Any = {}
    for _ in range(depth):
        v = {"a": v}
    return v


NUMBERS = [
    0,
    -0.0,
    1,
    -1,
    2,
    0.5,
    -0.5,
    0.01,
    0.05,
    20.0,
    3600.0,
    1e9,
    1e-9,
    1e-300,
    5e-324,
    -1e-300,
    1e300,
    -1e300,
    1.7976931348623157e308,
    float("nan"),
    float("inf"),
    float("-inf"),
    2**63 - 1,
    -(2**63),
    10**30,
    0.0015,
    1e-5,
    0.004999,
    0.0050001,
    50.0,
    50.000001,
    1e4,
    1e4 + 1,
]
STRINGS = [
    "",
    " ",
    "circle",
    "CIRCLE",
    " spac",
    "spac ",
    "é",
    "日本語",
    "🤖",
    "\u202eevil",
    "\x00",
    "\x7f",
    "\n",
    "a" * 10_000,
    "../x",
    "../../etc",
    "/etc/passwd",
    "-rf",
    ".hidden",
    "nan",
    "1.0",
    "true",
    "con",
    "a/b",
    "x" * 65,
    "x" * 64,
    "\\",
    '"',
    "'",
]
LISTS = [
    [],
    [0.0],
    [0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0],
    [1, 2, 3],
    ["a", "b", "c"],
    [True, False, True],
    [float("nan")] * 3,
    [float("inf"), 0.0, 0.0],
    [1e300] * 3,
    [1, "a"],
    [[1.0]] * 3,
    [{}],
    [{"a": 1}],
    _nested_list(DEEP),
    [0.0] * 1000,
]
TABLES = [{}, {"x": 1}, {"type": "spac"}, {"kind": "circle"}, _nested_table(DEEP)]
NUMBER = st.one_of(
    st.sampled_from(NUMBERS), st.floats(), st.integers(), st.floats(-1e3, 1e3), st.floats(0, 1e-3)
)
"""A number of any size and sign (the range checks); also whole lists of them."""
ANY_VALUE = st.one_of(
    st.sampled_from(NUMBERS),
    st.sampled_from(STRINGS),
    st.booleans(),
    st.sampled_from(LISTS),
    st.sampled_from(TABLES),
    st.integers(),
    st.floats(),
    st.text(max_size=20),
)


def fields_of(cls: Any) -> list[str]:
    """The fields of a config dataclass, or of any member of a tagged union of them."""
    members = typing.get_args(cls) or (cls,)
    return list(dict.fromkeys(f.name for member in members for f in dataclasses.fields(member)))


def _gain_fields() -> dict[str, list[str]]:
    return {name: fields_of(controller_class(name).gains_type) for name in available()}


GAINS = _gain_fields()
CHOICES: dict[Path_, list[Any]] = {
    ("reference", "kind"): ["circle", "figure8", "line", "square"],
    ("reference", "heading_mode"): ["fixed", "tangent", "spin"],
    ("plant", "variant"): sorted(PRESETS),
    ("nominal", "model"): ["derived", "paper"],
    ("nominal", "params"): ["mjcf", "plant", "table1"],
    ("plant", "backend"): ["mujoco", "ode", "ode", "ode"],  # the ode plant: half of the cases
    ("plant", "ode_model"): ["derived", "paper"],
    ("plant", "ode_params"): ["plant", "table1"],
}
"""Fields with a fixed set of valid strings (a swap to another valid one)."""
FIELDS: dict[Path_, list[Any]] = {
    **CHOICES,
    ("name",): ["x", "fuzz-1", "a.b"],
    ("description",): ["d", "é" * 50],
    ("seed",): [0, 3, 2**31],
    ("nominal", "back_emf"): [True, False],
    ("reference", "radius"): [0.5, 2.0],
    ("reference", "rate"): [0.3, -0.5],
    ("reference", "center"): [[0.0, 0.0], [1.0, -1.0]],
    ("reference", "size"): [1.0, 0.5],
    ("reference", "start"): [[0.0, 0.0], [0.5, 0.5]],
    ("reference", "velocity"): [[0.3, 0.0], [0.0, -0.2]],
    ("reference", "speed"): [0.5, 0.2],
    ("reference", "heading"): [0.0, 1.0],
    ("reference", "spin_rate"): [0.3, -0.2],
    ("initial", "q"): [[0.0, 0.0, 0.0], [0.5, 0.5, 0.5], [1.0, -1.0, 3.0]],
    ("timing", "physics_step"): [0.001, 0.002, 0.0005],
    ("timing", "control_period"): [0.001, 0.002, 0.004],
    ("timing", "duration"): [0.02, 0.05],
    ("metrics", "settle_time"): [0.0, 0.01],
    ("metrics", "slip_threshold"): [0.02, 0.1],
    ("outputs", "record"): [False],
    ("outputs", "figures"): [False],
    ("outputs", "frame_rate"): [30.0, 1.0],
    ("feasibility", "run_anyway"): [True, False],
    ("disturbances", "delay_steps"): [0, 2],
    ("disturbances", "noise"): [{"q": [0.001, 0.001, 0.002]}, {"qdot": [0.01] * 3}],
    ("disturbances", "noise", "wheel_speed"): [0.01],
    ("disturbances", "forces"): [
        [{"kind": "step", "value": [1.0, 0.0, 0.0], "start": 0.01}],
        [{"kind": "impulse", "value": [0.0, 5.0, 0.0], "start": 0.01, "width": 0.01}],
        [{"kind": "sinusoid", "value": [1.0, 1.0, 0.1], "frequency": 2.0}],
        [{"kind": "constant", "value": [0.5, 0.0, 0.0]}],
    ],
    ("disturbances", "supply_voltage"): [[{"time": 0.01, "value": 12.0}], []],
    **{("plant", f): [1.2, 0.8] for f in fields_of(PlantVariant) if f.endswith("_scale")},
    ("plant", "payload_mass"): [0.0, 1.0],
    ("plant", "payload_offset"): [[0.0, 0.0, 0.08], [0.05, 0.0, 0.1]],
    ("plant", "floor_friction"): [1.0, 0.5],
    ("plant", "supply_voltage"): [24.0, 12.0, "unlimited", float("inf")],
    ("plant", "inductance"): [0.0, 0.001],
}
"""Every field an experiment file may have (beyond the controllers), with valid values."""
TABLE_TYPES = {
    "nominal": schema.NominalConfig,
    "reference": schema.ReferenceConfig,
    "timing": schema.TimingConfig,
    "initial": schema.InitialConfig,
    "metrics": schema.MetricsConfig,
    "outputs": schema.OutputsConfig,
    "feasibility": schema.FeasibilityConfig,
    "plant": PlantVariant,
}
"""The config dataclass (or tagged union of them) of each table whose keys are its fields (for
a test that :data:`FIELDS` knows every field)."""
SWEEP_FIELDS: dict[Path_, list[Any]] = {
    ("name",): ["s", "sweep-2"],
    ("seeds",): [1, 2, [0, 7]],
    ("duration",): [0.02, 0.05],
    ("controllers",): [["spac"], ["ctc"], ["spac", "ctc"]],
    ("figure_metrics",): [[], ["position_rmse_after_settle"], ["phi_hat_final"]],
    ("override",): [{}, {"metrics": {"settle_time": 0.0}}],
    ("override", "plant", "payload_mass"): [0.5],
    ("override", "disturbances", "delay_steps"): [1],
    ("axes",): [
        [{"field": "uncertainty", "values": [1.0]}],
        [{"field": "plant.payload_mass", "values": [0.0, 1.0]}],
        [{"field": "disturbances.noise.q", "mode": "scale", "values": [0.0, 2.0]}],
        [{"field": "reference.radius", "values": [0.5], "name": "r"}],
    ],
}
"""Fields of a sweep file, with valid values."""


def paths(node: Any, prefix: Path_ = ()) -> list[Path_]:
    """Every path into a document (tables, lists and leaves), the root ``()`` first."""
    out = [prefix]
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else ()
    )
    for k, v in items:
        out += paths(v, (*prefix, k))
    return out


def get(doc: Any, path: Path_) -> Any:
    for k in path:
        doc = doc[k]
    return doc


def _assign(node: Any, key: str | int, value: Any) -> None:
    if isinstance(node, list):
        if isinstance(key, int) and key < len(node):
            node[key] = value
        else:
            node.append(value)
    else:
        node[str(key)] = value


def put(doc: dict[str, Any], path: Path_, value: Any) -> None:
    """Set ``doc[path]``, creating tables on the way (a non-table on the way is replaced)."""
    node: Any = doc
    for k, nxt in itertools.pairwise(path):
        if isinstance(node, list):
            child = node[k] if isinstance(k, int) and k < len(node) else None
        else:
            child = node.get(str(k))
        if not isinstance(child, dict if isinstance(nxt, str) else list):
            child = {} if isinstance(nxt, str) else []
            _assign(node, k, child)
        node = child
    _assign(node, path[-1], value)


def _transforms(old: Any) -> list[Any]:
    """Values derived from ``old``: sign, scale, type changes, lengths."""
    out: list[Any] = [str(old), [old], {"value": old}]
    if isinstance(old, (int, float)) and not isinstance(old, bool):
        out += [
            -old,
            old * 1e300,
            old * 1e-300,
            float(old),
            int(old) if old == old and abs(old) < 1e18 else 0,
            old + 1e-12,
            bool(old),
        ]
    if isinstance(old, list):
        out += [old[:-1], [*old, *old[-1:]], list(reversed(old)), [str(v) for v in old], old * 50]
    if isinstance(old, str):
        out += [old.upper(), f" {old}", old + "\u0301", old * 1000, old[:-1]]
    return out


@st.composite
def _edit(draw: st.DrawFn, doc: dict[str, Any], fields: dict[Path_, list[Any]]) -> str:
    """Apply one edit to ``doc`` in place; returns what it did (for the failure report)."""
    every = paths(doc)
    kind = draw(st.sampled_from(EDITS))
    if kind == "replace" and len(every) > 1:
        path = draw(st.sampled_from(every[1:]))
        old = get(doc, path)
        new = copy.deepcopy(draw(st.one_of(ANY_VALUE, st.sampled_from(_transforms(old)))))
        put(doc, path, new)
        return f"replace {path} = {new!r:.80}"
    if kind == "delete" and len(every) > 1:
        path = draw(st.sampled_from(every[1:]))
        parent = get(doc, path[:-1])
        del parent[path[-1]]
        return f"delete {path}"
    if kind == "duplicate":
        lists = [p for p in every if isinstance(get(doc, p), list) and get(doc, p)]
        if lists:
            path = draw(st.sampled_from(lists))
            seq = get(doc, path)
            seq.append(copy.deepcopy(draw(st.sampled_from(seq))))
            return f"duplicate an element of {path}"
    if kind == "extra":
        tables = [p for p in every if isinstance(get(doc, p), dict)]
        path = draw(st.sampled_from(tables))
        name = draw(
            st.one_of(
                st.sampled_from(["x", "Name", "kind", "type", "gains", "seed"]), st.text(max_size=8)
            )
        )
        get(doc, path)[name] = copy.deepcopy(draw(ANY_VALUE))
        return f"extra key {(*path, name)}"
    if kind == "gain":
        ctrls = doc.get("controllers")
        if isinstance(ctrls, list) and ctrls and all(isinstance(c, dict) for c in ctrls):
            i = draw(st.integers(0, len(ctrls) - 1))
            kind_ = ctrls[i].get("type")
            names = GAINS.get(kind_, ["K"]) if isinstance(kind_, str) else ["K"]
            gain = draw(st.sampled_from(names))
            value = copy.deepcopy(
                draw(st.one_of(st.sampled_from([1.0, 10.0, [50.0] * 3, True]), ANY_VALUE))
            )
            gains = ctrls[i].setdefault("gains", {})
            if isinstance(gains, dict):
                gains[gain] = value
            return f"gain controllers[{i}].{gain} = {value!r:.80}"
    # "field"/"number" (and any edit that found nothing to act on): set a known field
    path = draw(st.sampled_from(sorted(fields, key=str)))
    values = NUMBER if kind == "number" else st.one_of(st.sampled_from(fields[path]), ANY_VALUE)
    value = copy.deepcopy(draw(values))
    put(doc, path, value)
    return f"set {path} = {value!r:.80}"


EDITS = ["replace", "delete", "duplicate", "extra", "gain", "field", "field", "number"]


@st.composite
def documents(
    draw: st.DrawFn, bases: list[dict[str, Any]], fields: dict[Path_, list[Any]]
) -> tuple[dict[str, Any], list[str]]:
    """A copy of one of ``bases`` with 1–4 edits; returns it and the edits made."""
    doc = copy.deepcopy(draw(st.sampled_from(bases)))
    edits = [draw(_edit(doc, fields)) for _ in range(draw(st.integers(1, 4)))]
    return doc, edits


TOKENS = [
    b"[",
    b"]",
    b"[[",
    b"]]",
    b"=",
    b'"',
    b"'",
    b'"""',
    b"'''",
    b"#",
    b"\n",
    b"\r\n",
    b"\x00",
    b"\xff",
    b"\xc3",
    b"nan",
    b"inf",
    b"-",
    b"+",
    b".",
    b",",
    b"{",
    b"}",
    b" = 1\n",
    b"e308",
    b"\t",
    b"\\",
    b"\\u0000",
    b"1979-05-27T07:32:00Z",
    b"0x10",
    b"0b2",
    b"1__0",
    b"\xef\xbb\xbf",
]


@st.composite
def raw_bytes(draw: st.DrawFn, texts: list[bytes]) -> bytes:
    """One of ``texts`` with 1–4 byte-level edits (insert, delete, flip, duplicate a line)."""
    data = bytearray(draw(st.sampled_from(texts)))
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["insert", "delete", "flip", "line", "truncate"]))
        i = draw(st.integers(0, len(data)))
        if op == "insert":
            data[i:i] = draw(st.one_of(st.sampled_from(TOKENS), st.binary(max_size=8)))
        elif op == "delete":
            del data[i : i + draw(st.integers(1, 40))]
        elif op == "flip" and i < len(data):
            data[i] ^= 1 << draw(st.integers(0, 7))
        elif op == "line":
            lines = bytes(data).split(b"\n")
            j = draw(st.integers(0, len(lines) - 1))
            lines.insert(draw(st.integers(0, len(lines))), lines[j])
            data = bytearray(b"\n".join(lines))
        else:
            del data[i:]
    return bytes(data)
