"""The model-validation report made readable: the summary table and ``validation.png``.

Both read what :func:`omni_mj.paper.validation.models.run_validation` computed; neither computes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from omni_mj.experiment.storage import atomic_path

__all__ = ["figure", "summary"]


def figure(path: Path, meas: np.ndarray, preds: dict[str, np.ndarray], dt: float) -> None:
    """``validation.png``: period-mean q̈ per axis, measured vs predicted (first 3 s) and a scatter.

    Args:
        path: The PNG (written atomically).
        meas: Measured period-mean q̈, shape (n, 3).
        preds: Per model name (``"derived/mjcf"``, ``"paper/mjcf"``, ...) its prediction (n, 3).
        dt: Control period [s].
    """
    fig = Figure(figsize=(11, 8), dpi=110, layout="constrained")
    axs = fig.subplots(3, 2, width_ratios=[2.5, 1])
    n = min(len(meas), round(3.0 / dt))
    t = np.arange(n) * dt
    for i, (axis, unit) in enumerate((("x", "m/s²"), ("y", "m/s²"), ("theta", "rad/s²"))):
        ax, sc = axs[i]
        ax.plot(t, meas[:n, i], "k", lw=1.5, label="MuJoCo")
        for name, style in (("derived/mjcf", "C0--"), ("paper/mjcf", "C3:")):
            ax.plot(t, preds[name][:n, i], style, lw=1.2, label=name)
        lim = 1.5 * np.abs(meas[:n, i]).max()
        ax.set(ylim=(-lim, lim), ylabel=f"q̈ {axis} [{unit}]")
        sc.plot(meas[:, i], preds["derived/mjcf"][:, i], ".", ms=2, color="C0")
        lo, hi = meas[:, i].min(), meas[:, i].max()
        sc.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        sc.set(xlabel="measured", ylabel="derived/mjcf")
    axs[0, 0].legend(fontsize=8, loc="upper right")
    axs[-1, 0].set_xlabel("t [s] (period means; paper/mjcf clipped)")
    fig.suptitle("q̈ averaged over each control period: nominal models vs MuJoCo")
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fig.savefig(fh, format="png")


def summary(report: dict[str, Any]) -> str:
    """Readable multi-line table of a :func:`run_validation` report."""
    c, s, en = report["config"], report["slip"], report["energy"]
    lines = [
        f"model validation: {c['duration']:.1f} s, step {c['physics_step'] * 1e3:g} ms, period "
        f"{c['control_period'] * 1e3:g} ms, seed {c['seed']}, plant {c['plant']}",
        f"NRMSE = {c['nrmse']}",
        "skew = max sᵀ(Ḋ−2C)s / (‖s‖²‖D‖) [1/s] (the paper's proof needs ≤ 0)",
        f"{'model':<15}{'NRMSE x':>9}{'y':>9}{'θ':>9}{'all':>9}{'corr x':>8}{'y':>7}{'θ':>7}"
        f"{'skew':>9}",
    ]
    for name, m in report["models"].items():
        e, r = m["nrmse"], m["correlation"]
        lines.append(
            f"{name:<15}{e['x']:>9.3g}{e['y']:>9.3g}{e['theta']:>9.3g}{e['overall']:>9.3g}"
            f"{r['x']:>8.3f}{r['y']:>7.3f}{r['theta']:>7.3f}{m['skew']['max_positive']:>9.3g}"
        )
    for name, e in report["comparison"].items():
        lines.append(
            f"  derived/mjcf {name + ':':<20} NRMSE x {e['x']:.3f}  y {e['y']:.3f}  "
            f"θ {e['theta']:.3f}"
        )
    lines += [
        f"wheel slip: RMS {s['rms'] * 1e3:.2f} mm/s, max {s['max'] * 1e3:.1f} mm/s (limit "
        f"{s['limit'] * 1e3:.0f}: {'ok' if s['ok'] else 'SLIPPING'}); peak rim force "
        f"{s['rim_force_use_max']:.2f}·μmg/4, peak motor torque {s['torque_use_max']:.2f}·rμmg/4",
        f"kinetic energy ½q̇ᵀDq̇ / MuJoCo: {en['ratio']:.4f} (without roller spin "
        f"{en['ratio_without_roller_spin']:.4f}); per sample |err| median "
        f"{en['rel_err_median']:.4f}, p95 {en['rel_err_p95']:.4f}",
        f"ride height {report['ride_height'] * 1e3:.2f} mm; steady drive (body frame):",
    ]
    for d in report["steady"]:
        v, f = d["body_velocity"], d["force"]
        lines.append(
            f"  v = [{v[0]:.3f} m/s, {v[1]:.3f} m/s, {v[2]:.3f} rad/s]: unmodelled force "
            f"[{f[0]:.2f} N, {f[1]:.2f} N, {f[2]:.2f} N m], rolling radius "
            f"{d['rolling_radius'] * 1e3:.2f} mm, {d['contacts']:.2f} contacts"
        )
    return "\n".join(lines)
