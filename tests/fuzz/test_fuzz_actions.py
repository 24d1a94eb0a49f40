"""Fuzzing the actions of the Gym env and of the dm_env Environment: any value, one verdict.

Each case sends one drawn value (:func:`outputs.voltages`: arrays of every shape and dtype,
NaN and Inf, lists, strings, None, …) to both environments. Invariants: a legal action (4
finite real numbers, any magnitude) steps, the voltage that reached the motors being the
action clipped to the battery, with a finite observation; any other value is refused with a
ValueError that states the shape and the bounds, and leaves the episode as it was (the same
time, the same state); nothing else is raised, and no Python warning.
"""

from __future__ import annotations

import warnings

import budget
import numpy as np
import outputs
from hypothesis import event, given, note

from omni_mj.experiment.environment import tracking_environment
from omni_mj.gym import TrackingEnv, load_experiment

EXPERIMENT = load_experiment("paper_a_exact")
GYM = TrackingEnv(EXPERIMENT)
DM = tracking_environment(EXPERIMENT)
REFUSED = (
    "action must be 4 finite voltages [V] of shape (4,) within ±24 V (beyond it the plant "
    "clips to the battery), got "
)


def _state() -> tuple[np.ndarray, ...]:
    return (
        np.array([GYM.data.time, DM.physics.data.time]),
        GYM.data.qpos.copy(),
        GYM.data.qvel.copy(),
        DM.physics.data.qpos.copy(),
    )


def _refused(step, value) -> None:  # type: ignore[no-untyped-def]
    before = _state()
    try:
        step(value)
    except ValueError as exc:
        assert str(exc).startswith(REFUSED), str(exc)
    else:
        raise AssertionError(f"accepted {value!r}")
    for a, b in zip(before, _state(), strict=True):
        np.testing.assert_array_equal(a, b)


@budget.fuzz_settings("action")
@given(case=outputs.voltages())
def test_fuzzed_actions(case: tuple[bool, str, object]) -> None:
    legal, what, value = case
    note(f"{'legal' if legal else 'illegal'}: {what}: {value!r}")
    event(f"{'legal' if legal else 'illegal'}: {what.split(' array')[0]}")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        if GYM._k < 0:
            GYM.reset(seed=0)
        if not legal:
            _refused(GYM.step, value)
            _refused(DM.step, value)
            return
        obs, _, terminated, truncated, info = GYM.step(value)
        clipped = np.clip(np.asarray(value, dtype=float), -24.0, 24.0)
        np.testing.assert_array_equal(info["voltage"], clipped)
        assert np.all(np.isfinite(obs)) or terminated
        step = DM.step(value)
        np.testing.assert_array_equal(DM.physics.data.ctrl, clipped)
        if terminated or truncated:
            GYM.reset(seed=0)
        if step.last():
            DM.reset()
