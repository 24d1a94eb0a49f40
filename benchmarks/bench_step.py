"""Microseconds per ``mj_step`` of the omni4 scene (bare MuJoCo, no Python in the loop)."""

from __future__ import annotations

import time

import mujoco
import numpy as np

from omni_mj.sim import plant


def bench_mj_step(n_steps: int = 5000, repeats: int = 5) -> float:
    """Median µs per ``mj_step`` while driving at ~0.5 m/s (rollers spinning, contacts changing)."""
    model = plant.load_model()
    data = mujoco.MjData(model)
    times = []
    for _ in range(repeats):
        mujoco.mj_resetDataKeyframe(model, data, 0)
        data.ctrl[:] = np.array([-8.0, 6.0, 9.0, -7.0])
        mujoco.mj_step(model, data, nstep=500)  # warm up, get moving
        t0 = time.perf_counter()
        mujoco.mj_step(model, data, nstep=n_steps)
        times.append((time.perf_counter() - t0) / n_steps * 1e6)
    return float(np.median(times))


def main() -> dict[str, float]:
    us = bench_mj_step()
    print(f"mj_step (omni4 scene, driving): {us:.1f} µs/step  = {1e3 / us:.1f}x real time at 1 ms")
    return {"mj_step_us": us}


if __name__ == "__main__":
    main()
