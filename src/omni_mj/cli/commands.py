"""What each ``omni-mj`` command does, once its arguments are parsed (:mod:`omni_mj.cli.parser`).

Results go to stdout (one JSON object with ``--json``); progress, notes and warnings to stderr
(``--quiet`` keeps only warnings there). Errors propagate as ConfigError to
:func:`omni_mj.cli.main`, which prints them as one line.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from omni_mj import resources
from omni_mj.cli.evaluate import cmd_evaluate
from omni_mj.errors import ConfigError
from omni_mj.experiment import config, pipeline, runner, storage
from omni_mj.experiment.config import MAX_PHYSICS_STEP, MIN_PHYSICS_STEP
from omni_mj.paper.map import run as map_run
from omni_mj.paper.report import reproduce
from omni_mj.paper.validation import models as validation
from omni_mj.sweep import run as sweep
from omni_mj.sweep.backends import Record, check_options
from omni_mj.viz.artifacts import artifacts, live_stream

EXPERIMENTS_DIR = resources.experiments_dir()
DEMO_FILE = EXPERIMENTS_DIR / "paper_a_exact.toml"
HEADLINE = ("position_rmse", "position_rmse_after_settle", "saturation_fraction_after_settle")
"""The metrics of each controller in ``run --json`` (all of them are in ``metrics.json``)."""


class _Progress:
    """A one-line progress bar on stderr (a line per quarter when stderr is not a terminal)."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.last: dict[str, int] = {}
        self.t0 = time.perf_counter()

    def __call__(self, label: str, fraction: float, final: bool = False) -> None:
        pct = int(fraction * 100)
        stopped = " (stopped)" if final and fraction < 1.0 else ""
        if self.tty:
            bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
            end = "\n" if final else ""
            line = f"\r  {label:<10} [{bar}] {pct:3d}%{stopped}"
            print(line, end=end, file=sys.stderr, flush=True)
        elif final or pct // 25 != self.last.get(label, -1):
            if final and self.last.get(label) == pct // 25 and not stopped:
                return  # "100%" was printed already
            self.last[label] = pct // 25
            print(f"  {label:<10} {pct:3d}%{stopped}", file=sys.stderr, flush=True)


def _note(args: argparse.Namespace, text: str) -> None:
    """An informational line on stderr, unless ``--quiet``."""
    if not args.quiet:
        print(text, file=sys.stderr)


def _overall(statuses: Sequence[str]) -> str:
    if all(s == "completed" for s in statuses):
        return "completed"
    return (
        "interrupted"
        if "interrupted" in statuses
        else next(s for s in statuses if s != "completed")
    )


def _shown(value: float, spec: str, unit: str) -> str:
    """A metric for the run table; "-" where it is undefined (NaN: a run that stopped before
    its first step, or before the settle time)."""
    return f"{value:{spec}}{unit}" if math.isfinite(value) else "-"


def _print_run_table(saved: pipeline.SavedRun, settle: float) -> None:
    after = f"t ≥ {settle:g} s"
    print(f"\nrun folder: {saved.folder}")
    print(
        f"  {'controller':<12} {'status':<11} {'pos RMSE':>9} {'RMSE ' + after:>13} "
        f"{'saturated ' + after:>17}"
    )
    for label, m in saved.metrics.items():
        sat = _shown(100 * m.saturation_fraction_after_settle, ".1f", " %")
        rmse, after_settle = (
            _shown(m.position_rmse, ".3g", "m"),
            _shown(m.position_rmse_after_settle, ".3g", "m"),
        )
        print(f"  {label:<12} {m.status:<11} {rmse:>9} {after_settle:>13} {sat:>17}")
        if m.reason:
            print(f"    {'failed' if m.status == 'failed' else 'stopped'}: {m.reason}")
        traceback = saved.folder / "tracebacks" / f"{label}.txt"
        if m.status == "failed" and traceback.is_file():
            print(f"    traceback: {traceback}")
    if (saved.folder / "figures").is_dir():
        print(f"figures:   {saved.folder / 'figures'}")
    if (saved.folder / "recording.rrd").is_file():
        prog = sys.argv[0] if sys.argv[0].endswith("omni-mj") else "omni-mj"
        print(f"recording: {saved.folder / 'recording.rrd'}")
        print(f"  open it: {prog} replay {saved.folder}    (or --web for the browser viewer)")


def _cmd_run(args: argparse.Namespace, file: Path, only: str | None) -> int:
    cfg = config.load(file)
    labels = [c.label for c in cfg.select(only)]  # an unknown --controller is refused first
    out = args.out or Path("runs") / cfg.name
    connect = getattr(args, "connect", None)
    live = getattr(args, "live", False) or connect is not None
    on_chunk = live_stream(labels, connect) if live else None
    where = f", live to {connect or 'a viewer on 127.0.0.1:9876'}" if on_chunk else ""
    _note(args, f"omni-mj: running {cfg.name} ({file}) -> {out}{where}")
    record = not getattr(args, "no_record", False) and cfg.outputs.record
    figures = not getattr(args, "no_figures", False) and cfg.outputs.figures
    saved = pipeline.run_and_save(
        cfg,
        out,
        only=only,
        artifacts=artifacts(cfg, record=record, figures=figures),
        progress=None if args.quiet else _Progress(),
        on_chunk=on_chunk,
    )
    result = saved.result
    assert result is not None
    statuses = [r.status for r in result.runs]
    if getattr(args, "json", False):
        runs = {
            label: {"type": m.type, "status": m.status, "reason": m.reason}
            | {k: getattr(m, k) for k in HEADLINE}
            for label, m in saved.metrics.items()
        }
        summary: dict[str, object] = {"status": _overall(statuses), "experiment": cfg.name}
        summary |= {"run_folder": str(saved.folder), "feasible": result.feasibility.feasible}
        print(json.dumps(storage.jsonable({**summary, "runs": runs})))
    else:
        _print_run_table(saved, cfg.metrics.settle_time)
    if not result.feasibility.feasible:
        print(
            "omni-mj: warning: the reference is infeasible for this robot and ran only because "
            f"of run_anyway = true: {result.feasibility.describe()}",
            file=sys.stderr,
        )
    if "interrupted" in statuses:
        return 130  # as for a Ctrl-C anywhere else
    return 0 if all(s == "completed" for s in statuses) else 1


def _cmd_check(args: argparse.Namespace) -> int:
    cfg = config.load(args.file)
    prepared = runner.prepare(cfg)
    feas = prepared.feasibility
    for why in prepared.broken.values():  # the file is valid; the plugin is not
        print(f"omni-mj: warning: {why}: its run will fail", file=sys.stderr)
    if args.json:
        summary: dict[str, object] = {
            "status": "valid",
            "file": str(args.file),
            "experiment": cfg.name,
        }
        summary |= {"feasible": feas.feasible, "feasibility": dataclasses.asdict(feas)}
        summary |= {"broken_controllers": dict(prepared.broken)}
        print(json.dumps(storage.jsonable(summary)))
    elif feas.feasible:
        print(f"{args.file}: valid; {feas.describe()}")
    else:  # prepare() refuses an infeasible reference unless the file says run_anyway
        print(
            f"{args.file}: valid, but the reference is infeasible (run_anyway = true): "
            f"{feas.describe()}"
        )
    return 1 if prepared.broken else 0


def _cmd_validate(args: argparse.Namespace) -> int:
    if not MIN_PHYSICS_STEP <= args.physics_step <= MAX_PHYSICS_STEP:
        raise ConfigError(
            f"--physics-step must be ≤ {MAX_PHYSICS_STEP} s for stable contacts and "
            f"≥ {MIN_PHYSICS_STEP:g} s (smaller steps only cost time), got {args.physics_step}"
        )
    report = validation.run_validation(
        out=args.out, seed=args.seed, duration=args.duration, physics_step=args.physics_step
    )
    print(validation.summary(report))
    print(f"report: {args.out / 'validation.json'}")
    if not report["slip"]["ok"]:
        print(
            "omni-mj: warning: the wheels slipped during the excitation, so the no-slip models "
            "do not apply and the errors above are not a validation",
            file=sys.stderr,
        )
        return 1
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    out = args.out or reproduce.report_dir()
    if args.map:
        code = map_run.main_map(args.check, args.fast, out)
        if code == 0 and not args.check and reproduce.rerender(out) is not None:
            print(f"report: {out / 'REPORT.md'} (judged again with this map: its ladder)")
        return code
    if args.fast and not args.check:
        raise ConfigError("--fast goes with --check (the committed report is always the full one)")
    if args.check:
        diffs = reproduce.check(out, fast=args.fast)
        reproduce.print_check(diffs, "report numbers")
        return 1 if diffs else 0
    numbers = reproduce.reproduce(out)
    for row in numbers["claims"]:
        print(f"  {row['verdict']:<10} {row['claim']}")
    print(f"report: {out / 'REPORT.md'}")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from omni_mj.viz import recording

    rrd = args.run_dir / "recording.rrd"
    if not rrd.is_file():
        raise ConfigError(f"{args.run_dir} has no recording.rrd (was it run with --no-record?)")
    if not args.web and sys.platform.startswith("linux"):
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ConfigError(
                "no display for the native viewer (DISPLAY and WAYLAND_DISPLAY are unset); "
                f"use: omni-mj replay {args.run_dir} --web, then open http://localhost:9090"
            )
    if args.web:
        recording.check_port_free(args.port)  # before the viewer starts: one clear line
        _note(args, f"omni-mj: web viewer on http://127.0.0.1:{args.port} (Ctrl-C stops it)")
    return recording.open_viewer(rrd, web=args.web, port=args.port).wait()


def _cmd_sweep(args: argparse.Namespace) -> int:
    spec = sweep.load_sweep(args.file)
    check_options(args.backend, args.workers, args.address, args.batch)
    out = args.out or Path("runs") / "sweeps" / spec.name
    _note(args, f"omni-mj: sweep {spec.name}: {len(spec.cells)} cells ({args.file}) -> {out}")
    for warning in sweep.warnings(spec):
        print(f"omni-mj: warning: {warning}", file=sys.stderr)

    def report(done: int, total: int, record: Record) -> None:
        cell = f"{record['cell_id']} {record['axes']} seed {record['seed']}"
        same = record.get("same_as")
        cost = f"same experiment as {same}" if same else f"{record['wall_time_s']:.1f} s"
        took = f"{record['status']} ({cost})"
        _note(args, f"  [{done}/{total}] {cell}: {took}")
        if record["status"] == "failed":  # a warning: shown under --quiet too
            print(f"    failed: {record['reason']}", file=sys.stderr)

    result = sweep.run_sweep(
        spec,
        out,
        workers=args.workers,
        backend=args.backend,
        address=args.address,
        progress=report,
        batch=args.batch,
        notice=lambda text: _note(args, f"omni-mj: {text}"),
    )
    statuses = [m["status"] for r in result.records for m in r["runs"].values()]
    done = f"{result.computed} cells computed, {result.skipped} already done"
    if result.same:
        done += f" ({result.same} of those computed now the same experiment as another cell)"
    print(f"sweep {spec.name}: {done}, {result.wall_time_s:.1f} s")
    print("  runs: " + ", ".join(f"{s} {statuses.count(s)}" for s in sorted(set(statuses))))
    print(f"table:   {result.table}")
    print(f"figures: {out / 'figures'} ({len(result.figures)} PNG)")
    return 0 if all(s == "completed" for s in statuses) else 1


def _cmd_experiments() -> int:
    uses: tuple[tuple[resources.Kind, str], ...] = (
        ("experiment", "run NAME"),
        ("sweep", "sweep NAME"),
    )
    for kind, use in uses:
        items = resources.bundled(kind)
        print(f"{kind}s (omni-mj {use}; omni-mj init NAME copies one to edit):")
        width = max((len(b.name) for b in items), default=0)
        for b in items:
            print(f"  {b.name:<{width}}  {b.description or '(no description)'}")
    return 0


def _cmd_init(args: argparse.Namespace) -> int:
    written = resources.copy_bundled(args.name, args.dir)
    for path in written:
        print(f"wrote {path}")
    kind = next(b.kind for b in resources.bundled() if b.name == args.name)
    _note(args, f"edit it, then: omni-mj {'sweep' if kind == 'sweep' else 'run'} {written[0]}")
    return 0


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "run": lambda a: _cmd_run(a, a.file, a.controller),
    "demo": lambda a: _cmd_run(a, DEMO_FILE, None),
    "check": _cmd_check,
    "validate-model": _cmd_validate,
    "reproduce": _cmd_reproduce,
    "replay": _cmd_replay,
    "sweep": _cmd_sweep,
    "evaluate": cmd_evaluate,
    "experiments": lambda a: _cmd_experiments(),
    "init": _cmd_init,
}
"""Each command's function: parsed arguments → exit status (errors propagate to ``main``)."""
