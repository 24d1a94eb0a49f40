"""The MuJoCo plant: the omni4 model and its variants, made by editing an ``MjSpec``.

The MJCF under ``models/omni4`` is the nominal robot. Variants (heavier robot, payload, other
floor friction, weaker battery, the paper's ``1.5F`` uncertainty) are never written as XML
strings: :func:`build_spec` loads the scene into an :class:`mujoco.MjSpec`, edits it, and
:func:`load_model` compiles it.

A variant is tagged by its backend (:data:`PlantVariant`): a :class:`MujocoVariant` (the
contact plant) has the floor's friction and the motors' inductance, an :class:`OdeVariant` (the
paper's own world, :mod:`omni_mj.sim.ode_plant`) its model and parameter source; both share the
robot's scales, payload and battery. Either compiles the same MJCF: the ode plant writes its
state into that model's ``mjData``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal, get_args

import mujoco
import numpy as np

from omni_mj import checks, resources
from omni_mj.errors import ConfigError
from omni_mj.robot.dynamics import MODEL_NAMES, ModelName

__all__ = [
    "BACKENDS",
    "PRESETS",
    "WORKSPACE",
    "Backend",
    "ConfigError",
    "MujocoVariant",
    "OdeVariant",
    "PlantVariant",
    "build_spec",
    "load_model",
    "variant",
]

SCENE_PATH = resources.scene_path()
"""The robot on a floor, with light and the ``home`` keyframe."""

WORKSPACE = 50.0
"""Half-width of the testbed's workspace [m]: |X|, |Y| ≤ WORKSPACE. The floor plane is
unbounded; the limit is the testbed's. Experiment files may neither start the robot nor send
the reference beyond it (:mod:`omni_mj.experiment.config`), and a run whose robot leaves it is
stopped as a runaway (:mod:`omni_mj.experiment.runner`)."""

MAX_FRICTION = 10.0
"""Largest floor friction coefficient μ accepted (beyond it the contact forces overflow long
before anything physical happens)."""
SCALE_RANGE = (1e-3, 1e3)
"""Accepted range of the ``*_scale`` factors: a thousandth of a wheel's mass is below what
MuJoCo can simulate (the rollers' masses fall under ``mjMINVAL``), a thousand times any of them
only makes every reference infeasible."""
MAX_PAYLOAD = 1e3
"""Largest payload [kg] (~43 times the 23 kg robot; 1e300 overflowed the metrics)."""
MAX_PAYLOAD_OFFSET = 1.0
"""Largest |coordinate| of the payload's position in the base frame [m]."""

Backend = Literal["mujoco", "ode"]
BACKENDS: tuple[Backend, ...] = get_args(Backend)
"""Plant backends: the MuJoCo contact plant (rollers, slip) or the paper's own world, the nominal
model integrated by RK4 (:mod:`omni_mj.sim.ode_plant`)."""
ODE_MODELS: tuple[ModelName, ...] = MODEL_NAMES
"""The ode plant's dynamic model (:mod:`omni_mj.robot.dynamics`)."""
OdeParams = Literal["plant", "table1"]
ODE_PARAMS: tuple[OdeParams, ...] = get_args(OdeParams)
"""Where the ode plant's parameters come from: this variant's compiled MJCF
(``params_from_model``, so ×1.5 mass and the like carry over) or Table I verbatim."""
UNLIMITED = "unlimited"
"""``supply_voltage = "unlimited"`` (or ``inf``): no voltage limit, ode backend only."""

WHEEL_NAMES = ("wheel1", "wheel2", "wheel3", "wheel4")
"""Wheel bodies and actuators; the hinge of wheel ``k`` is ``wheel{k}_joint``."""

_SCALES = ("base_mass_scale", "wheel_mass_scale", "armature_scale", "axle_friction_scale")


@dataclasses.dataclass(frozen=True, kw_only=True)
class _Robot:
    """What every backend's variant has: the tag, the robot's scales, its payload and its
    battery. Each subclass narrows ``backend`` to its own value and adds its own fields.

    Attributes:
        backend: The tag, one of :data:`BACKENDS` (not an argument).
        base_mass_scale: Scales the base body's mass and inertia (> 0).
        wheel_mass_scale: Scales mass and inertia of every wheel hub and roller (> 0).
        armature_scale: Scales every joint armature: the gear-reflected rotor inertia of the wheel
            hinges and the rollers' (> 0).
        axle_friction_scale: Scales the viscous damping of every hinge: the wheel axles' ``Fv``
            and the rollers' (> 0).
        payload_mass: Extra point-like mass rigidly fixed to the base [kg] (≥ 0).
        payload_offset: Position of the payload in the base frame [m], 3 numbers.
        supply_voltage: Battery voltage Vs [V]; the actuators' control range is ±Vs (> 0).
            ``math.inf`` (``"unlimited"`` in a file) is no limit: ode backend only (the MJCF then
            keeps its own ±24 V control range, which nothing clips to).
    """

    backend: Backend = dataclasses.field(init=False)
    base_mass_scale: float = 1.0
    wheel_mass_scale: float = 1.0
    armature_scale: float = 1.0
    axle_friction_scale: float = 1.0
    payload_mass: float = 0.0
    payload_offset: tuple[float, float, float] = (0.0, 0.0, 0.08)
    supply_voltage: float = 24.0

    UNLIMITED_ALLOWED: ClassVar[bool] = False
    """Whether this backend runs without a voltage limit."""

    def __post_init__(self) -> None:
        self._check_supply()
        for name in _SCALES:
            value = checks.positive(f"plant.{name}", getattr(self, name))
            object.__setattr__(self, name, value)
            low, high = SCALE_RANGE
            if not low <= value <= high:
                raise ConfigError(
                    f"plant.{name} must be within [{low:g}, {high:g}] (a factor on the nominal "
                    f"robot's value), got {value}"
                )
        payload = checks.nonnegative("plant.payload_mass", self.payload_mass)
        object.__setattr__(self, "payload_mass", payload)
        if payload > MAX_PAYLOAD:
            raise ConfigError(f"plant.payload_mass must be ≤ {MAX_PAYLOAD:g} kg, got {payload}")
        offset = checks.vector("plant.payload_offset", self.payload_offset, 3)
        object.__setattr__(self, "payload_offset", offset)
        if max(map(abs, offset)) > MAX_PAYLOAD_OFFSET:
            raise ConfigError(
                f"plant.payload_offset must be within ±{MAX_PAYLOAD_OFFSET:g} m of the base centre "
                f"in each axis (the robot is 0.45 m across), got {list(offset)}"
            )

    @property
    def unlimited_supply(self) -> bool:
        """True when the supply has no voltage limit (ode backend only)."""
        return math.isinf(self.supply_voltage)

    def _check_supply(self) -> None:
        value: object = self.supply_voltage
        if value == UNLIMITED or (isinstance(value, float) and value == math.inf):
            if not self.UNLIMITED_ALLOWED:
                raise ConfigError(
                    f"plant.supply_voltage = {UNLIMITED!r} (no voltage limit) is only allowed "
                    "with plant.backend = 'ode': a MuJoCo actuator needs a finite battery"
                )
            object.__setattr__(self, "supply_voltage", math.inf)
            return
        if isinstance(value, str):
            raise ConfigError(
                f"plant.supply_voltage must be a finite number > 0 [V] or {UNLIMITED!r} "
                f"(ode backend only), got {value!r}"
            )
        object.__setattr__(self, "supply_voltage", checks.positive("plant.supply_voltage", value))


@dataclasses.dataclass(frozen=True, kw_only=True)
class MujocoVariant(_Robot):
    """The MuJoCo contact plant (rollers, slip): ``[plant] backend = "mujoco"``, the default.
    The default instance is the nominal robot.

    Attributes:
        backend: ``"mujoco"``, the tag (not an argument).
        floor_friction: Sliding friction coefficient μ of floor and rollers (> 0, ≤ 10).
        inductance: Armature inductance La [H] of eq. (4); 0 uses eq. (5) (≥ 0).
    """

    backend: Literal["mujoco"] = dataclasses.field(default="mujoco", init=False)
    floor_friction: float = 1.0
    inductance: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        friction = checks.positive("plant.floor_friction", self.floor_friction)
        object.__setattr__(self, "floor_friction", friction)
        inductance = checks.nonnegative("plant.inductance", self.inductance)
        object.__setattr__(self, "inductance", inductance)
        if friction > MAX_FRICTION:
            raise ConfigError(
                f"plant.floor_friction must be ≤ {MAX_FRICTION:g} (rubber on concrete is ~1), "
                f"got {friction}"
            )


@dataclasses.dataclass(frozen=True, kw_only=True)
class OdeVariant(_Robot):
    """The paper's own world: ``[plant] backend = "ode"``, the model ``ode_model`` with the
    parameters ``ode_params`` integrated by RK4 (:class:`~omni_mj.sim.ode_plant.OdePlant`); no
    floor, no slip.

    Attributes:
        backend: ``"ode"``, the tag (not an argument).
        ode_model: The ode plant's model, one of :data:`ODE_MODELS`.
        ode_params: The ode plant's parameters, one of :data:`ODE_PARAMS`.
    """

    backend: Literal["ode"] = dataclasses.field(default="ode", init=False)
    ode_model: ModelName = "derived"
    ode_params: OdeParams = "plant"

    UNLIMITED_ALLOWED: ClassVar[bool] = True

    def __post_init__(self) -> None:
        checks.choice("plant.ode_model", self.ode_model, ODE_MODELS)
        checks.choice("plant.ode_params", self.ode_params, ODE_PARAMS)
        super().__post_init__()


PlantVariant = MujocoVariant | OdeVariant
"""A plant variant, tagged by ``backend``: match on the class (or the tag) for what only one
backend has."""

VARIANT_TYPES: dict[Backend, type[MujocoVariant] | type[OdeVariant]] = {
    "mujoco": MujocoVariant,
    "ode": OdeVariant,
}
"""The variant class of each backend."""


def _keys(cls: type[MujocoVariant] | type[OdeVariant]) -> set[str]:
    """The ``[plant]`` keys of a backend: its variant's fields, the preset and the tag."""
    return {f.name for f in dataclasses.fields(cls)} | {"variant"}


PRESETS: dict[str, MujocoVariant] = {
    "nominal": MujocoVariant(),
    # Paper §IV.B, "F -> 1.5F": F = D(...) + C(...) is linear in m, J, Jw and Fv (DESIGN §6).
    "1.5F": MujocoVariant(
        base_mass_scale=1.5, wheel_mass_scale=1.5, armature_scale=1.5, axle_friction_scale=1.5
    ),
}
"""Named variants; ``variant()`` accepts these names. A preset sets only the robot's scales,
which every backend shares."""


def variant(name: str = "nominal", **overrides: object) -> PlantVariant:
    """Return the preset ``name`` on the backend ``overrides["backend"]`` (default
    ``"mujoco"``) with some fields replaced.

    Args:
        name: One of :data:`PRESETS`.
        **overrides: ``backend`` and fields of that backend's variant to replace.

    Raises:
        ConfigError: Unknown preset or backend; a field of another backend (``"plant.inductance
            is only used with plant.backend = 'mujoco', not 'ode'; remove it (the keys of
            backend 'ode': [...])"``); an unknown field; an out-of-range value.
    """
    if name not in PRESETS:
        raise ConfigError(f"plant.variant must be one of {sorted(PRESETS)}, got {name!r}")
    backend = checks.choice("plant.backend", overrides.pop("backend", "mujoco"), BACKENDS)
    cls = VARIANT_TYPES[backend]
    keys = _keys(cls)
    for key in sorted(set(overrides) - keys):
        users = [b for b, other in VARIANT_TYPES.items() if key in _keys(other)]
        if users:
            raise ConfigError(
                f"plant.{key} is only used with plant.backend = {users[0]!r}, not {backend!r}; "
                f"remove it (the keys of backend {backend!r}: {sorted(keys)})"
            )
        raise ConfigError(f"unknown plant field {key!r}; allowed: {sorted(keys)}")
    preset = PRESETS[name]
    # Values as the file gives them: __post_init__ checks each one and says what is allowed.
    fields: dict[str, Any] = {f: getattr(preset, f) for f in _SCALES} | overrides
    return cls(**fields)


def variant_from_mapping(table: Mapping[str, object]) -> PlantVariant:
    """Build a variant from an experiment file's ``[plant]`` table (``variant`` = preset name,
    ``backend`` the tag).

    A key that only the other backend uses is refused even when it repeats the default.
    """
    table = dict(table)
    name = table.pop("variant", "nominal")
    if not isinstance(name, str):
        raise ConfigError(f"plant.variant must be one of {sorted(PRESETS)}, got {name!r}")
    return variant(name, **table)


def _scale_body(body: mujoco.MjsBody, scale: float) -> None:
    body.mass = body.mass * scale
    body.inertia = np.asarray(body.inertia) * scale


@functools.lru_cache(maxsize=8)
def _frozen_scene(path: str, mtime_ns: int, size: int) -> mujoco.MjSpec:
    """The scene's spec with its compiled mass properties frozen in (full inertia, body frame),
    loaded and compiled once per process and file version (``mtime_ns``, ``size``: an edited
    file is read again). Callers edit a ``copy()``, never this spec."""
    del mtime_ns, size  # the cache key only
    spec = mujoco.MjSpec.from_file(path)
    model = spec.compile()
    for body in spec.bodies[1:]:
        b = model.body(body.name)
        body.explicitinertial = True
        body.mass = float(b.mass[0])
        body.ipos = b.ipos.copy()
        body.iquat = b.iquat.copy()
        body.inertia = b.inertia.copy()
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    return spec


def build_spec(plant: PlantVariant | None = None, scene: Path | str = SCENE_PATH) -> mujoco.MjSpec:
    """Load the scene into an ``MjSpec`` and apply a variant.

    Mass properties are made explicit first (``inertiafromgeom`` is resolved per body by compiling
    once), so that scaling a body scales exactly its compiled mass and inertia; that frozen scene
    is made once per process (:func:`_frozen_scene`) and each call edits a copy of it.

    Args:
        plant: The variant (default: nominal).
        scene: Path of the scene MJCF.

    Returns:
        The edited, uncompiled spec.
    """
    plant = plant or MujocoVariant()
    scene = Path(scene)
    if not scene.is_file():
        raise ConfigError(f"model file not found: {scene}")
    stat = scene.stat()
    spec = _frozen_scene(str(scene.resolve()), stat.st_mtime_ns, stat.st_size).copy()
    for body in spec.bodies[1:]:
        if body.name == "base":
            _scale_body(body, plant.base_mass_scale)
        else:
            _scale_body(body, plant.wheel_mass_scale)
    for joint in spec.joints:
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            joint.armature = joint.armature * plant.armature_scale
            joint.damping = np.asarray(joint.damping) * plant.axle_friction_scale

    if plant.payload_mass > 0:
        payload = spec.body("base").add_body(name="payload", pos=list(plant.payload_offset))
        payload.explicitinertial = True
        payload.mass = plant.payload_mass
        i = 0.4 * plant.payload_mass * 0.04**2  # a 4 cm-radius solid sphere
        payload.inertia = [i, i, i]
        payload.add_geom(
            name="payload",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[0.04, 0, 0],
            contype=0,
            conaffinity=0,
            group=2,
            rgba=[0.9, 0.7, 0.1, 1],
        )

    if isinstance(plant, MujocoVariant):  # the ode plant has no floor and no inductance
        for geom in spec.geoms:
            if geom.name == "floor" or geom.classname.name == "roller":
                friction = np.asarray(geom.friction, dtype=float)
                friction[0] = plant.floor_friction
                geom.friction = friction

    _edit_actuators(spec, plant)
    return spec


def _edit_actuators(spec: mujoco.MjSpec, plant: PlantVariant) -> None:
    """The battery (``ctrlrange`` = ±Vs; an unlimited supply, ode only, keeps the MJCF's range,
    which nothing clips to) and, for the MuJoCo plant, the inductance of eq. (4)."""
    inductance = plant.inductance if isinstance(plant, MujocoVariant) else 0.0
    for act in spec.actuators:
        if not plant.unlimited_supply:
            act.ctrlrange = [-plant.supply_voltage, plant.supply_voltage]
        if inductance > 0:
            resistance = float(act.gainprm[0])
            act.dyntype = mujoco.mjtDyn.mjDYN_DCMOTOR
            act.dynprm = np.r_[inductance / resistance, np.zeros(9)]
            act.actdim = 1


def load_model(
    plant: PlantVariant | str | None = None, scene: Path | str = SCENE_PATH
) -> mujoco.MjModel:
    """Compile the scene with a variant (a :class:`PlantVariant` or a preset name).

    Raises:
        ConfigError: MuJoCo's compiler refuses the edited model (its message, on one line).
    """
    if isinstance(plant, str):
        plant = variant(plant)
    spec = build_spec(plant, scene)
    try:
        return spec.compile()
    except ValueError as exc:  # MuJoCo's compiler refuses the edited model
        message = str(exc).replace("\n", " ").strip()
        raise ConfigError(
            f"[plant]: MuJoCo cannot compile the robot with these values: {message}"
        ) from None
