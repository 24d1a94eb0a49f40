"""Physical parameter sets of the robot: Table I of the paper, or read from a compiled MJCF.

A :class:`Params` is immutable and validated at construction. It feeds the nominal models of
:mod:`omni_mj.robot.dynamics` (``m``, ``J``, ``Jw``, ``Fv``, ``r``, ``l``, ``alpha``) and the
motor model of :mod:`omni_mj.robot.motor` (``Kt``, ``Kb``, ``n``, ``Ra``, ``Vs``). DESIGN §3
explains why two sets exist: Table I's ``J`` and ``Jw`` are implausibly small, the MJCF's follow
from its geometry.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from omni_mj import checks
from omni_mj.errors import ConfigError
from omni_mj.robot import constants as c
from omni_mj.robot.motor import read_dcmotor

if TYPE_CHECKING:
    import mujoco

__all__ = ["SOURCES", "Params"]

SOURCES: tuple[str, ...] = ("table1", "mjcf", "custom")
"""Allowed values of :attr:`Params.source`."""

_POSITIVE = ("m", "J", "r", "l", "Kt", "Kb", "n", "Ra", "Vs")
_NON_NEGATIVE = ("Jw", "Fv")


@dataclass(frozen=True)
class Params:
    """Robot parameters (paper Table I symbols).

    Attributes:
        m: Total mass [kg] (> 0).
        J: Yaw inertia of the whole robot about the vertical axis through the centre [kg m²] (> 0).
        Jw: Effective inertia of one wheel about its axle [kg m²] (≥ 0), eq. (6).
        Fv: Viscous friction of one drive axis [N m s/rad] (≥ 0), eq. (6).
        r: Wheel radius [m] (> 0).
        l: Distance centre–wheel centre [m] (> 0).
        alpha: Body-frame wheel angles α_k [rad], read-only array of shape (4,) (DESIGN §1).
        Kt: Torque constant [N m/A] (> 0), eq. (5).
        Kb: Back-EMF constant [V s/rad] (> 0), eq. (4).
        n: Gear ratio (> 0).
        Ra: Armature resistance [Ω] (> 0).
        Vs: Supply (battery) voltage [V] (> 0); terminal voltage is ``Vs·u``, ``u ∈ [-1, 1]``.
        source: Where the numbers come from, one of :data:`SOURCES`.

    Equality and hashing use every field (``alpha`` through a hidden tuple copy).
    """

    m: float
    J: float
    Jw: float
    Fv: float
    r: float
    l: float  # noqa: E741 (paper symbol)
    alpha: np.ndarray = field(compare=False)
    Kt: float
    Kb: float
    n: float
    Ra: float
    Vs: float
    source: str = "custom"
    _alpha_key: tuple[float, ...] = field(init=False, repr=False, compare=True)

    def __post_init__(self) -> None:
        for name in _POSITIVE + _NON_NEGATIVE:
            value = getattr(self, name)
            x = checks.positive(f"Params.{name}", value, allow_zero=name in _NON_NEGATIVE)
            object.__setattr__(self, name, x)
        try:
            alpha = np.array(self.alpha, dtype=float)
        except (TypeError, ValueError):
            alpha = np.full(0, np.nan)
        if alpha.shape != (c.N_WHEELS,) or not np.all(np.isfinite(alpha)):
            raise ConfigError(
                f"Params.alpha must be a finite array of shape ({c.N_WHEELS},) [rad], "
                f"got {self.alpha!r}"
            )
        alpha.flags.writeable = False
        object.__setattr__(self, "alpha", alpha)
        object.__setattr__(self, "_alpha_key", tuple(float(a) for a in alpha))
        if self.source not in SOURCES:
            raise ConfigError(
                f"Params.source must be one of {', '.join(map(repr, SOURCES))}, got {self.source!r}"
            )

    # --- constructors ----------------------------------------------------------------------
    @classmethod
    def table1(cls) -> Params:
        """Table I of the paper verbatim (``J``, ``Jw`` included, see DESIGN §3)."""
        return cls(
            m=c.TABLE1_MASS,
            J=c.TABLE1_J,
            Jw=c.TABLE1_JW,
            Fv=c.TABLE1_FV,
            r=c.WHEEL_RADIUS,
            l=c.WHEEL_DISTANCE,
            alpha=c.WHEEL_ANGLES,
            Kt=c.MOTOR_KT,
            Kb=c.MOTOR_KB,
            n=c.GEAR_RATIO,
            Ra=c.MOTOR_RA,
            Vs=c.SUPPLY_VOLTAGE,
            source="table1",
        )

    @classmethod
    def from_model(cls, model: mujoco.MjModel, r: float | None = None) -> Params:
        """Parameters read from a compiled MuJoCo model, at its ``home`` keyframe if any.

        ``m``: the robot subtree's total mass. ``J``: yaw inertia of all its bodies about the
        base's vertical axis through the base origin. ``Jw``: inertia of one wheel body and its
        roller subtree about the axle, plus the joint ``armature``. ``Fv``: the wheel joints'
        ``damping``. ``l``, ``alpha``: wheel-body positions in the base frame. Motor constants:
        :func:`omni_mj.robot.motor.read_dcmotor`, or Table I (with a warning) if the actuators are
        not ``<dcmotor>``. Per-wheel values that differ are averaged, with a warning.

        Args:
            model: Compiled model with a free-joint body ``base``, wheel bodies
                ``wheel1``..``wheel4`` with hinges ``wheel1_joint``..``wheel4_joint`` and
                ``<dcmotor>`` actuators ``wheel1``..``wheel4``.
            r: Wheel radius [m]; default: the model's numeric ``wheel_radius`` if it has one,
                else ``constants.WHEEL_RADIUS``.

        Returns:
            Params with ``source="mjcf"``.

        Raises:
            ValueError: A required element is missing, or the wheel geometry is inconsistent
                with eq. (2) (axle not radial, or positive wheel rotation not counter-clockwise).
        """
        return cls(**_read_model(model, r), source="mjcf")

    # --- derived quantities -----------------------------------------------------------------
    @property
    def M(self) -> np.ndarray:  # noqa: N802 (paper symbol)
        """``diag(m, m, J)`` of eq. (3) [kg, kg, kg m²], shape (3, 3)."""
        return np.diag([self.m, self.m, self.J])

    def replace(self, **changes: Any) -> Params:
        """Copy with some fields changed (validated again); ``source`` becomes ``"custom"``
        unless given."""
        changes.setdefault("source", "custom")
        return dataclasses.replace(self, **changes)

    def scaled(
        self,
        factor: float = 1.0,
        *,
        mass: float | None = None,
        inertia: float | None = None,
        wheel_inertia: float | None = None,
        friction: float | None = None,
    ) -> Params:
        """Copy with the dynamic parameters multiplied (DESIGN §6 B: "F → 1.5F" is ``scaled(1.5)``).

        Args:
            factor: Default multiplier of all four groups.
            mass: Multiplier of ``m`` (default ``factor``).
            inertia: Multiplier of ``J`` (default ``factor``).
            wheel_inertia: Multiplier of ``Jw`` (default ``factor``).
            friction: Multiplier of ``Fv`` (default ``factor``).

        Returns:
            Params with ``source="custom"``; geometry and motor constants unchanged.
        """
        k = {
            "mass": factor if mass is None else mass,
            "inertia": factor if inertia is None else inertia,
            "wheel_inertia": factor if wheel_inertia is None else wheel_inertia,
            "friction": factor if friction is None else friction,
        }
        for name, value in k.items():
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigError(
                    f"Params.scaled {name} must be a finite number > 0, got {value!r}"
                )
        return self.replace(
            m=self.m * k["mass"],
            J=self.J * k["inertia"],
            Jw=self.Jw * k["wheel_inertia"],
            Fv=self.Fv * k["friction"],
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (``alpha`` as a list) for logging and JSON."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        d["alpha"] = [float(a) for a in self.alpha]
        return d


def _warn_unequal(name: str, values: np.ndarray) -> float:
    """Mean of per-wheel ``values``; warn when they differ by more than 1e-5 relative (the
    nominal models assume identical wheels)."""
    values = np.asarray(values, dtype=float)
    if np.ptp(values) > 1e-5 * float(np.max(np.abs(values))):
        warnings.warn(
            f"Params.from_model: {name} differs between wheels ({values.tolist()}); using the mean",
            stacklevel=3,
        )
    return float(np.mean(values))


def _axis_inertia(
    model: mujoco.MjModel, data: mujoco.MjData, bodies: Any, point: np.ndarray, axis: np.ndarray
) -> float:
    """Moment of inertia [kg m²] of ``bodies`` about the line through ``point`` along unit
    ``axis`` (world frame): Σ aᵀ I_i a + m_i (|d_i|² − (a·d_i)²), d_i = xipos_i − point."""
    total = 0.0
    for b in bodies:
        R = data.ximat[b].reshape(3, 3)
        a_local = R.T @ axis
        d = data.xipos[b] - point
        total += float(a_local @ (model.body_inertia[b] * a_local))
        total += float(model.body_mass[b] * (d @ d - (axis @ d) ** 2))
    return total


def _read_model(model: mujoco.MjModel, r: float | None) -> dict[str, Any]:
    """Values for :meth:`Params.from_model` (all fields but ``source``)."""
    import mujoco

    def find(objtype: Any, name: str, what: str) -> int:
        i = mujoco.mj_name2id(model, objtype, name)
        if i < 0:
            raise ConfigError(f"Params.from_model: the model has no {what} named {name!r}")
        return i

    base = find(mujoco.mjtObj.mjOBJ_BODY, "base", "body")
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    parent = model.body_parentid

    def subtree(root: int) -> list[int]:
        out = []
        for b in range(model.nbody):
            a = b
            while a not in (0, root):
                a = parent[a]
            if a == root:
                out.append(b)
        return out

    robot = subtree(base)
    R_base = data.xmat[base].reshape(3, 3)
    up, origin = R_base[:, 2], data.xpos[base]
    J = _axis_inertia(model, data, robot, origin, up)

    Jw, Fv, ls, alphas, motors = [], [], [], [], []
    fallback = False
    for k in range(1, c.N_WHEELS + 1):
        wheel = find(mujoco.mjtObj.mjOBJ_BODY, f"wheel{k}", "body")
        jid = find(mujoco.mjtObj.mjOBJ_JOINT, f"wheel{k}_joint", "joint")
        if model.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE or model.jnt_bodyid[jid] != wheel:
            raise ConfigError(f"Params.from_model: wheel{k}_joint must be a hinge of body wheel{k}")
        dof = model.jnt_dofadr[jid]
        axis = data.xaxis[jid]
        Jw.append(_axis_inertia(model, data, subtree(wheel), data.xanchor[jid], axis))
        Jw[-1] += float(model.dof_armature[dof])
        Fv.append(float(model.dof_damping[dof]))
        p = R_base.T @ (data.xpos[wheel] - origin)
        ls.append(math.hypot(p[0], p[1]))
        alphas.append(math.atan2(p[1], p[0]) % (2 * math.pi))
        inward = -np.array([math.cos(alphas[-1]), math.sin(alphas[-1]), 0.0])
        a_base = R_base.T @ axis
        if np.linalg.norm(a_base - inward) > 1e-3:
            raise ConfigError(
                f"Params.from_model: wheel{k}_joint axis {np.round(a_base, 4).tolist()} (base "
                f"frame) must point from the wheel to the body centre, "
                f"{np.round(inward, 4).tolist()}, so that positive wheel speed drives the robot "
                "counter-clockwise at that wheel (eq. 2)"
            )
        dc = read_dcmotor(model, f"wheel{k}", jid)
        if dc is None:
            fallback = True
        else:
            motors.append(dc)

    if r is None:
        rid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "wheel_radius")
        r = float(model.numeric_data[model.numeric_adr[rid]]) if rid >= 0 else c.WHEEL_RADIUS
    out: dict[str, Any] = {
        "m": float(sum(model.body_mass[b] for b in robot)),
        "J": J,
        "Jw": _warn_unequal("Jw", np.array(Jw)),
        "Fv": _warn_unequal("Fv", np.array(Fv)),
        "r": r,
        "l": _warn_unequal("l", np.array(ls)),
        "alpha": np.array(alphas),
    }
    if fallback:
        warnings.warn(
            "Params.from_model: wheel actuators are not all <dcmotor>; motor constants from "
            "Table I",
            stacklevel=3,
        )
        out.update(Kt=c.MOTOR_KT, Kb=c.MOTOR_KB, n=c.GEAR_RATIO, Ra=c.MOTOR_RA, Vs=c.SUPPLY_VOLTAGE)
    else:
        for name in ("Kt", "Kb", "n", "Ra", "Vs"):
            out[name] = _warn_unequal(name, np.array([dc[name] for dc in motors]))
    return out
