"""omni_mj.checks: each helper accepts exactly its values and names the field when it refuses."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from omni_mj import checks
from omni_mj.errors import ConfigError

REFUSED = [
    # (helper call, expected message)
    (lambda: checks.finite("f", math.nan), "f must be a finite number, got nan"),
    (lambda: checks.finite("f", "1"), "f must be a finite number, got '1'"),
    (lambda: checks.finite("f", True), "f must be a finite number, got True"),
    (lambda: checks.positive("f", 0), "f must be a finite number > 0, got 0"),
    (lambda: checks.positive("f", -math.inf), "f must be a finite number > 0, got -inf"),
    (lambda: checks.positive("f", np.float32(-2)), "f must be a finite number > 0, got -2.0"),
    (lambda: checks.positive("f", None), "f must be a finite number > 0, got None"),
    (lambda: checks.nonnegative("f", -1e-300), "f must be a finite number ≥ 0, got -1e-300"),
    (lambda: checks.whole("f", 2.0), "f must be a whole number ≥ 0, got 2.0"),
    (lambda: checks.whole("f", False), "f must be a whole number ≥ 0, got False"),
    (lambda: checks.whole("f", 0, minimum=1), "f must be a whole number ≥ 1, got 0"),
    (lambda: checks.boolean("f", 1), "f must be true or false, got 1"),
    (lambda: checks.boolean("f", "true", what="a bool"), "f must be a bool, got 'true'"),
    (lambda: checks.choice("f", "c", ("a", "b")), "f must be one of ['a', 'b'], got 'c'"),
    (lambda: checks.choice("f", ["a"], ("a",)), "f must be one of ['a'], got ['a']"),
    (lambda: checks.text("f", 3), "f must be a string, got 3"),
    (lambda: checks.table("f", [1]), "f must be a table, got list"),
    (lambda: checks.vector("f", [1, 2], 3), "f must be a list of 3 finite numbers, got [1, 2]"),
    (lambda: checks.vector("f", "abc", 3), "f must be a list of 3 finite numbers, got 'abc'"),
    (lambda: checks.vector("f", [1, math.inf, 2], 3), "f[1] must be a finite number, got inf"),
    (
        lambda: checks.positive_diag("f", [1.0, 0.0, 1.0]),
        "f must be a scalar or 3 finite numbers > 0, got [1.0, 0.0, 1.0]",
    ),
    (lambda: checks.positive_diag("f", "9"), "f must be a scalar or 3 finite numbers > 0, got '9'"),
    (
        lambda: checks.nonnegative_diag("f", [1.0, -0.5, 1.0]),
        "f must be a scalar or 3 finite numbers ≥ 0, got [1.0, -0.5, 1.0]",
    ),
    (lambda: checks.nesting("doc", [[[[]]]], limit=3), "doc is nested deeper than 3 levels"),
    (lambda: checks.nesting("doc", {"a": {"b": {"c": {}}}}, 3), "doc is nested deeper than 3"),
]


@pytest.mark.parametrize(("call", "message"), REFUSED)
def test_refusals_name_the_field_and_the_value(call, message: str) -> None:
    with pytest.raises(ConfigError, match="^" + re.escape(message)):
        call()


@pytest.mark.parametrize(
    ("call", "value"),
    [
        (lambda: checks.finite("f", -3), -3.0),
        (lambda: checks.positive("f", np.int64(2)), 2.0),
        (lambda: checks.nonnegative("f", 0), 0.0),
        (lambda: checks.whole("f", np.int32(7)), 7),
        (lambda: checks.boolean("f", np.bool_(True)), True),
        (lambda: checks.vector("f", (1, 2.5), 2), (1.0, 2.5)),
        (lambda: checks.positive_diag("f", 4), (4.0, 4.0, 4.0)),
        (lambda: checks.positive_diag("f", np.array(4.0)), (4.0, 4.0, 4.0)),
        (lambda: checks.positive_diag("f", np.array([1, 2, 3])), (1.0, 2.0, 3.0)),
        (lambda: checks.nonnegative_diag("f", 0), (0.0, 0.0, 0.0)),
        (lambda: checks.depth({"a": [1, [2, {"b": 3}]]}), 4),
        (lambda: checks.depth(5), 0),
    ],
)
def test_accepted_values_come_back_converted(call, value) -> None:
    result = call()
    assert result == value and type(result) is type(value)


@pytest.mark.parametrize(
    "name", ["paper_a_exact", "spac", "rbf-smc.v2", "_x", "A1", "x" * checks.NAME_MAX]
)
def test_names_that_may_name_a_folder(name: str) -> None:
    assert checks.name("n", name) == name


@pytest.mark.parametrize(
    "name",
    ["", ".", "..", "../x", "a/b", "a\\b", ".hidden", "-rf", "a b", "é", "x" * 65, None, 3, "a\0"],
)
def test_names_that_may_not(name) -> None:
    with pytest.raises(ConfigError, match=r"^n must be 1–64 letters, digits, '_', '-' or '\.'"):
        checks.name("n", name)


def test_depth_is_iterative_far_beyond_the_recursion_limit() -> None:
    doc: list = []
    for _ in range(100_000):
        doc = [doc]
    assert checks.depth(doc) == 100_001


def test_array_keeps_the_two_messages_of_its_callers() -> None:
    x = np.zeros(3)
    assert checks.array(x, "q", 3) is x  # no copy on the hot path
    source = np.array([1.0, 2.0, math.nan])
    frozen = checks.frozen(source, "m.q", 3)
    assert not frozen.flags.writeable and frozen is not source and math.isnan(frozen[2])
    with pytest.raises(ValueError, match=r"^m\.q must have shape \(3,\), got \(2,\)$"):
        checks.frozen(np.zeros(2), "m.q", 3)
    with pytest.raises(ValueError, match=r"^q must be a finite array of shape \(3,\), got shape"):
        checks.array(np.zeros(2), "q", 3)
    with pytest.raises(ValueError, match=r"^q must be a finite array of shape \(3,\), got non-"):
        checks.array([0.0, math.nan, 0.0], "q", 3)
    with pytest.raises(ValueError, match=r"^m\.q must have shape \(3,\), got \(2,\)$"):
        checks.array(np.zeros(2), "m.q", 3, finite=False)
    assert math.isnan(checks.array([math.nan] * 3, "m.q", 3, finite=False)[0])


@pytest.mark.parametrize(
    ("value", "got"),
    [
        (np.zeros(3), "got shape (3,)"),
        ([[0.0] * 4], "got shape (1, 4)"),
        ([0.0, np.nan, 0.0, 0.0], "got [ 0. nan  0.  0.]"),
        ([np.inf] * 4, "got [inf inf inf inf]"),
        (np.zeros(4, dtype=complex), "got ndarray of dtype complex128"),
        (np.zeros(4, dtype=bool), "got ndarray of dtype bool"),
        ("abcd", "got str of dtype <U4"),
        ([1.0, [2.0], 3.0, 4.0], "got list"),
    ],
)
def test_voltages_refuses_with_the_shape_and_the_bounds(value, got) -> None:
    expected = (
        "action must be 4 finite voltages [V] of shape (4,) within ±24 V (beyond it the plant "
        f"clips to the battery), {got}"
    )
    with pytest.raises(ValueError) as caught:
        checks.voltages("action", value, (4,), bound=np.full(4, 24.0))
    assert str(caught.value) == expected


def test_voltages_accepts_any_finite_magnitude_and_real_dtype() -> None:
    for value in ([1e300, -1e300, 0, 5], np.arange(4, dtype=np.uint8), (1, 2, 3, 4)):
        out = checks.voltages("v", value, (4,))
        assert out.dtype == np.float64 and out.tolist() == [float(v) for v in value]
    rows = checks.voltages("v", np.ones((2, 4)), (2, 4), bound=[12.0, 24.0])
    assert rows.shape == (2, 4)
    with pytest.raises(ValueError, match=r"within ±\[12\.0, 24\.0\] V"):
        checks.voltages("v", np.ones(3), (2, 4), bound=[12.0, 24.0])
