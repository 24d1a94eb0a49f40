"""Trajectory-tracking controllers and their registry.

``make_controller("spac", nominal, dt)`` builds the paper's SPAC; :func:`available` lists the
other names (:mod:`omni_mj.controllers.registry`), and each controller class names its gains
dataclass in ``gains_type``. ``make_batch("spac", nominals, dt, gains)`` builds a law over N rows
(:mod:`omni_mj.controllers.batch`), which is what the engine steps.

The public contract of a controller (for plugins, explained in docs/controllers.md):
:class:`Controller` (subclass it: ``reset()``, ``compute(t, meas, ref)``, ``gains_type``, and
``self.output(meas, e, edot, s, T, extra)`` to turn a generalized force into clipped wheel
voltages), :class:`Measurement` and :class:`Reference` (what ``compute`` gets),
:class:`ControlOutput` (what it returns), :data:`COMMON_DIAGNOSTICS`, and the registry's
:data:`ENTRY_POINT_GROUP`. Gains are validated with the helpers of :mod:`omni_mj.checks`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

from omni_mj.controllers.allocation import Allocation, allocate, wheel_torque
from omni_mj.controllers.base import (
    COMMON_DIAGNOSTICS,
    Controller,
    ControlOutput,
    Measurement,
    Reference,
)
from omni_mj.controllers.batch import BatchedController, BatchLaw
from omni_mj.controllers.batching import RowwiseBatch, make_law
from omni_mj.controllers.ctc import CTC, CTCGains, CTCLaw
from omni_mj.controllers.kernels.pack import min_norm_pinv
from omni_mj.controllers.lqr import LQR, LQRGains, LQRLaw
from omni_mj.controllers.mpc import MPC, MPCGains, MPCLaw
from omni_mj.controllers.pid_ff import PIDFF, PIDFFGains, PIDFFLaw
from omni_mj.controllers.rbf import RBFLayer, rbf_inputs
from omni_mj.controllers.rbf_smc import RBFSMC, RBFSMCGains, RBFSMCLaw
from omni_mj.controllers.registry import (
    ENTRY_POINT_GROUP,
    available,
    controller_class,
    default_label,
    refresh_plugins,
    register,
    source,
)
from omni_mj.controllers.spac import SPAC, SPACGains, SPACLaw
from omni_mj.controllers.tsmc import TSMC, TSMCGains, TSMCLaw
from omni_mj.errors import ConfigError
from omni_mj.robot.dynamics import NominalModel

MAX_GAIN = 1e6
"""Largest magnitude of a gain given by name (every entry of a diagonal one): 10⁴ times the
paper's largest (K = 100); beyond it a gain only saturates the motors at every step, and near
1e300 the control law's arithmetic overflows."""


def _too_large(value: object) -> bool:
    items = value if isinstance(value, (list, tuple)) else [value]
    return any(
        isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) > MAX_GAIN for v in items
    )


def _built(cls: type, gains: dict[str, object]) -> object:
    """``cls(**gains)``; whatever a plugin's gains class raises is one ConfigError naming it
    (its gains are the file's values)."""
    try:
        return cls(**gains)
    except ConfigError:
        raise
    except Exception as exc:
        raise ConfigError(f"{cls.__name__}({gains}) raised {type(exc).__name__}: {exc}") from None


def make_gains(name: str, gains: Mapping[str, object] | object | None = None) -> object:
    """Build controller ``name``'s gains from a mapping of overrides (defaults for the rest).

    Args:
        name: Controller name (one of :func:`available`).
        gains: ``None`` (defaults), a mapping ``{field: value}``, or an instance of the gains
            dataclass (returned as is).

    Raises:
        ConfigError: (a ValueError) unknown controller name, unknown gain key, an invalid
            gain value, or a given gain beyond :data:`MAX_GAIN`.
    """
    cls = controller_class(name).gains_type
    if gains is None:
        return _built(cls, {})
    if isinstance(gains, cls):
        return gains
    if not isinstance(gains, Mapping):
        raise ConfigError(
            f"gains for {name!r} must be a mapping or a {cls.__name__}, got {type(gains).__name__}"
        )
    fields = [f.name for f in dataclasses.fields(cls)]
    for key in gains:
        if key not in fields:
            raise ConfigError(
                f"unknown gain {key!r} for {cls.__name__}; allowed: {', '.join(fields)}"
            )
    made = _built(cls, dict(gains))
    for key in gains:
        if _too_large(getattr(made, key)):
            raise ConfigError(
                f"{cls.__name__}.{key} must be within ±{MAX_GAIN:g} (larger gains only saturate "
                f"the motors), got {gains[key]!r}"
            )
    return made


def make_controller(
    name: str,
    nominal: NominalModel,
    dt: float,
    gains: Mapping[str, object] | object | None = None,
) -> Controller:
    """Build a controller by name.

    Args:
        name: One of :func:`available` (``spac``, ``tsmc``, ``rbf_smc``, ``ctc``, ``pid_ff``,
            ``lqr``, ``mpc``, …).
        nominal: Nominal model (``omni_mj.robot.dynamics.NominalModel``).
        dt: Control period [s].
        gains: Gain overrides (see :func:`make_gains`).

    Raises:
        ConfigError: (a ValueError) unknown name (message lists the allowed names), unknown
            gain key (message names the key and the allowed keys), invalid gain value or dt.
    """
    return controller_class(name)(nominal, dt, make_gains(name, gains))


def make_batch(
    name: str,
    nominals: Sequence[NominalModel],
    dt: float,
    gains: Sequence[Mapping[str, object] | object | None],
) -> BatchLaw[object]:
    """Build controller ``name``'s law over a batch: one row per (nominal model, gains) pair.

    A controller written per row (a plugin) is batched by a loop over its rows
    (:class:`~omni_mj.controllers.batching.RowwiseBatch`). The law is reset.

    Raises:
        ConfigError: As :func:`make_controller`, for any row.
    """
    rows = [make_gains(name, g) for g in gains]
    return make_law(controller_class(name), nominals, dt, rows)


__all__ = [
    "COMMON_DIAGNOSTICS",
    "CTC",
    "ENTRY_POINT_GROUP",
    "LQR",
    "MPC",
    "PIDFF",
    "RBFSMC",
    "SPAC",
    "TSMC",
    "Allocation",
    "BatchLaw",
    "BatchedController",
    "CTCGains",
    "CTCLaw",
    "ControlOutput",
    "Controller",
    "LQRGains",
    "LQRLaw",
    "MPCGains",
    "MPCLaw",
    "Measurement",
    "PIDFFGains",
    "PIDFFLaw",
    "RBFLayer",
    "RBFSMCGains",
    "RBFSMCLaw",
    "Reference",
    "RowwiseBatch",
    "SPACGains",
    "SPACLaw",
    "TSMCGains",
    "TSMCLaw",
    "allocate",
    "available",
    "controller_class",
    "default_label",
    "make_batch",
    "make_controller",
    "make_gains",
    "make_law",
    "min_norm_pinv",
    "rbf_inputs",
    "refresh_plugins",
    "register",
    "source",
    "wheel_torque",
]
