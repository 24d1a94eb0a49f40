"""Model validation: the nominal models' q̈ against the MuJoCo plant (DESIGN §3, §7).

The plant is driven open loop with seeded, band-limited random terminal voltages held constant
per control period ``T``. Per period the *measured* mean acceleration ``(q̇(t+T) − q̇(t))/T`` is
compared with each model's :meth:`~omni_mj.robot.dynamics.NominalModel.forward_voltage` prediction
averaged over the *same* window: the model is evaluated on the measured state (q, q̇, measured
wheel speeds φ̇ for the back-EMF) before every physics step of the period, and these predictions
are averaged, which is what the integrator sums. Comparing a period mean with a prediction made
at the start of the period only (``comparison.period_start``) is biased: the yaw time constant
``D_θθ/C_θθ`` ≈ 15 ms (translation ≈ 70 ms) is comparable with the 10 ms period, so q̈ changes
much within one period. MuJoCo's instantaneous ``qacc`` against the model at the same state
(``comparison.instantaneous_qacc``) is about as close as the period means: the roller-contact
noise is small; what matters is comparing like with like. Nor does the integrator matter: the
NRMSE at a 0.2 ms ``implicitfast`` step equals that at 1 ms to 0.1 point, so no correction for
its implicit damping is applied.

Excitation. ``duration`` is split into episodes of ≈ :data:`EPISODE` s, each starting at rest at a
stratified random heading (θ covers [−π, π) without a steady yaw rate, see below) with a 0.25 s
raised-cosine fade-in. Every wheel gets band-limited Gaussian noise in :data:`HF_BAND` whose peak
voltage ``V_hf`` puts the stall torque ``Kt n V_hf / Ra`` at :data:`TRACTION_FRACTION` of
``r μ N_min`` (the axle torque at which the least-loaded wheel slips; N from force and moment
balance, :func:`omni_mj.experiment.feasibility.static_wheel_loads`), plus a
:data:`LF_BAND` part of zero common mode (translation only) and peak :data:`LF_PEAK` for speed.
That no wheel slips is *verified*: the report gives RMS and maximum of ``physics.wheel_slip()``
over every physics step (soft-contact creep is a few mm/s, gross slip > 0.1 m/s; the claim is
``max < SLIP_LIMIT``) and the largest rim force ``(τ − Fv φ̇ − Jw φ̈)/r`` over ``μ N_min``.

Why no steady yaw: the plant's wheels carry two roller rows at ``l ± 12 mm``. When the robot
turns, both rows touch during each roller hand-over and slide against each other: a ≈ 0.6–0.8
N m yaw friction (:func:`steady_drive`) that no no-slip model contains; and the lever arm of each
wheel's force alternates between ``l ∓ 12 mm`` with the roller hand-over. ``yaw_rate`` adds a
steady rotation to show the effect on the prediction.

NRMSE = RMSE / standard deviation of the measured signal, per axis; ``overall`` = RMS of the three
axes. The report also holds correlation coefficients, ``sᵀ(Ḋ − 2C)s`` residuals, the
kinetic-energy check ``½ q̇ᵀ D q̇`` against MuJoCo's ``energy[1]`` (with and without the roller
spin), the ride height, and :func:`steady_drive`'s residual forces and rolling radius.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from omni_mj.errors import ConfigError
from omni_mj.experiment import perturb
from omni_mj.experiment.feasibility import static_wheel_loads
from omni_mj.experiment.storage import inside, output_folder, write_json
from omni_mj.paper.validation.render import figure, summary
from omni_mj.robot import dynamics
from omni_mj.robot import kinematics as kin
from omni_mj.robot.motor import motor_voltage
from omni_mj.robot.params import Params
from omni_mj.sim import plant as plant_mod
from omni_mj.sim.model_params import params_from_model
from omni_mj.sim.physics import OmniPhysics

__all__ = ["run_validation", "steady_drive", "summary"]

AXES = ("x", "y", "theta")
EPISODE = 4.0
"""Target episode length [s]; each episode starts at rest at a new heading."""
TRACTION_FRACTION = 0.5
"""Peak stall torque of the high-band noise as a fraction of ``r μ N_min``."""
HF_BAND = (0.5, 40.0)
"""Band of the per-wheel noise [Hz] (the yaw corner is ≈ 10 Hz, the translation's ≈ 2 Hz)."""
LF_BAND = (0.2, 1.0)
"""Band of the zero-common-mode (translation) noise [Hz]."""
LF_PEAK = 2.0
"""Peak of the translation noise [V] (≈ 0.1 m/s)."""
SLIP_LIMIT = 0.03
"""Largest wheel slip [m/s] still counted as rolling (≈ 3 % of the 0.94 m/s top rim speed)."""
MODELS: tuple[tuple[dynamics.ModelName, str], ...] = (
    ("derived", "mjcf"),
    ("derived", "table1"),
    ("paper", "mjcf"),
    ("paper", "table1"),
)
"""Evaluated (model, parameter source) pairs, reported as ``"model/source"``."""


def _band(rng: np.random.Generator, n: int, dt: float, band: tuple[float, float]) -> np.ndarray:
    """Gaussian noise (n, 4) limited to ``band`` [Hz] by FFT masking, each column peak 1."""
    spec = np.fft.rfft(rng.standard_normal((n, 4)), axis=0)
    f = np.fft.rfftfreq(n, dt)
    spec[(f < band[0]) | (f > band[1])] = 0.0
    x = np.fft.irfft(spec, n, axis=0)
    return x / np.maximum(np.abs(x).max(axis=0), 1e-12)


def _excitation(rng: np.random.Generator, n: int, dt: float, v_hf: float, v_c: float) -> np.ndarray:
    """Voltages (n, 4) [V] of one episode: noise + common-mode ``v_c``, faded in over 0.25 s."""
    lf = _band(rng, n, dt, LF_BAND)
    lf -= lf.mean(axis=1, keepdims=True)  # zero common mode: no yaw torque
    lf *= LF_PEAK / max(np.abs(lf).max(), 1e-12)
    ramp = np.clip(np.arange(n) * dt / 0.25, 0.0, 1.0)
    v = v_hf * _band(rng, n, dt, HF_BAND) + lf + v_c
    return v * (0.5 - 0.5 * np.cos(np.pi * ramp))[:, None]


def _reset(physics: OmniPhysics, heading: float) -> None:
    """Home keyframe (at rest on the floor), turned to ``heading`` [rad]; forward() included."""
    with physics.reset_context():
        mujoco.mj_resetDataKeyframe(physics.model.ptr, physics.data.ptr, 0)
        physics.data.qpos[3:7] = [math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)]


def _nrmse(pred: np.ndarray, meas: np.ndarray) -> dict[str, float]:
    e = np.sqrt(np.mean((pred - meas) ** 2, axis=0)) / np.std(meas, axis=0)
    return {**dict(zip(AXES, e.tolist(), strict=True)), "overall": float(np.sqrt(np.mean(e**2)))}


def _corr(pred: np.ndarray, meas: np.ndarray) -> dict[str, float]:
    return {a: float(np.corrcoef(pred[:, i], meas[:, i])[0, 1]) for i, a in enumerate(AXES)}


def _skew(
    model: dynamics.NominalModel, q: np.ndarray, qd: np.ndarray, rng: np.random.Generator
) -> dict[str, float]:
    """``sᵀ(Ḋ − 2C)s`` for one random ``s`` per state (q, qd of shape (n, 3)).

    ``max_positive``/``min``: divided by ``‖s‖² ‖D‖₂`` [1/s]; the paper's proof needs ≤ 0.
    ``skewness``: max ``|sᵀAs| / (‖s‖² ‖A‖₂)`` ∈ [0, 1] for ``A = Ḋ − 2C``, 0 iff A is skew;
    ``coriolis_skewness``: the same with ``C`` minus its θ̇ = 0 (damping) part.
    """
    rel, sk, skc = [], [], []
    for qi, qdi in zip(q, qd, strict=True):
        s = rng.standard_normal(3)
        ss = float(s @ s)
        a = model.D_dot(qi, qdi) - 2.0 * model.C(qi, qdi)
        a_cor = a + 2.0 * model.C(qi, qdi * [1.0, 1.0, 0.0])
        r = dynamics.skew_residual(model, qi, qdi, s)
        rel.append(r / (ss * float(np.linalg.norm(model.D(qi), 2))))
        sk.append(abs(r) / (ss * max(float(np.linalg.norm(a, 2)), 1e-300)))
        skc.append(abs(float(s @ a_cor @ s)) / (ss * max(float(np.linalg.norm(a_cor, 2)), 1e-300)))
    return {"max_positive": max(rel), "min": min(rel), "skewness": max(sk),
            "coriolis_skewness": max(skc)}  # fmt: skip


STEADY_CASES = (
    (0.3, 0.0, 0.0),
    (0.0, 0.3, 0.0),
    (0.0, 0.0, 0.25),
    (0.0, 0.0, 0.5),
    (0.0, 0.0, 1.0),
)
"""Body-frame velocities [m/s, m/s, rad/s] of :func:`steady_drive`."""


def steady_drive(model: mujoco.MjModel, cases: tuple = STEADY_CASES) -> list[dict[str, Any]]:
    """What the no-slip model misses at constant velocity.

    For each body velocity the wheels get the voltage that balances the axle friction at the
    no-slip wheel speeds (``motor_voltage(Fv φ̇, φ̇)``); after 0.5 s, averages over ≥ 1 s and ≥ 4
    roller hand-overs (the result depends on the rollers' phase): the body
    velocity reached, the body-frame generalized force the wheels deliver,
    ``Rᵀ(θ) gᵀ (τ − Fv φ̇) / r`` [N, N, N m] (the derived model predicts 0: no acceleration, no
    resistance besides ``Fv``), the kinematic rolling radius ``Σ (g q̇)_k φ̇_k / Σ φ̇_k²`` [m] and
    the mean number of roller contacts (4 = one per wheel; more: both rows touch).
    """
    p, physics = params_from_model(model), OmniPhysics.from_mj_model(model)
    steps = round(1.0 / model.opt.timestep)
    out = []
    for vb in cases:
        _reset(physics, 0.0)
        w0 = kin.g(0.0, l=p.l, alpha=p.alpha) @ np.asarray(vb, dtype=float) / p.r
        physics.data.ctrl[:] = motor_voltage(p.Fv * w0, w0, p)
        physics.step(steps // 2)
        acc = []
        pitch = math.pi / 8  # wheel angle between roller hand-overs [rad]
        for _ in range(round(steps * max(1.0, 4 * pitch / np.abs(w0).min()) / 5)):
            physics.step(5)  # sample every 5th step
            q, qd, w = physics.pose(), physics.velocity(), physics.wheel_speeds()
            g = kin.g(q[2], l=p.l, alpha=p.alpha)
            force = kin.rotation(q[2]).T @ g.T @ (physics.motor_torques() - p.Fv * w) / p.r
            acc.append([*kin.rotation(q[2]).T @ qd, *force, (g @ qd) @ w, w @ w, physics.data.ncon])
        m = np.mean(acc, axis=0)
        out.append({"body_velocity": m[0:3], "force": m[3:6], "rolling_radius": m[6] / m[7],
                    "contacts": m[8]})  # fmt: skip
    return out


def _simulate(model: mujoco.MjModel, volts: np.ndarray, headings: np.ndarray, sub: int) -> dict:
    """Drive the plant. Per period i and pre-step state j ≤ sub: ``q``, ``qd`` (n, sub+1, 3),
    ``w`` (n, sub+1, 4); per step: ``slip``, ``tau`` (n, sub, 4); per period start: ``inst``
    (MuJoCo's qacc, world frame, (n, 3)) and ``extra`` (KE, KE without roller spin, height)."""
    physics = OmniPhysics.from_mj_model(model)
    d, n, per_ep = physics.data, len(volts), len(volts) // len(headings)
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
    rollers = [model.jnt_dofadr[j] for j in range(model.njnt) if "roller" in model.joint(j).name]
    rec = {k: np.zeros((n, sub + 1, w)) for k, w in (("q", 3), ("qd", 3), ("w", 4))}
    rec.update(slip=np.zeros((n, sub, 4)), tau=np.zeros((n, sub, 4)))
    rec.update(inst=np.zeros((n, 3)), extra=np.zeros((n, 3)))
    mv = np.zeros(model.nv)
    for i in range(n):
        if i % per_ep == 0:
            _reset(physics, headings[i // per_ep])
        v = d.qvel.copy()
        v[rollers] = 0.0
        mujoco.mj_mulM(model, d.ptr, mv, v)
        rec["extra"][i] = d.energy[1], 0.5 * v @ mv, physics.height()
        d.ctrl[:] = volts[i]
        for j in range(sub + 1):
            rec["q"][i, j], rec["qd"][i, j] = physics.pose(), physics.velocity()
            rec["w"][i, j] = physics.wheel_speeds()
            if j == sub:
                break
            physics.step()  # leaves qacc/actuator forces of state j, kinematics of state j+1
            rec["slip"][i, j], rec["tau"][i, j] = physics.wheel_slip(), physics.motor_torques()
            if j == 0:
                rec["inst"][i] = *d.qacc[0:2], (d.xmat[base].reshape(3, 3) @ d.qacc[3:6])[2]
    return rec


def run_validation(
    out: Path | None = None,
    *,
    seed: int = 0,
    duration: float = 20.0,
    physics_step: float = 0.001,
    control_period: float = 0.01,
    plant: str | plant_mod.PlantVariant = "nominal",
    yaw_rate: float = 0.0,
    perturbation: int | None = None,
) -> dict[str, Any]:
    """Validate the nominal models against the MuJoCo plant (see the module docstring).

    Args:
        out: Folder for ``validation.json`` and ``validation.png`` (atomic writes); None: none.
        seed: Seed of ``np.random.default_rng`` (voltages, headings, skew test vectors).
        duration: Seconds of excitation (≥ 1), split into episodes of ≈ :data:`EPISODE` s.
        physics_step: MuJoCo timestep [s]; must divide ``control_period``.
        control_period: Zero-order hold of the voltages and averaging window [s].
        plant: Plant preset name or variant; the ``mjcf`` parameters are read from it.
        yaw_rate: Steady yaw rate [rad/s] added by a common-mode voltage (0: none).
        perturbation: A perturbation seed (:mod:`omni_mj.experiment.perturb`): every
            episode's start heading moves by its 1e-12 rad (None: none), for the noise floor.

    Returns:
        The report, as written to ``validation.json``: ``models[name]`` with ``nrmse``,
        ``correlation``, ``skew``; ``comparison`` (derived/mjcf against three ways of comparing);
        ``slip``, ``energy``, ``ride_height``, ``steady`` (:func:`steady_drive`), ``motion``,
        ``config``, ``params``.

    Raises:
        ConfigError: ``duration`` < 1 s, ``physics_step`` does not divide ``control_period``,
            or ``out`` is a file or a non-empty folder without ``validation.json``.
    """
    sub = _substeps(duration, physics_step, control_period)
    if out is not None:
        output_folder(Path(out), "validation.json", "model-validation")
    model = plant_mod.load_model(plant)
    model.opt.timestep = physics_step
    model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    rng, pp = np.random.default_rng(seed), params_from_model(model)
    exc = _design_excitation(model, pp, rng, duration, control_period, yaw_rate)
    headings = exc.headings
    if perturbation is not None:
        headings = headings + perturb.offset(perturbation)[2]
    rec = _simulate(model, exc.volts, headings, sub)
    qd0 = rec["qd"][:, 0]
    meas = (rec["qd"][:, -1] - qd0) / control_period
    params = {"mjcf": pp, "table1": Params.table1()}
    report, preds = _model_errors(rec, exc.volts, meas, params, seed)
    report.update(
        slip=_slip_report(rec, pp, exc.grip, control_period),
        energy=_energy_report(rec, pp),
        ride_height=float(rec["extra"][:, 2].mean()),
        motion={"speed_max": float(np.hypot(qd0[:, 0], qd0[:, 1]).max()),
                "yaw_rate_rms": float(np.sqrt(np.mean(qd0[:, 2] ** 2))),
                "measured_std": dict(zip(AXES, meas.std(axis=0).tolist(), strict=True))},
        steady=steady_drive(model),
        config={"seed": seed, "duration": len(exc.volts) * control_period,
                "physics_step": physics_step, "control_period": control_period,
                "plant": str(plant), "integrator": int(model.opt.integrator),
                "yaw_rate": yaw_rate, **_excitation_config(exc)},
        params={k: v.to_dict() for k, v in params.items()},
    )  # fmt: skip
    if out is not None:
        write_json(inside(out, "validation.json"), report)
        figure(inside(out, "validation.png"), meas, preds, control_period)
    return report


def _substeps(duration: float, physics_step: float, control_period: float) -> int:
    """Physics steps per control period; ConfigError unless it is a whole number and ≥ 1 s."""
    sub = round(control_period / physics_step)
    if not (duration >= 1.0 and sub >= 1 and abs(sub * physics_step - control_period) < 1e-9):
        raise ConfigError(
            "validation needs duration >= 1 s and control_period a multiple of physics_step, "
            f"got duration={duration!r}, control_period={control_period!r}, "
            f"physics_step={physics_step!r}"
        )
    return sub


@dataclasses.dataclass(frozen=True)
class _Excitation:
    volts: np.ndarray
    """Terminal voltages per control period [V], shape (n, 4)."""
    headings: np.ndarray
    """Start heading of each episode [rad], shape (episodes,)."""
    grip: float
    """Friction limit of the least-loaded wheel [N]."""
    v_hf: float
    """Peak voltage of the high-band noise [V]."""


def _design_excitation(
    model: mujoco.MjModel,
    pp: Params,
    rng: np.random.Generator,
    duration: float,
    control_period: float,
    yaw_rate: float,
) -> _Excitation:
    """The episodes' headings and voltages, scaled to the grip (see the module docstring)."""
    # [N]: the least-loaded wheel's friction limit (static loads by force and moment balance)
    grip = model.geom("floor").friction[0] * float(static_wheel_loads(pp).min())
    v_hf = TRACTION_FRACTION * grip * pp.r * pp.Ra / (pp.Kt * pp.n)
    w_c = pp.l * yaw_rate / pp.r
    n_ep = max(1, round(duration / EPISODE))
    per_ep = round(duration / control_period / n_ep)
    headings = -math.pi + 2 * math.pi * (np.arange(n_ep) + rng.uniform(size=n_ep)) / n_ep
    v_c = float(motor_voltage(pp.Fv * w_c, w_c, pp))
    volts = np.concatenate([_excitation(rng, per_ep, control_period, v_hf, v_c) for _ in headings])
    return _Excitation(volts, headings, grip, v_hf)


def _excitation_config(exc: _Excitation) -> dict[str, Any]:
    """The excitation's part of the report's ``config``."""
    return {"headings": exc.headings, "hf_peak_voltage": exc.v_hf, "hf_band": HF_BAND,
            "lf_peak_voltage": LF_PEAK, "lf_band": LF_BAND, "grip_per_wheel": exc.grip,
            "nrmse": "RMSE / std(measured); overall = RMS of axes"}  # fmt: skip


def _model_errors(
    rec: dict, volts: np.ndarray, meas: np.ndarray, params: dict[str, Params], seed: int
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Each model's period-mean q̈ against ``meas``: the report's ``models`` and ``comparison``.

    Returns:
        The report so far (``models``, ``comparison``) and each model's predictions (n, 3).
    """
    q0, qd0 = rec["q"][:, 0], rec["qd"][:, 0]
    sub = rec["slip"].shape[1]
    every = max(1, len(q0) // 200)  # skew residual on ≤ 200 states
    report: dict[str, Any] = {"models": {}}
    preds = {}
    for kind, src in MODELS:
        mdl, name = dynamics.make_nominal(kind, params[src]), f"{kind}/{src}"
        pr = np.zeros((len(volts), sub, 3))
        for i, j in np.ndindex(len(volts), sub):
            pr[i, j] = mdl.forward_voltage(
                rec["q"][i, j], rec["qd"][i, j], volts[i], rec["w"][i, j]
            )
        preds[name] = pr.mean(axis=1)
        skew = _skew(mdl, q0[::every], qd0[::every], np.random.default_rng(seed + 1))
        report["models"][name] = {"nrmse": _nrmse(preds[name], meas), "skew": skew,
                                  "correlation": _corr(preds[name], meas)}  # fmt: skip
        if name == "derived/mjcf":
            report["comparison"] = {
                "instantaneous_qacc": _nrmse(pr[:, 0], rec["inst"]),
                "period_start": _nrmse(pr[:, 0], meas),
                "period_mean": report["models"][name]["nrmse"],
            }
    return report, preds


def _slip_report(rec: dict, pp: Params, grip: float, control_period: float) -> dict[str, Any]:
    """Wheel slip over every physics step, and the largest torque and rim force against grip."""
    dw = (rec["w"][:, -1] - rec["w"][:, 0]) / control_period
    rim = (rec["tau"].mean(1) - pp.Fv * rec["w"][:, :-1].mean(1) - pp.Jw * dw) / pp.r  # [N]
    slip = rec["slip"]
    return {"rms": float(np.sqrt(np.mean(slip**2))), "max": float(np.abs(slip).max()),
            "limit": SLIP_LIMIT, "ok": bool(np.abs(slip).max() < SLIP_LIMIT),
            "torque_use_max": float(np.abs(rec["tau"]).max() / (grip * pp.r)),
            "rim_force_use_max": float(np.abs(rim).max() / grip)}  # fmt: skip


def _energy_report(rec: dict, pp: Params) -> dict[str, float]:
    """The derived model's kinetic energy ½ q̇ᵀ D q̇ against MuJoCo's (with and without rollers)."""
    q0, qd0 = rec["q"][:, 0], rec["qd"][:, 0]
    d_mjcf = dynamics.DerivedModel(pp).D
    e_mod = np.array([0.5 * v @ d_mjcf(q) @ v for q, v in zip(q0, qd0, strict=True)])
    e_mj, e_nr = rec["extra"][:, 0], rec["extra"][:, 1]
    moving = e_mj > 0.01 * e_mj.max()
    rel = np.abs(e_mod[moving] / e_mj[moving] - 1.0)
    return {"ratio": float(e_mod[moving].sum() / e_mj[moving].sum()),
            "ratio_without_roller_spin": float(e_mod[moving].sum() / e_nr[moving].sum()),
            "rel_err_median": float(np.median(rel)),
            "rel_err_p95": float(np.percentile(rel, 95))}  # fmt: skip
