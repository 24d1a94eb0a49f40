"""``omni-mj``: the command line.

Every user error (bad file, bad field, bad flag) is reported as one line naming the field and
what is allowed, with exit status 2 and no traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import NoReturn

from omni_mj import resources
from omni_mj.errors import ArgumentError, ConfigError
from omni_mj.experiment import config, pipeline, runner
from omni_mj.experiment.config import MAX_PHYSICS_STEP, MIN_PHYSICS_STEP
from omni_mj.paper import reproduce, validation
from omni_mj.sweep import run as sweep
from omni_mj.sweep.run import add_sweep_parser
from omni_mj.viz.artifacts import artifacts

EXPERIMENTS_DIR = resources.experiments_dir()
DEMO_FILE = EXPERIMENTS_DIR / "paper_a_exact.toml"
FLAGS = {
    "only": "--controller",
    "out": "--out",
    "backend": "--backend",
    "workers": "--workers",
    "address": "--address",
}
"""The option of each library argument that the CLI passes on (see ArgumentError)."""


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


def _existing_file(value: str) -> Path:
    """A path that exists; what else is wrong with it (a directory, a device…) the library says
    in one line when it reads the file."""
    path = Path(value)
    try:
        if not path.exists():
            raise argparse.ArgumentTypeError(f"no such file: {value}")
    except OSError as exc:  # e.g. a name too long for the file system
        raise argparse.ArgumentTypeError(f"cannot read {value}: {exc.strerror}") from None
    return path


def _existing_dir(value: str) -> Path:
    path = Path(value)
    try:
        exists = path.exists()
    except OSError as exc:  # e.g. a name too long for the file system
        raise argparse.ArgumentTypeError(f"cannot read {value}: {exc.strerror}") from None
    if not exists:
        raise argparse.ArgumentTypeError(f"no such run folder: {value}")
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{value} is not a folder, so not a run folder")
    return path


def _positive_float(value: str) -> float:
    try:
        x = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {value!r}") from None
    if not (x > 0 and x != float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {value!r}")
    return x


def _seed(value: str) -> int:
    try:
        x = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number ≥ 0, got {value!r}") from None
    if x < 0:
        raise argparse.ArgumentTypeError(f"must be a whole number ≥ 0, got {value!r}")
    return x


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, like every other error of the CLI."""

    def error(self, message: str) -> NoReturn:
        where = self.prog.removeprefix("omni-mj").strip()
        hint = f"omni-mj {where} --help" if where else "omni-mj --help"
        message = " ".join(message.split())  # argparse's own messages may span lines
        self.exit(2, f"omni-mj: error: {where + ': ' if where else ''}{message} (see {hint})\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for tests)."""
    parser = _Parser(
        prog="omni-mj",
        description="MuJoCo testbed for trajectory tracking of a four-omniwheel robot "
        "(SPAC and baselines).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="run an experiment file and write a run folder")
    run.add_argument("file", type=_existing_file, help="experiment file (TOML)")
    run.add_argument("--out", type=Path, help="run folder (default: runs/<experiment name>)")
    run.add_argument("--controller", help="run only the controller with this label or type")
    run.add_argument("--no-record", action="store_true", help="skip the Rerun recording")
    run.add_argument("--no-figures", action="store_true", help="skip the figures")

    demo = sub.add_parser("demo", help="run the headline experiment (paper §IV.A)")
    demo.add_argument("--out", type=Path, default=Path("runs/demo"), help="run folder")

    check = sub.add_parser(
        "check", help="validate an experiment file and its reference's feasibility"
    )
    check.add_argument("file", type=_existing_file)

    val = sub.add_parser("validate-model", help="nominal models against the MuJoCo plant")
    val.add_argument("--out", type=Path, default=Path("runs/validate-model"))
    val.add_argument("--seed", type=_seed, default=0)
    val.add_argument("--duration", type=_positive_float, default=20.0, help="seconds of excitation")
    val.add_argument(
        "--physics-step", type=_positive_float, default=0.001, help="MuJoCo timestep [s]"
    )

    repro = sub.add_parser(
        "reproduce", help="check every claim of the paper; write docs/reproduction"
    )
    repro.add_argument("--out", type=Path, help="report folder (default: docs/reproduction)")
    repro.add_argument(
        "--check", action="store_true", help="recompute and compare with the committed numbers"
    )
    repro.add_argument(
        "--fast", action="store_true", help="with --check: only scenario A's SPAC and TSMC"
    )

    rep = sub.add_parser("replay", help="open a run's recording in the Rerun viewer")
    rep.add_argument("run_dir", type=_existing_dir, help="a run folder written by 'omni-mj run'")
    rep.add_argument("--web", action="store_true", help="serve the web viewer instead")

    add_sweep_parser(sub)
    return parser


def _cmd_run(file: Path, out: Path | None, only: str | None, record: bool, figures: bool) -> int:

    cfg = config.load(file)
    cfg.select(only)  # an unknown --controller is refused before anything is announced
    out = out or Path("runs") / cfg.name
    print(f"omni-mj: running {cfg.name} ({file}) -> {out}", file=sys.stderr)
    saved = pipeline.run_and_save(
        cfg,
        out,
        only=only,
        artifacts=artifacts(
            cfg, record=record and cfg.outputs.record, figures=figures and cfg.outputs.figures
        ),
        progress=_Progress(),
    )
    result, folder = saved.result, saved.folder
    assert result is not None
    print(f"\nrun folder: {folder}")
    after = f"t ≥ {cfg.metrics.settle_time:g} s"
    print(
        f"  {'controller':<12} {'status':<11} {'pos RMSE':>9} {'RMSE ' + after:>13} "
        f"{'saturated ' + after:>17}"
    )
    for label, m in saved.metrics.items():
        sat = 100 * m.saturation_fraction_after_settle
        print(
            f"  {label:<12} {m.status:<11} {m.position_rmse:>8.4f}m "
            f"{m.position_rmse_after_settle:>12.4f}m {sat:>15.1f} %"
        )
        if m.reason:
            print(f"    stopped: {m.reason}")
    if not result.feasibility.feasible:
        print(
            "omni-mj: warning: the reference is infeasible for this robot and ran only because "
            f"of run_anyway = true: {result.feasibility.describe()}",
            file=sys.stderr,
        )
    if (folder / "figures").is_dir():
        print(f"figures:   {folder / 'figures'}")
    if (folder / "recording.rrd").is_file():
        prog = sys.argv[0] if sys.argv[0].endswith("omni-mj") else "omni-mj"
        print(f"recording: {folder / 'recording.rrd'}")
        print(f"  open it: {prog} replay {folder}    (or --web for the browser viewer)")
    if any(r.status == "interrupted" for r in result.runs):
        return 130  # as for a Ctrl-C anywhere else
    return 0 if all(r.status == "completed" for r in result.runs) else 1


def _cmd_check(file: Path) -> int:

    cfg = config.load(file)
    feas = runner.prepare(cfg).feasibility
    if feas.feasible:
        print(f"{file}: valid; {feas.describe()}")
    else:  # prepare() refuses an infeasible reference unless the file says run_anyway
        print(f"{file}: valid, but the reference is infeasible (run_anyway = true): "
              f"{feas.describe()}")  # fmt: skip
    return 0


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

    out = args.out or reproduce.REPORT_DIR
    if args.fast and not args.check:
        raise ConfigError("--fast goes with --check (the committed report is always the full one)")
    if args.check:
        diffs = reproduce.check(out, fast=args.fast)
        for line in diffs:
            print(f"  differs: {line}")
        print(
            f"{len(diffs)} numbers differ beyond the tolerances"
            if diffs
            else "report numbers reproduced"
        )
        return 1 if diffs else 0
    numbers = reproduce.reproduce(out)
    for row in numbers["claims"]:
        print(f"  {row['verdict']:<10} {row['claim']}")
    print(f"report: {out / 'REPORT.md'}")
    return 0


def _cmd_replay(run_dir: Path, web: bool) -> int:
    from omni_mj.viz import recording

    rrd = run_dir / "recording.rrd"
    if not rrd.is_file():
        raise ConfigError(f"{run_dir} has no recording.rrd (was it run with --no-record?)")
    if not web and sys.platform.startswith("linux"):
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ConfigError(
                "no display for the native viewer (DISPLAY and WAYLAND_DISPLAY are unset); "
                f"use: omni-mj replay {run_dir} --web, then open http://localhost:9090"
            )
    proc = recording.open_viewer(rrd, web=web)
    return proc.wait()


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``omni-mj``; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "run":
            return _cmd_run(
                args.file, args.out, args.controller, not args.no_record, not args.no_figures
            )
        if args.command == "demo":
            return _cmd_run(DEMO_FILE, args.out, None, True, True)
        if args.command == "check":
            return _cmd_check(args.file)
        if args.command == "validate-model":
            return _cmd_validate(args)
        if args.command == "reproduce":
            return _cmd_reproduce(args)
        if args.command == "sweep":
            return sweep.main_cli(args)
        return _cmd_replay(args.run_dir, args.web)
    except ArgumentError as exc:  # the library names its argument; the user typed a flag
        flag = FLAGS.get(exc.argument, exc.argument)
        print(f"omni-mj: error: {flag}: {exc}", file=sys.stderr)
        return 2
    except ConfigError as exc:
        print(f"omni-mj: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("omni-mj: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
