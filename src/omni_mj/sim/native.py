"""MuJoCo's step functions and a monotonic clock, callable from compiled kernels.

The engine's compiled loop (:mod:`omni_mj.experiment.engine_loop`) steps a row's own
``mjData`` without returning to Python: :func:`advance` calls ``mj_step2``, ``mj_step`` and
``mj_step1`` of the ``libmujoco`` that the ``mujoco`` package ships (the one its Python
functions call), by symbol name, on the ``mjModel*`` / ``mjData*`` of
``MjModel._address`` / ``MjData._address``. A kernel refers to the symbols by name, not by
address, so numba's on-disk cache keeps it: the library is loaded into LLVM's symbol table
when this module is imported, before any kernel is loaded.

:func:`clock_ns` is ``clock_gettime(CLOCK_MONOTONIC)`` [ns], the clock of
``time.perf_counter`` on Linux; it times a compiled law's call as the Python engine does.

:data:`AVAILABLE` is False where either is missing (Windows, which has no
``clock_gettime``; a ``mujoco`` build without its shared library beside the package;
``NUMBA_DISABLE_JIT``): the engine then steps every row from Python, with the same numbers.
"""

from __future__ import annotations

import glob
import os
import sys
from collections.abc import Callable
from typing import Any, cast

import llvmlite.binding as llvm
import llvmlite.ir as ir
import mujoco
import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from omni_mj.compiled import jit

__all__ = ["AVAILABLE", "addresses", "advance", "clock_ns", "library"]

_CLOCK_MONOTONIC = {"linux": 1, "darwin": 6}
"""``CLOCK_MONOTONIC`` of <time.h> per platform."""


def library() -> str | None:
    """The path of the ``libmujoco`` shared library the ``mujoco`` package ships, or None."""
    folder = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(folder, "libmujoco*")))
    return found[0] if found else None


def _load() -> bool:
    path = library()
    if (
        path is None
        or sys.platform not in _CLOCK_MONOTONIC
        or getattr(numba.config, "DISABLE_JIT", False)
    ):
        return False  # (intrinsics have no Python form: NUMBA_DISABLE_JIT runs none)
    try:
        llvm.load_library_permanently(path)
    except RuntimeError:
        return False
    return True


AVAILABLE = _load()
"""Whether compiled kernels can step MuJoCo and read the clock here."""

_CLOCK_ID = _CLOCK_MONOTONIC.get(sys.platform, 1)

Codegen = Callable[[Any, ir.IRBuilder, object, Any], Any]
"""An intrinsic's code generator (numba's context, the IR builder, the signature, the
arguments' LLVM values)."""


def _step_function(name: str) -> Callable[[int, int], None]:
    """An intrinsic ``name(model_address, data_address)`` calling MuJoCo's ``void name(const
    mjModel*, mjData*)``."""

    @intrinsic
    def call(typingctx: object, model: object, data: object) -> tuple[object, Codegen]:
        def codegen(context: Any, builder: ir.IRBuilder, signature: object, args: Any) -> Any:
            ptr = cgutils.voidptr_t
            fn = cgutils.get_or_insert_function(
                builder.module, ir.FunctionType(ir.VoidType(), [ptr, ptr]), name
            )
            builder.call(fn, [builder.inttoptr(args[0], ptr), builder.inttoptr(args[1], ptr)])
            return context.get_dummy_value()

        return types.none(types.intp, types.intp), codegen

    return cast(Callable[[int, int], None], call)


mj_step = _step_function("mj_step")
mj_step1 = _step_function("mj_step1")
mj_step2 = _step_function("mj_step2")


@intrinsic
def _monotonic_ns(typingctx: object) -> tuple[object, Codegen]:
    def codegen(context: Any, builder: ir.IRBuilder, signature: object, args: Any) -> Any:
        i64 = ir.IntType(64)
        spec = cgutils.alloca_once(builder, ir.ArrayType(i64, 2))  # struct timespec
        fn = cgutils.get_or_insert_function(
            builder.module,
            ir.FunctionType(ir.IntType(32), [ir.IntType(32), spec.type]),
            "clock_gettime",
        )
        builder.call(fn, [ir.Constant(ir.IntType(32), _CLOCK_ID), spec])
        sec = builder.load(builder.gep(spec, [ir.Constant(i64, 0), ir.Constant(ir.IntType(32), 0)]))
        nsec = builder.load(
            builder.gep(spec, [ir.Constant(i64, 0), ir.Constant(ir.IntType(32), 1)])
        )
        return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

    return types.int64(), codegen


_monotonic = cast(Callable[[], int], _monotonic_ns)


@jit
def clock_ns() -> int:
    """Monotonic time [ns] (``clock_gettime(CLOCK_MONOTONIC)``)."""
    return _monotonic()


@jit
def advance(model: int, data: int, n: int, rk4: bool) -> None:
    """``n`` physics steps of the data at address ``data``, its position and velocity fields in
    sync with the new state (:func:`omni_mj.sim.plant_step.substeps`' sequence: ``mj_step2``,
    ``mj_step`` × (n − 1), ``mj_step1``; with RK4, ``mj_step`` × n, ``mj_step1``)."""
    if rk4:
        for _ in range(n):
            mj_step(model, data)
    else:
        mj_step2(model, data)
        for _ in range(n - 1):
            mj_step(model, data)
    mj_step1(model, data)


def addresses(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """``[mjModel*, mjData*]`` as integers, for :func:`advance`."""
    return np.array([model._address, data._address], dtype=np.int64)
