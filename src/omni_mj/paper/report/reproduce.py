"""``omni-mj reproduce``: every claim of the paper checked by one command.

Runs the paper's two scenarios (all controllers, plus named variants), the same two in the
paper's own world (the claim map's ladder rung 0: SPAC and TSMC on the ``ode`` plant), the
nominal-model validation, a long parameter-drift run — each :data:`~omni_mj.paper.noise.RUNS`
times, unperturbed and with last-bit perturbations of the start pose, for every number's noise
floor (:mod:`omni_mj.paper.report.runs`) — and the controller cost benchmark; derives a verdict
per claim from the median numbers; writes ``docs/reproduction/REPORT.md``, its figures, and
``claims.json`` (the median numbers, their ``noise_floor`` tree and the environment's
``fingerprint``), and the README's headline block (:mod:`omni_mj.paper.report.headline`).
``--check`` recomputes the numbers the same way and passes when every verdict
is the committed one and every number lies within its noise floor
(:func:`omni_mj.paper.noise.compare`); ``--fast`` restricts that to scenario A's SPAC and TSMC
(what the test suite runs).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from omni_mj import resources
from omni_mj.errors import ConfigError
from omni_mj.experiment import storage
from omni_mj.fingerprint import fingerprint
from omni_mj.paper import noise
from omni_mj.paper.committed import Check, print_check, report_dir
from omni_mj.paper.cost import controller_costs
from omni_mj.paper.report import claims
from omni_mj.paper.report import render as report
from omni_mj.paper.report.headline import update_readme
from omni_mj.paper.report.ladder_evidence import ladder_evidence
from omni_mj.paper.report.runs import (
    Job,
    Measured,
    fast_jobs,
    measured,
    paper_world_config,
    scenario_config,
)
from omni_mj.paper.report.settings import COST_VARIANTS, FAST, KEYS, SCENARIOS, VARIANTS

__all__ = [
    "COST_VARIANTS",
    "FAST",
    "KEYS",
    "SCENARIOS",
    "VARIANTS",
    "Check",
    "check",
    "compare",
    "paper_world_config",
    "print_check",
    "report_dir",
    "reproduce",
    "rerender",
    "run_cost",
    "scenario_config",
]

compare = noise.compare


def _jobs(out: Path) -> dict[str, Job]:
    """Every experiment of the report, named by where its numbers go (``group/key``)."""
    jobs = {f"scenarios/{k}": Job("scenario", k, None, out) for k in SCENARIOS}
    jobs.update({f"paper_world/{k}": Job("paper_world", k, None, out) for k in SCENARIOS})
    jobs.update(drift=Job("drift", figures=out), validation=Job("validation", figures=out))
    return jobs


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    """``{"scenarios/A": x, "drift": y}`` → ``{"scenarios": {"A": x}, "drift": y}``."""
    tree: dict[str, Any] = {}
    for name, value in flat.items():
        group, _, key = name.partition("/")
        if key:
            tree.setdefault(group, {})[key] = value
        else:
            tree[group] = value
    return tree


def run_cost() -> dict[str, dict[str, float]]:
    """Compute cost of SPAC and RBF-SMC per step, timed apart from the simulation [µs]."""
    return controller_costs(COST_VARIANTS, steps=5000, repeats=5)


def reproduce(out: Path | None = None, runs: int = noise.RUNS) -> dict[str, Any]:
    """Run everything ``runs`` times and write the report, its figures and ``claims.json``
    into ``out`` (default: :func:`report_dir`)."""
    out = report_dir() if out is None else out
    out.mkdir(parents=True, exist_ok=True)
    m = measured(_jobs(out), runs)
    numbers = _nest(m.numbers)
    numbers["cost"] = run_cost()
    numbers["noise_floor"] = {"runs": runs, "k": noise.K, **_nest(m.floors)}
    numbers["fingerprint"] = fingerprint()
    return _write(out, numbers)


def _write(out: Path, numbers: dict[str, Any]) -> dict[str, Any]:
    """Judge ``numbers`` (with the committed map's ladder) and write claims.json, REPORT.md and,
    for the checkout's own report, the README's headline block."""
    numbers["map_ladder"] = ladder_evidence(_committed_map(out))
    numbers["claims"] = claims.verdicts(numbers)
    storage.write_json(out / "claims.json", numbers)
    numbers = storage.read_json(out / "claims.json")  # render what a reader of the file gets
    with storage.atomic_path(out / "REPORT.md") as tmp:
        tmp.write_text(report.render(numbers), encoding="utf-8")
    root = resources.checkout_root()
    if root is not None and out.resolve() == report_dir().resolve():
        update_readme(root / "README.md", numbers)  # the headline block: one source
    return numbers


def rerender(out: Path | None = None) -> dict[str, Any] | None:
    """Judge the committed numbers in ``out`` again and rewrite REPORT.md (and the headline)
    without recomputing them: after the claim map changed (its ladder feeds a verdict's
    reason). None when there is no ``claims.json`` with noise floors to judge."""
    out = report_dir() if out is None else out
    path = out / "claims.json"
    if not path.is_file():
        return None
    numbers = storage.read_json(path)
    if "noise_floor" not in numbers:
        return None
    return _write(out, numbers)


def _committed_map(out: Path) -> dict[str, Any] | None:
    """The full claim map committed beside the report (``map.json``'s ``full``), if any: its
    ladder is evidence for the §IV.B cause sentence
    (:mod:`omni_mj.paper.report.ladder_evidence`)."""
    path = out / "map.json"
    return storage.read_json(path).get("full") if path.is_file() else None


def _merged(committed: Any, new: Any) -> Any:
    """``committed`` with every number of ``new`` in its place (dicts merged key by key)."""
    if isinstance(committed, dict) and isinstance(new, dict):
        return {k: _merged(committed[k], new[k]) if k in new else committed[k] for k in committed}
    return new


def _verdict_changes(committed: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """Verdicts that the recomputed numbers, in place of the committed ones, change."""
    merged = _merged({k: v for k, v in committed.items() if k != "claims"}, new)
    lines = []
    for old, new in zip(committed["claims"], claims.verdicts(merged), strict=True):
        if old["verdict"] != new["verdict"]:
            lines.append(
                f"verdict of {old['claim']!r}: committed {old['verdict']}, now {new['verdict']}"
            )
    return lines


def check(
    out: Path | None = None,
    fast: bool = False,
    runs: int = noise.RUNS,
    perturbation: int | None = None,
) -> Check:
    """Recompute (each experiment ``runs`` times) and judge against the committed
    ``claims.json`` in ``out`` (default: :func:`report_dir`): every verdict the committed one,
    every number within its noise floor (:func:`omni_mj.paper.noise.compare`).

    ``perturbation`` (tests: another machine's bits) replaces the committed runs' seeds by
    ``perturbation`` … ``perturbation + runs − 1`` (:func:`~omni_mj.paper.report.runs.measured`).

    Returns:
        The differences (empty: reproduced); ``.environment`` lists how the committed
        fingerprint differs from this machine's.
    """
    out = report_dir() if out is None else out
    committed_path = out / "claims.json"
    if not committed_path.is_file():
        raise ConfigError(
            f"no committed report numbers at {committed_path}; run 'omni-mj reproduce'"
        )
    committed = storage.read_json(committed_path)
    if "noise_floor" not in committed:
        raise ConfigError(
            f"{committed_path} has no noise floors (made by an older omni_mj); "
            "run 'omni-mj reproduce' to regenerate it"
        )
    jobs = fast_jobs() if fast else {k: replace(j, figures=None) for k, j in _jobs(out).items()}
    m: Measured = measured(jobs, runs, first_seed=perturbation)
    new = _nest(m.numbers)
    if not fast:
        new["cost"] = run_cost()
    floors = committed["noise_floor"]
    old = {g: _subset(committed[g], new[g]) for g in new}
    diffs = compare(storage.jsonable(old), storage.jsonable(new), floors)
    return Check(diffs + _verdict_changes(committed, new), committed.get("fingerprint"))


def _subset(committed: Any, new: Any) -> Any:
    """The part of a committed tree that was recomputed (``--fast``: some scenarios and
    controllers; their setup and context are not recomputed, so not compared)."""
    if isinstance(committed, dict) and isinstance(new, dict):
        return {k: _subset(committed[k], new[k]) for k in new if k in committed}
    return committed
