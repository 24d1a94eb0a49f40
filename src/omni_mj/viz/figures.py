"""Static PNG figures of an experiment's runs (paper §IV, Figs. 2–7), drawn with matplotlib.

Figures are built on :class:`matplotlib.figure.Figure` directly (Agg rendering, no pyplot, no
global state) and written atomically: to a temporary file in the output folder, then
``os.replace``-d into place, so a reader never sees a half-written PNG. Runs that stopped early
(status ``"diverged"``, ``"failed"`` or ``"interrupted"``) are drawn as far as they got, flagged
in the legend labels and explained in the figure title, and their last sample is marked with a
cross.
"""

from __future__ import annotations

import math
import os
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from omni_mj.experiment.metrics import saturated_wheel_steps
from omni_mj.experiment.results import RunResult
from omni_mj.experiment.storage import atomic_path, inside
from omni_mj.robot import kinematics
from omni_mj.robot.params import Params
from omni_mj.viz.sliding import sliding_definition

DPI = 120
_AXES = ("x", "y", "θ")
_WHEELS = ("wheel 1", "wheel 2", "wheel 3", "wheel 4")
PHI_UNIT = "N·s/m on x, y; N·m·s on θ"
"""Unit of φ̂: T_i = ½ φ̂ s_i ‖h_i‖² with ‖h_i‖ dimensionless (eq. 20)."""


def _percent(x: float) -> str:
    """``"84 %"``; below 1 % (or above 99 %) with two significant digits, never a false 0/100."""
    if 0 < x < 0.01 or 0.99 < x < 1:
        return f"{100 * x:.2g} %"
    return f"{100 * x:.0f} %"


def _window(settle_time: float | None) -> str:
    """``"for t ≥ 5 s"`` (or ``"over the whole run"``): the window of "after settling"."""
    return "over the whole run" if not settle_time else f"for t ≥ {settle_time:g} s"


def saturation_after_settling(run: RunResult, settle_time: float | None) -> float:
    """Fraction of wheel-steps clipped at ±Vs for t ≥ ``settle_time`` (NaN if none): the
    metrics' ``saturation_fraction_after_settle``, the one definition everywhere."""
    after = run.t >= (settle_time or 0.0)
    sat = saturated_wheel_steps(run)[after]
    return float(sat.mean()) if sat.size else float("nan")


def applied_generalized_force(run: RunResult, params: Params) -> np.ndarray:
    """T = B(θ) τ of the torque the motors actually applied [N, N, N·m], shape (N, 3)."""
    theta, tau = np.asarray(run.q)[:, 2], np.asarray(run.torque, dtype=float)
    return np.array(
        [kinematics.B(th, l=params.l, r=params.r) @ tk for th, tk in zip(theta, tau, strict=True)]
    ).reshape(-1, 3)


def _finite(x: np.ndarray) -> np.ndarray:
    """``x`` as float with non-finite entries replaced by NaN (drawn as gaps)."""
    x = np.asarray(x, dtype=float)
    return np.where(np.isfinite(x), x, np.nan)


def _label(run: RunResult) -> str:
    """Legend label: the controller, plus how and when it stopped if it did not complete."""
    if run.status == "completed":
        return run.controller
    end = f" at t = {run.t[-1]:.2f} s" if run.n_steps else " before the first step"
    return f"{run.controller} ({run.status}{end})"


def _title(fig: Figure, title: str, runs: Sequence[RunResult]) -> None:
    """Figure title, with one line per run that stopped early giving its reason."""
    lines = [title]
    for run in runs:
        if run.status != "completed":
            lines.append(textwrap.shorten(f"{_label(run)}: {run.reason or 'no reason given'}", 110))
    fig.suptitle("\n".join(lines), fontsize=11 if len(lines) == 1 else 9)


def _mark_end(ax: Axes, run: RunResult, x: np.ndarray, y: np.ndarray, color: str) -> None:
    """Cross at the last finite sample of a run that stopped early."""
    ok = np.isfinite(x) & np.isfinite(y)
    if run.status != "completed" and ok.any():
        i = np.flatnonzero(ok)[-1]
        ax.plot(x[i], y[i], "x", color=color, ms=9, mew=2, zorder=5)


def _legend(ax: Axes, **kwargs) -> None:
    """Legend of ``ax`` if it has labelled artists (avoids matplotlib's empty-legend warning)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kwargs)


def _new_figure(runs: Sequence[RunResult], width: float, height: float) -> Figure:
    if not runs:
        raise ValueError("no runs to plot")
    return Figure(figsize=(width, height), dpi=DPI, layout="constrained")


def _save(fig: Figure, out: str | os.PathLike[str], name: str) -> Path:
    """Write ``fig`` to ``out/name`` atomically and return the path."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    path = inside(folder, name)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png", dpi=DPI)
    return path


def plot_paths(runs: Sequence[RunResult], out: str | os.PathLike[str]) -> Path:
    """XY path of each run against its reference, one panel per controller (paper Figs. 2, 4, 6, 7).

    Args:
        runs: The runs of one experiment.
        out: Output folder (created if missing).

    Returns:
        Path of ``paths.png``.
    """
    ncols = min(len(runs), 3)
    nrows = -(-len(runs) // 3)
    fig = _new_figure(runs, 4.2 * ncols, 4.0 * nrows + 0.4)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for i, (ax, run) in enumerate(zip(axes, runs, strict=False)):
        color = f"C{i}"
        ref, q = _finite(run.q_ref), _finite(run.q)
        ax.plot(ref[:, 0], ref[:, 1], "--", color="0.45", lw=1.2, label="reference")
        ax.plot(q[:, 0], q[:, 1], color=color, lw=1.5, label="robot")
        if run.n_steps:
            ax.plot(*ref[0, :2], "s", color="0.45", ms=6, label="reference start")
            ax.plot(*q[0, :2], "o", color=color, mec="k", ms=7, label="robot start")
        _mark_end(ax, run, q[:, 0], q[:, 1], color)
        ax.set(title=_label(run), xlabel="X [m]", ylabel="Y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        _legend(ax, fontsize=7)
    for ax in axes[len(runs) :]:
        ax.set_visible(False)
    _title(fig, "Path in the XY plane", runs)
    return _save(fig, out, "paths.png")


def plot_errors(
    runs: Sequence[RunResult], out: str | os.PathLike[str], settle_time: float | None = None
) -> Path:
    """Tracking errors e = q_d − q (true state) against time, controllers overlaid, and
    ‖e_xy‖ on a log scale (the mm-level steady state a linear axis hides).

    Args:
        runs: The runs of one experiment.
        out: Output folder (created if missing).
        settle_time: Start of "after settling" [s], marked on the log panel (None: not marked).

    Returns:
        Path of ``errors.png``.
    """
    fig = _new_figure(runs, 9.0, 9.0)
    axes = fig.subplots(4, 1, sharex=True, height_ratios=(1, 1, 1, 1.4))
    for i, run in enumerate(runs):
        t, e = _finite(run.t), _finite(run.e)
        for j, ax in enumerate(axes[:3]):
            ax.plot(t, e[:, j], color=f"C{i}", lw=1.2, label=_label(run))
            _mark_end(ax, run, t, e[:, j], f"C{i}")
        norm = np.linalg.norm(e[:, :2], axis=1)
        norm[norm <= 0] = np.nan  # log scale
        axes[3].plot(t, norm, color=f"C{i}", lw=1.0)
        _mark_end(axes[3], run, t, norm, f"C{i}")
    for ax, axis, unit in zip(axes, _AXES, ("m", "m", "rad"), strict=False):
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_ylabel(f"$e_{{{axis}}}$ [{unit}]")
    if settle_time:
        axes[3].axvline(settle_time, color="0.3", ls=":", lw=1.0, label=f"t = {settle_time:g} s")
        _legend(axes[3], fontsize=8)
    axes[3].set_yscale("log")
    axes[3].set_ylabel("‖e_xy‖ [m] (log)")
    for ax in axes:
        ax.grid(alpha=0.3, which="both" if ax is axes[3] else "major")
    _legend(axes[0], fontsize=8)
    axes[-1].set_xlabel("time [s]")
    _title(fig, "Tracking error e = q_d − q; below: ‖e_xy‖ on a log scale", runs)
    return _save(fig, out, "errors.png")


def _force_panel(
    ax: Axes, run: RunResult, j: int, color: str, applied: np.ndarray | None, settle: float
) -> None:
    """One axis of T: the commanded T and, where known, the applied B(θ)τ. The y range shows
    the behaviour after ``settle`` [s] (of the applied T where known: a commanded T that dwarfs
    what the motors deliver, or a start-up spike, would hide it); what it cuts off is said."""
    T = run.diagnostics.get("T")
    if T is None or not run.n_steps:
        note = "no samples" if not run.n_steps else "no T recorded"
        ax.text(0.5, 0.5, note, ha="center", va="center", transform=ax.transAxes)
        return
    t, y = _finite(run.t), _finite(T[:, j])
    ax.plot(t, y, color=color, lw=0.8, alpha=0.55, label="commanded T")
    _mark_end(ax, run, t, y, color)
    shown = y
    if applied is not None:
        shown = _finite(applied[:, j])
        ax.plot(t, shown, color="k", lw=0.8, label="applied T = B(θ)τ")
    late = t >= settle if np.any(t >= settle) else np.ones_like(t, dtype=bool)
    span = float(np.nanmax(np.abs(shown[late]), initial=0.0))
    peak = max(
        float(np.nanmax(np.abs(y), initial=0.0)), float(np.nanmax(np.abs(shown), initial=0.0))
    )
    if span > 0 and peak > 1.6 * span:
        ax.set_ylim(-1.6 * span, 1.6 * span)
        what = "applied T" if applied is not None else "T"
        ax.text(0.99, 0.97, f"scaled to the {what} for t ≥ {settle:g} s; |T| up to {peak:.3g} "
                "off scale", ha="right", va="top", fontsize=7, transform=ax.transAxes)  # fmt: skip


def plot_generalized_forces(
    runs: Sequence[RunResult],
    out: str | os.PathLike[str],
    params: Params | None = None,
    settle_time: float | None = None,
) -> Path:
    """Generalized forces: the T each controller commands (paper Figs. 3, 5) and, given the
    plant's ``params``, the T = B(θ)τ the motors actually applied (τ: the run's torque signal).

    One row per controller, one column per axis. Runs without a ``"T"`` diagnostic get an
    empty row saying so.

    Args:
        runs: The runs of one experiment.
        out: Output folder (created if missing).
        params: The plant's parameters (r, l of B(θ) = gᵀ(θ)/r); None draws the commanded T only.
        settle_time: The y range shows t ≥ this [s] (None: the paper's 5 s).

    Returns:
        Path of ``generalized_forces.png``.
    """
    settle = 5.0 if settle_time is None else settle_time
    fig = _new_figure(runs, 12.0, 2.3 * len(runs) + 0.8)
    axes = fig.subplots(len(runs), 3, sharex=True, squeeze=False)
    for i, (row, run) in enumerate(zip(axes, runs, strict=True)):
        applied = applied_generalized_force(run, params) if params and run.n_steps else None
        for j, (ax, axis, unit) in enumerate(zip(row, _AXES, ("N", "N", "N·m"), strict=True)):
            _force_panel(ax, run, j, f"C{i}", applied, settle)
            ax.set_ylabel(f"$T_{{{axis}}}$ [{unit}]")
            ax.grid(alpha=0.3)
        row[0].set_title(_label(run), loc="left", fontsize=10)
        _legend(row[0], fontsize=7, loc="lower left")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    what = "commanded T and applied T = B(θ)τ" if params else "commanded T (controller output)"
    _title(fig, f"Generalized forces: {what}", runs)
    return _save(fig, out, "generalized_forces.png")


def plot_voltages(
    runs: Sequence[RunResult],
    out: str | os.PathLike[str],
    vs: float = 24.0,
    settle_time: float | None = None,
) -> Path:
    """Applied wheel voltages against time, one row per controller, with the ±Vs limits dashed.

    Each row states the saturation as everywhere in the testbed: the fraction of wheel-steps
    clipped at ±Vs after settling (:func:`saturation_after_settling`).

    Args:
        runs: The runs of one experiment.
        out: Output folder (created if missing).
        vs: Supply voltage bound Vs [V] (``inf``: an unlimited supply, no limit lines).
        settle_time: Start of "after settling" [s] (None: the whole run).

    Returns:
        Path of ``voltages.png``.
    """
    fig = _new_figure(runs, 10.0, 2.2 * len(runs) + 0.8)
    axes = fig.subplots(len(runs), 1, sharex=True, squeeze=False)[:, 0]
    for ax, run in zip(axes, runs, strict=True):
        t, v = _finite(run.t), _finite(run.voltage)
        for k, wheel in enumerate(_WHEELS):
            ax.plot(t, v[:, k], color=f"C{k}", lw=0.9, label=wheel)
        for sign in (-1.0, 1.0) if math.isfinite(vs) else ():
            ax.axhline(sign * vs, color="k", ls="--", lw=1.0, label="±Vs" if sign > 0 else None)
        title = _label(run)
        sat = saturation_after_settling(run, settle_time) if run.n_steps else float("nan")
        if np.isfinite(sat):
            title += (
                f" — clipped at ±Vs in {_percent(sat)} of the wheel-steps {_window(settle_time)}"
            )
        ax.set_title(title, loc="left", fontsize=10)
        if math.isfinite(vs):
            lo, hi = np.nanmin(v, initial=-vs), np.nanmax(v, initial=vs)
            ax.set_ylim(1.1 * min(lo, -vs), 1.1 * max(hi, vs))
        ax.set_ylabel("voltage [V]")
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=5, fontsize=8)
    axes[-1].set_xlabel("time [s]")
    supply = f"Vs = {vs:g} V" if math.isfinite(vs) else "no supply limit"
    _title(fig, f"Wheel terminal voltages ({supply}); saturation = wheel-steps clipped", runs)
    return _save(fig, out, "voltages.png")


def plot_sliding(
    runs: Sequence[RunResult],
    out: str | os.PathLike[str],
    s_bounds: Mapping[str, float] | None = None,
) -> Path:
    """‖s‖ against time (log scale) with ultimate bounds, and φ̂ for the runs that have it.

    Args:
        runs: The runs of one experiment.
        out: Output folder (created if missing).
        s_bounds: Optional label → bound on ‖s‖, e.g. ``{"spac": 0.122}`` for the paper's
            √(n/(2 K_min)); drawn as horizontal lines (in the colour of the run of that label).

    Returns:
        Path of ``sliding.png``.
    """
    with_phi = [(i, r) for i, r in enumerate(runs) if "phi_hat" in r.diagnostics]
    fig = _new_figure(runs, 9.0, 6.5 if with_phi else 4.0)
    axes = fig.subplots(2 if with_phi else 1, 1, sharex=True, squeeze=False)[:, 0]
    colors = {r.controller: f"C{i}" for i, r in enumerate(runs)}
    ax = axes[0]
    for i, run in enumerate(runs):
        s = run.diagnostics.get("s")
        if s is not None:
            t, norm = _finite(run.t), _finite(np.linalg.norm(_finite(s), axis=1))
            norm[norm <= 0] = np.nan  # log scale
            ax.plot(t, norm, color=f"C{i}", lw=1.0, label=_label(run))
            _mark_end(ax, run, t, norm, f"C{i}")
    groups: dict[float, list[str]] = {}  # controllers sharing a bound get one line
    for label, bound in (s_bounds or {}).items():
        if np.isfinite(bound) and bound > 0:
            groups.setdefault(float(bound), []).append(label)
    for bound, labels in groups.items():
        color = colors.get(labels[0], "0.3") if len(labels) == 1 else "0.3"
        text = f"bound √(n/2K_min) = {bound:.3g} ({', '.join(labels)})"
        ax.axhline(bound, color=color, ls="--", lw=1.2, label=text)
    ax.set_yscale("log")
    ax.set_ylabel("‖s‖, ‖σ‖ [m/s, rad/s]")
    ax.grid(alpha=0.3, which="both")
    _legend(ax, fontsize=8)
    if with_phi:
        for i, run in with_phi:
            t, phi = _finite(run.t), _finite(run.diagnostics["phi_hat"])
            axes[1].plot(t, phi, color=f"C{i}", lw=1.2, label=_label(run))
            _mark_end(axes[1], run, t, phi, f"C{i}")
        axes[1].set_ylabel(f"φ̂ [{PHI_UNIT}]")
        axes[1].grid(alpha=0.3)
        _legend(axes[1], fontsize=8)
    axes[-1].set_xlabel("time [s]")
    defined = sorted({d for r in runs if (d := sliding_definition(r.controller))})
    what = "; ".join(defined) if defined else "as each controller defines it"
    title = f"Each controller's own sliding variable: {what}"
    _title(fig, title + ("; below: the adaptive estimate φ̂" if with_phi else ""), runs)
    return _save(fig, out, "sliding.png")


def make_all(
    runs: Sequence[RunResult],
    out: str | os.PathLike[str],
    *,
    vs: float = 24.0,
    s_bounds: Mapping[str, float] | None = None,
    settle_time: float | None = None,
    params: Params | None = None,
) -> list[Path]:
    """Draw every figure of an experiment into ``out``.

    Args:
        runs: The runs of one experiment (one per controller).
        out: Output folder (created if missing).
        vs: Supply voltage bound Vs [V] for the voltage figure.
        s_bounds: Optional label → bound on ‖s‖ for the sliding figure.
        settle_time: Start of "after settling" [s] (saturation window, error panel).
        params: The plant's parameters, for the applied T = B(θ)τ.

    Returns:
        Paths of the PNGs written.
    """
    return [
        plot_paths(runs, out),
        plot_errors(runs, out, settle_time=settle_time),
        plot_generalized_forces(runs, out, params=params, settle_time=settle_time),
        plot_voltages(runs, out, vs=vs, settle_time=settle_time),
        plot_sliding(runs, out, s_bounds=s_bounds),
    ]
