"""Noise floors: how much each committed number moves under last-bit perturbations, and the
check that judges a recomputation against them.

A number of a chaotic closed loop (SPAC's RMSE, a settle time) is one draw from the spread that
last-bit differences produce (:mod:`omni_mj.experiment.perturb`). ``omni-mj reproduce`` runs
every experiment :data:`RUNS` times — unperturbed and with :data:`RUNS` − 1 perturbation seeds
— and commits, for every number, the median over those runs (:func:`summarize`: the middle run's
value, so always a value some run gave) and its *noise floor*: half the range of the runs. The
floor tree has the shape of the numbers: a float per number defined in every run; ``None`` for a
number defined in some runs only (a settle time that is "never" in some); for a string (a run's
status, a verdict) the sorted list of values the runs gave.

:func:`compare` passes a recomputed number when it lies within
``max(abs, rel · |committed|, K · floor)`` of the committed one (:data:`TOLERANCES`, :data:`K`),
a string when it is one the runs gave. With the median of :data:`RUNS` runs on both sides, a
difference beyond ``K`` = 2 half-ranges (one whole range of the committed runs on either side)
needs the recomputed median outside what 9 runs spanned, by as much again: a real change of the
plant or of a gain, not chaos.
"""

from __future__ import annotations

import math
import multiprocessing
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeGuard, TypeVar

from omni_mj.experiment.warm import warm
from omni_mj.sweep.backends import cpu_count

T = TypeVar("T")
R = TypeVar("R")

__all__ = ["RUNS", "TOLERANCES", "K", "compare", "median_run", "summarize"]

RUNS = 9
"""Runs per experiment for its noise floor: unperturbed and 8 perturbation seeds (odd, so the
median is one run's value)."""
K = 2.0
"""A recomputed number may differ from the committed median by ``K`` noise floors."""
TOLERANCES = {"rel": 0.02, "abs": 1e-4, "timing_factor": 4.0}
"""The fixed tolerances below any noise floor: deterministic numbers agree within 2 % (or 1e-4
absolute); wall-clock numbers (compute cost) within a factor of 4 either way, whatever their
noise floor, since they measure the machine as much as the code: the CI machine's controller
costs were 2.2× this project's reference machine's (57.7 → 129.7 µs for SPAC, measured), and a
shared core doubles them again. A factor of 4 still catches a lost compilation or an
accidental O(n²). Verdicts built on costs compare ratios measured in one run."""


def _is_num(x: object) -> TypeGuard[int | float]:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _defined(x: object) -> bool:
    return _is_num(x) and math.isfinite(x)


def median_run(values: list[Any]) -> int:
    """Index of the median of ``values`` (numbers; None or NaN counts as +∞, "never"): the
    lower middle of the sorted values, so that it is one run's value."""
    order = sorted(range(len(values)), key=lambda i: values[i] if _defined(values[i]) else math.inf)
    return order[(len(values) - 1) // 2]


def _leaf(values: list[Any]) -> tuple[Any, Any]:
    if all(_is_num(v) or v is None for v in values):
        defined = [float(v) for v in values if _defined(v)]
        median = values[median_run(values)]
        if len(defined) == len(values):
            return median, (max(defined) - min(defined)) / 2
        return median, (0.0 if not defined else None)
    counts = Counter(repr(v) for v in values)
    mode = next(v for v in values if counts[repr(v)] == max(counts.values()))
    return mode, sorted({repr(v): v for v in values}.values(), key=repr)


def summarize(trees: list[Any]) -> tuple[Any, Any]:
    """The median tree and the noise-floor tree of same-shaped number trees (one per run).

    Dicts are summarized key by key (the keys of the first tree), lists of one length element
    by element, everything else as a leaf (see the module docstring).
    """
    first = trees[0]
    if isinstance(first, dict):
        out, floor = {}, {}
        for key in first:
            subtrees = [t[key] for t in trees if isinstance(t, dict) and key in t]
            out[key], floor[key] = summarize(subtrees)
        return out, floor
    if isinstance(first, list) and all(isinstance(t, list) and len(t) == len(first) for t in trees):
        pairs = [summarize([t[i] for t in trees]) for i in range(len(first))]
        return [p[0] for p in pairs], [p[1] for p in pairs]
    return _leaf(trees)


def _sub(floor: Any, key: Any) -> Any:
    """The floor of a subtree: a dict's or list's entry, or a scalar floor for the whole tree."""
    if isinstance(floor, dict):
        return floor.get(key, 0.0)
    if isinstance(floor, list):
        return floor[key] if isinstance(key, int) and key < len(floor) else 0.0
    return floor


def _number(old: float, new: Any, floor: Any, path: str, timing: bool, k: float) -> list[str]:
    if floor is None:  # defined in some committed runs only: any outcome is one of theirs
        return []
    if not _defined(new):
        return [f"{path}: committed {old:.6g}, now {new!r}"]
    if timing:
        factor = TOLERANCES["timing_factor"]
        if new == old or (old > 0 and new > 0 and 1 / factor <= new / old <= factor):
            return []
        return [f"{path}: committed {old:.6g}, now {new:.6g} (wall-clock; allowed ×/÷ {factor:g})"]
    rel = TOLERANCES["rel"]
    floor = float(floor) if _is_num(floor) else 0.0
    allowed = max(TOLERANCES["abs"], rel * abs(old), k * floor)
    if abs(new - old) <= allowed:
        return []
    noise = f" ± {floor:.3g} (noise floor; allowed ±{allowed:.3g})" if floor > 0 else ""
    return [f"{path}: committed {old:.6g}{noise}, now {new:.6g}"]


def compare(
    old: Any, new: Any, floor: Any = 0.0, path: str = "", timing: bool = False, k: float = K
) -> list[str]:
    """Differences between two number trees beyond the tolerances and noise floors.

    Args:
        old: The committed tree.
        new: The recomputed tree.
        floor: The committed tree's noise floors (:func:`summarize`), or one scalar floor for
            the whole tree (0: no noise, only :data:`TOLERANCES`).
        path: Where ``old`` sits in the committed tree, for the messages.
        timing: The numbers are wall-clock times (also: any path naming a cost).
        k: Noise floors a number may move (:data:`K`).

    A key in only one of the trees is a difference (a number added since the commit means:
    regenerate with ``omni-mj reproduce``); lists of equal length are compared element by
    element.
    """
    timing = timing or path.endswith("_cost_us") or "cost" in path
    if isinstance(old, dict) and isinstance(new, dict):
        diffs = []
        for key in old:
            if key not in new:
                diffs.append(f"{path}/{key}: missing in the new numbers")
            else:
                diffs += compare(old[key], new[key], _sub(floor, key), f"{path}/{key}", timing, k)
        return diffs + [
            f"{path}/{key}: not in the committed numbers" for key in new if key not in old
        ]
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        return [
            d
            for i, (a, b) in enumerate(zip(old, new, strict=True))
            for d in compare(a, b, _sub(floor, i), f"{path}/{i}", timing, k)
        ]
    if _defined(old) and (_is_num(new) or new is None):
        return _number(float(old), new, floor, path, timing, k)
    if old is None and _defined(new) and floor is None:
        return []  # "never" in the median run, a value in others: this is one of them
    if isinstance(floor, list) and not isinstance(old, list) and new in floor:
        return []  # one of the values the committed runs gave
    if old != new and not (old is None and new is None):
        return [f"{path}: committed {old!r}, now {new!r}"]
    return []


def run_all(fn: Callable[[T], R], items: Sequence[T], workers: int | None = None) -> list[R]:
    """``[fn(item) for item in items]`` on ``workers`` processes (default: one per core), in
    order; ``fn`` must be a module-level function. Fresh interpreters (spawn): never a fork of
    a process holding MuJoCo state, and started with this process's environment as it is now
    (a forkserver's children get the environment the forkserver started with)."""
    workers = min(workers or cpu_count(), len(items))
    if workers <= 1:
        return [fn(item) for item in items]
    warm()  # the workers load the compiled kernels from the cache rather than each compile them
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(fn, items))
