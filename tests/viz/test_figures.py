"""Tests of the static figures: synthetic runs (one diverged early) rendered to PNG.

These are smoke tests, not checks of the plotted content: they assert that the expected figures
are written as valid PNG files (PNG signature) of non-trivial size (> 10 kB), atomically, and
that missing diagnostics, empty or diverged runs and failed saves are handled. Nothing here
checks what the figures show (curves, axes, values).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from omni_mj.errors import WriteError
from omni_mj.experiment.results import RunResult
from omni_mj.viz import figures
from omni_mj.viz.figures import make_all, plot_sliding

DT = 0.01
N = 600
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
NAMES = {"paths.png", "errors.png", "generalized_forces.png", "voltages.png", "sliding.png"}


def _run(controller: str, scale: float, extra: dict[str, np.ndarray]) -> RunResult:
    """A unit-circle reference tracked with an analytic, decaying error."""
    rng = np.random.default_rng(len(controller))
    t = np.arange(N) * DT
    q_ref = np.column_stack([np.cos(t), np.sin(t), t + np.pi / 2])
    decay = np.exp(-t)
    e = scale * np.column_stack([0.3 * decay, -0.2 * decay, 0.1 * decay * np.cos(3 * t)])
    s = e * 45.0 + 0.01 * rng.standard_normal((N, 3))
    voltage_request = 30.0 * decay[:, None] * np.cos(t[:, None] + np.arange(4)) + 5.0
    diagnostics = {
        "e": e,
        "edot": -e,
        "s": s,
        "T": 100.0 * s,
        "tau": rng.standard_normal((N, 4)),
        "voltage_request": voltage_request,
        "saturated": np.abs(voltage_request) > 24.0,
        **extra,
    }
    return RunResult(
        controller=controller,
        t=t,
        q=q_ref - e,
        qdot=np.zeros((N, 3)),
        q_ref=q_ref,
        qdot_ref=np.zeros((N, 3)),
        qddot_ref=np.zeros((N, 3)),
        wheel_speed=np.zeros((N, 4)),
        voltage=np.clip(voltage_request, -24.0, 24.0),
        torque=np.zeros((N, 4)),
        current=np.zeros((N, 4)),
        slip=np.zeros((N, 4)),
        qpos=np.zeros((N // 10, 8)),
        qpos_t=t[::10],
        diagnostics=diagnostics,
        compute_us=np.full(N, 12.0),
        control_period=DT,
    )


@pytest.fixture()
def runs() -> list[RunResult]:
    t = np.arange(N) * DT
    spac = _run("spac", 1.0, {"phi_hat": 2.0 * (1.0 - np.exp(-t))})
    rbf = _run("rbf_smc", 1.5, {"w_norm": np.abs(np.sin(t))[:, None] * np.ones(3)})
    smc = _run("smc", 2.0, {}).truncated(N // 3)
    smc.status, smc.reason = "diverged", "robot tipped over (tilt 41° > 30°)"
    smc.q[-5:] = np.nan  # a run that blew up ends in non-finite values
    smc.diagnostics["s"][-1] = np.inf
    return [spac, rbf, smc]


def _assert_pngs(paths: list[Path], folder: Path) -> None:
    assert {p.name for p in paths} == NAMES
    for path in paths:
        assert path.parent == folder and path.is_file()
        assert path.read_bytes()[:8] == PNG_MAGIC
        assert path.stat().st_size > 10_000
    assert sorted(p.name for p in folder.iterdir()) == sorted(NAMES)  # no temp files left


def test_make_all_writes_valid_pngs(tmp_path: Path, runs: list[RunResult]) -> None:
    out = tmp_path / "figs"  # created on demand
    paths = make_all(runs, out, vs=24.0, s_bounds={"spac": 0.122})
    _assert_pngs(paths, out)


def test_make_all_overwrites_and_handles_missing_diagnostics(
    tmp_path: Path, runs: list[RunResult]
) -> None:
    (tmp_path / "sliding.png").write_bytes(b"stale")  # replaced, not appended to
    bare = runs[1]
    bare.diagnostics = {}  # no s, T, saturated, phi_hat
    empty = runs[0].truncated(0)
    empty.status, empty.reason = "interrupted", "stopped by user"
    paths = make_all([bare, empty], tmp_path, s_bounds={"other": 0.2})
    _assert_pngs(paths, tmp_path)


def test_an_unlimited_supply_draws_no_limit_lines(tmp_path: Path, runs: list[RunResult]) -> None:
    paths = make_all(runs, tmp_path, vs=float("inf"), s_bounds={"spac": 0.122})  # the ode plant
    _assert_pngs(paths, tmp_path)


def test_no_runs_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no runs"):
        plot_sliding([], tmp_path)
    assert not list(tmp_path.iterdir())


def test_failed_save_leaves_no_temp_file(
    tmp_path: Path, runs: list[RunResult], monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken(self, fname, **kwargs):
        fname.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(figures.Figure, "savefig", broken)
    with pytest.raises(WriteError, match=r"cannot write .*errors\.png: disk full"):
        figures.plot_errors(runs, tmp_path)
    assert not list(tmp_path.iterdir())
