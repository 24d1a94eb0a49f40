"""The ``omni-mj`` argument parser: every command, flag and argument type, with help text.

Argument types check what can be checked without reading a file (a number's range, a folder's
existence, a bundled experiment's name) and raise ``argparse.ArgumentTypeError``, which argparse
reports as one line with exit status 2.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

from omni_mj import resources
from omni_mj.bench.run import CELLS_DIR
from omni_mj.bench.suite import MAX_SEEDS, MIN_SEEDS
from omni_mj.errors import ConfigError
from omni_mj.sweep.backends import BACKENDS
from omni_mj.viz.artifacts import grpc_url

__all__ = ["DEFAULT_WEB_PORT", "build_parser"]

DEFAULT_WEB_PORT = 9090
"""The web viewer's HTTP port unless ``replay --web --port N`` (Rerun's own default)."""

Commands = Any  # argparse's private _SubParsersAction


def _bundled(kind: resources.Kind) -> Callable[[str], Path]:
    """An existing file, else the bundled experiment (or sweep) of that name."""

    def find(value: str) -> Path:
        try:
            return resources.find(value, kind)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return find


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


def _viewer_address(value: str) -> str:
    try:
        return grpc_url(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _whole(value: str, low: int, high: int | None, what: str) -> int:
    try:
        x = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {what}, got {value!r}") from None
    if x < low or (high is not None and x > high):
        raise argparse.ArgumentTypeError(f"must be {what}, got {value!r}")
    return x


def _seed(value: str) -> int:
    return _whole(value, 0, None, "a whole number ≥ 0")


def _port(value: str) -> int:
    return _whole(value, 1, 65535, "a port number from 1 to 65535")


def _bench_seeds(value: str) -> int:
    return _whole(value, MIN_SEEDS, MAX_SEEDS, f"a whole number from {MIN_SEEDS} to {MAX_SEEDS}")


def _workers(value: str) -> int:
    return _whole(value, 1, None, "a whole number ≥ 1")


def _quiet(default: bool | str) -> argparse.ArgumentParser:
    """``-q/--quiet``, accepted before and after the command: the main parser's default is
    False, a command's is SUPPRESS, so that it does not undo ``omni-mj -q run`` (two parents:
    argparse shares a parent's action objects, defaults included)."""
    parent = argparse.ArgumentParser(add_help=False)
    parent.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        default=default,
        help="no progress or notes on stderr (warnings and errors still go there)",
    )
    return parent


def _add_run(command: Callable[..., argparse.ArgumentParser]) -> None:
    run = command("run", "run an experiment file and write a run folder")
    run.add_argument(
        "file",
        type=_bundled("experiment"),
        help="experiment file (TOML), or the name of a bundled one (see: omni-mj experiments)",
    )
    run.add_argument("--out", type=Path, help="run folder (default: runs/<experiment name>)")
    run.add_argument("--controller", help="run only the controller with this label or type")
    run.add_argument("--no-record", action="store_true", help="skip the Rerun recording")
    run.add_argument("--no-figures", action="store_true", help="skip the figures")
    run.add_argument(
        "--json", action="store_true", help="print one JSON object on stdout (status, metrics)"
    )
    run.add_argument(
        "--live",
        action="store_true",
        help="stream the run to a Rerun viewer while it goes (spawns one on 127.0.0.1:9876, or "
        "uses the one there); the run folder's recording is written as without it",
    )
    run.add_argument(
        "--connect",
        type=_viewer_address,
        metavar="ADDR",
        help="with --live (implied): stream to the Rerun viewer at ADDR instead: PORT, HOST:PORT "
        "or rerun+http://HOST:PORT/proxy",
    )
    demo = command("demo", "run the headline experiment (paper §IV.A, bundled paper_a_exact)")
    demo.add_argument("--out", type=Path, default=Path("runs/demo"), help="run folder")
    check = command("check", "validate an experiment file and its reference's feasibility")
    check.add_argument(
        "file", type=_bundled("experiment"), help="experiment file (TOML) or bundled name"
    )
    check.add_argument(
        "--json", action="store_true", help="print one JSON object on stdout (feasibility)"
    )


def _add_paper(command: Callable[..., argparse.ArgumentParser]) -> None:
    val = command("validate-model", "nominal models against the MuJoCo plant")
    val.add_argument("--out", type=Path, default=Path("runs/validate-model"), help="folder")
    val.add_argument("--seed", type=_seed, default=0, help="seed of the excitation (default 0)")
    val.add_argument("--duration", type=_positive_float, default=20.0, help="seconds of excitation")
    val.add_argument(
        "--physics-step", type=_positive_float, default=0.001, help="MuJoCo timestep [s]"
    )
    repro = command("reproduce", "check every claim of the paper; write the report")
    repro.add_argument(
        "--out",
        type=Path,
        help="report folder (default: docs/reproduction in a checkout, else ./reproduction)",
    )
    repro.add_argument(
        "--check", action="store_true", help="recompute and compare with the committed numbers"
    )
    repro.add_argument(
        "--fast", action="store_true", help="with --check: only scenario A's SPAC and TSMC"
    )
    repro.add_argument(
        "--map",
        action="store_true",
        help="the claim map (experiments/map/claim_map.toml): MAP.md, map.json, heat maps; "
        "with --fast its stated subset",
    )


def _add_sweep(command: Callable[..., argparse.ArgumentParser]) -> None:
    p = command("sweep", "run a sweep file: a grid of experiments × seeds, in parallel")
    p.add_argument(
        "file",
        type=_bundled("sweep"),
        help="sweep file (TOML), or the name of a bundled one (see: omni-mj experiments)",
    )
    p.add_argument("--out", type=Path, help="output folder (default: runs/sweeps/<sweep name>)")
    p.add_argument("--workers", type=int, help="parallel workers (default: all local cores)")
    p.add_argument(
        "--backend", default="process", help=f"one of {', '.join(BACKENDS)} (default: process)"
    )
    p.add_argument(
        "--address", help="Ray cluster address (default: start a local, loopback-only instance)"
    )
    p.add_argument(
        "--batch",
        type=int,
        help="cells stepped together per batch (default: one batch per worker, at most 32)",
    )


def _add_evaluate(command: Callable[..., argparse.ArgumentParser]) -> None:
    ev = command(
        "evaluate",
        "score a controller against the bundled ones on the benchmark suite (docs/benchmark.md)",
    )
    ev.add_argument(
        "controller",
        nargs="?",
        metavar="CONTROLLER",
        help="a bundled controller, an installed plugin's entry-point name, "
        "'package.module:Class' or a named variant of the report (spac_leak, tsmc_aw, ...)",
    )
    ev.add_argument(
        "--against",
        metavar="A,B,...",
        help="the controllers to compare with, comma-separated (default: every bundled "
        "controller as printed: spac, tsmc, rbf_smc, ctc, pid_ff, lqr, mpc)",
    )
    ev.add_argument(
        "--fast",
        action="store_true",
        help="the fast subset: the circle and the square at the operating point and under "
        f"1.5F, {MIN_SEEDS} seeds, 3 s runs (about 2 minutes on 2 cores)",
    )
    ev.add_argument(
        "--seeds",
        type=_bench_seeds,
        metavar="N",
        help=f"seeds per cell, paired across controllers ({MIN_SEEDS}-{MAX_SEEDS}; default 16, "
        f"{MIN_SEEDS} with --fast)",
    )
    ev.add_argument(
        "--out",
        type=Path,
        help="scorecard folder (default: runs/evaluate/<label>); with --all: the leaderboard's "
        "(default: docs/benchmark in a checkout, else ./benchmark)",
    )
    ev.add_argument(
        "--all",
        action="store_true",
        help="the leaderboard: every bundled controller and named variant, ranked per "
        "condition family (LEADERBOARD.md, leaderboard.json)",
    )
    ev.add_argument(
        "--check",
        action="store_true",
        help="with --all --fast: recompute the fast leaderboard and compare it with the "
        "committed one, within its noise floors",
    )
    ev.add_argument("--workers", type=_workers, help="parallel workers (default: all local cores)")
    ev.add_argument(
        "--cells",
        type=Path,
        default=CELLS_DIR,
        help="the cell cache, shared by every scorecard and the leaderboard (default: "
        f"{CELLS_DIR}; a finished cell is never recomputed by the same code)",
    )


def _add_files(command: Callable[..., argparse.ArgumentParser]) -> None:
    rep = command("replay", "open a run's recording in the Rerun viewer")
    rep.add_argument("run_dir", type=_existing_dir, help="a run folder written by 'omni-mj run'")
    rep.add_argument("--web", action="store_true", help="serve the web viewer instead")
    rep.add_argument(
        "--port",
        type=_port,
        default=DEFAULT_WEB_PORT,
        help=f"with --web: the viewer's HTTP port on 127.0.0.1 (default {DEFAULT_WEB_PORT})",
    )
    command("experiments", "list the bundled experiments and sweeps with their descriptions")
    init = command("init", "copy a bundled experiment (or sweep) into a folder, to edit")
    init.add_argument("name", help="a name listed by 'omni-mj experiments'")
    init.add_argument(
        "dir", nargs="?", type=Path, default=Path("."), help="folder (default: the current one)"
    )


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
        parents=[_quiet(False)],
    )
    parser.add_argument(
        "--version",
        action="version",
        version=f"omni-mj {resources.version()}",
        help="print omni-mj's version and exit",
    )
    sub: Commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    quiet = _quiet(argparse.SUPPRESS)

    def command(name: str, text: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=text, description=text, parents=[quiet])

    for add in (_add_run, _add_paper, _add_sweep, _add_evaluate, _add_files):
        add(command)
    return parser
