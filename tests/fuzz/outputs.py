"""What a controller or an agent may hand the engine, drawn with its verdict: legal or not.

:func:`voltages` draws values for the four motor voltages, each tagged with whether the contract
allows it (4 finite real numbers, any magnitude: the plant clips) and with what it is, so that a
test checks the engine's verdict against one made here, not by the code under test.
:func:`faults` draws what a scripted plugin controller (:mod:`scripted`) does at its fault step:
return such voltages, return something that is no ControlOutput, raise, write into its inputs,
or break its diagnostics.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

REAL = st.sampled_from([np.float64, np.float32, np.int64, np.int32, np.uint8, np.int8])
FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)
BAD_SHAPES = [(), (0,), (3,), (5,), (1, 4), (4, 1), (2, 2), (8,)]


def _cast(dtype: type, values: list[float]) -> np.ndarray:
    """Finite values as ``dtype`` (clipped into its range first, so nothing overflows)."""
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)  # bounds that are exact floats (2**63 - 1 is not)
        return np.clip(values, max(info.min, -(2**53)), min(info.max, 2**53)).astype(dtype)
    if dtype is np.float32:
        return np.clip(values, -3e38, 3e38).astype(dtype)
    return np.array(values, dtype=dtype)


@st.composite
def _legal(draw: st.DrawFn) -> tuple[str, object]:
    values = draw(st.lists(FINITE, min_size=4, max_size=4))
    form = draw(st.sampled_from(["array", "list", "tuple", "ints", "view"]))
    if form == "list":
        return "a list of 4 floats", values
    if form == "tuple":
        return "a tuple of 4 floats", tuple(values)
    if form == "ints":
        return "a list of 4 ints", [int(np.clip(v, -1e9, 1e9)) for v in values]
    if form == "view":  # a strided view of a bigger array
        return "a strided view", np.repeat(np.array(values), 2)[::2]
    dtype = draw(REAL)
    return f"a (4,) {np.dtype(dtype)} array", _cast(dtype, values)


@st.composite
def _illegal(draw: st.DrawFn) -> tuple[str, object]:
    form = draw(
        st.sampled_from(
            ["shape", "nonfinite", "complex", "bool", "object", "str", "none", "ragged", "dict"]
        )
    )
    if form == "shape":
        shape = draw(st.sampled_from(BAD_SHAPES))
        return f"shape {shape}", draw(hnp.arrays(np.float64, shape, elements=FINITE))
    if form == "nonfinite":
        values = draw(st.lists(FINITE, min_size=4, max_size=4))
        bad = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
        where = draw(st.lists(st.integers(0, 3), min_size=1, max_size=4))
        for i in where:
            values[i] = bad
        as_list = draw(st.booleans())
        return "non-finite values", values if as_list else np.array(values)
    if form == "complex":
        return "complex", np.zeros(4, dtype=complex) + draw(FINITE)
    if form == "bool":
        return "bool", np.array(draw(st.lists(st.booleans(), min_size=4, max_size=4)))
    if form == "object":
        return "object", np.array(draw(st.lists(FINITE, min_size=4, max_size=4)), dtype=object)
    if form == "str":
        return "a string", draw(st.text(max_size=8))
    if form == "ragged":
        return "a ragged list", [1.0, [2.0, 3.0], 4.0, 5.0]
    if form == "dict":
        return "a dict", {"voltage": [0.0] * 4}
    return "None", None


def voltages() -> st.SearchStrategy[tuple[bool, str, object]]:
    """``(legal, what, value)``: motor voltages, about half of them legal."""
    return st.one_of(_legal().map(lambda wv: (True, *wv)), _illegal().map(lambda wv: (False, *wv)))


EXCEPTIONS = [
    ValueError,
    TypeError,
    ZeroDivisionError,
    RuntimeError,
    AttributeError,
    KeyError,
    IndexError,
    AssertionError,
    NotImplementedError,
    OverflowError,
    RecursionError,
    MemoryError,
    SystemExit,
]
INPUTS = ["meas.q", "meas.qdot", "meas.wheel_speed", "ref.q", "ref.qdot", "ref.qddot"]


@st.composite
def faults(draw: st.DrawFn, steps: int) -> dict:
    """What a scripted controller does: legal voltages until ``step``, then ``kind``.

    Returns:
        ``{"kind", "step", "before", "legal", "what", "payload"}``: ``legal`` says whether the
        run must complete (a legal output at every step from ``step`` on) or fail at ``step``.
    """
    kind = draw(
        st.sampled_from(
            ["volts", "volts", "volts", "raise", "mutate", "output", "diagnostics", "init",
             "reset"]
        )
    )  # fmt: skip
    first = 1 if kind == "diagnostics" else 0  # the first output fixes the diagnostics' keys
    step = 0 if kind in ("init", "reset") else draw(st.integers(first, steps - 1))
    before = np.array(draw(st.lists(st.floats(-30.0, 30.0), min_size=4, max_size=4)))
    case = {"kind": kind, "step": step, "before": before, "legal": False, "payload": None}
    if kind == "volts":
        case["legal"], case["what"], case["payload"] = draw(voltages())
    elif kind in ("raise", "init", "reset"):
        exc = draw(st.sampled_from(EXCEPTIONS))
        case["what"], case["payload"] = exc.__name__, exc(draw(st.text(max_size=40)))
    elif kind == "mutate":
        case["what"] = draw(st.sampled_from(INPUTS))
        case["payload"] = draw(st.sampled_from(["setitem", "iadd", "fill", "copyto"]))
    elif kind == "output":
        case["what"], case["payload"] = draw(
            st.sampled_from(
                [("None", None), ("an array", np.zeros(4)), ("a dict", {}), ("a tuple", (0,))]
            )
        )
    else:  # diagnostics: the first output had {"x": (3,), "y": ()}
        case["what"], case["payload"] = draw(
            st.sampled_from(
                [
                    ("drops x", {"y": 0.0}),
                    ("x of another shape", {"x": np.zeros(5), "y": 0.0}),
                    ("x not numeric", {"x": "abc", "y": 0.0}),
                    ("not a dict", [("x", 0.0)]),
                    ("legal: a scalar broadcast into x", {"x": 1.5, "y": 2.0}),
                    ("legal: an extra key", {"x": np.ones(3), "y": 0.0, "z": 1.0}),
                ]
            )
        )
        case["legal"] = case["what"].startswith("legal")
    return case
