"""The engine's ratios (the compiled closed-loop engine's targets), side by side in one process,
best of interleaved rounds, each printed with what it measures:

1. SPAC's closed loop without recording / an open-loop replay of the voltages it applied
   (``mujoco.rollout`` from the same state): ``bench_closed_loop.engine_ratios``;
2. what a user runs, ``omni-mj run paper_a_exact --controller spac --no-record`` (the pipeline
   in process: its ``timing.json`` ``us_per_step``) / a bare ``mj_step`` under a constant drive
   measured beside it;
3. the Gymnasium env's ``step`` loop (SPAC's recorded voltages as the actions) / the replay;
4. the kernels' compile time: a first run with an empty numba cache (a fresh venv) and a warm
   start with the cache filled (each in a fresh interpreter: ``omni_mj.experiment.warm``).

The batched sweep's ratios are ``bench_sweep``'s; the claim map's against its physics floor are
printed by ``omni-mj reproduce --map`` (its MAP.md "Run" section).
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_closed_loop import _time_closed_loop, _time_constant_drive

from omni_mj import cli
from omni_mj.experiment import config, pipeline
from omni_mj.paper.map.floor import replay_step_us, spac_prepared

ROUNDS = 3


def _run_us(duration: float) -> float:
    """``us_per_step`` of timing.json after the pipeline ran SPAC alone, no artifacts."""
    cfg = config.load(cli.EXPERIMENTS_DIR / "paper_a_exact.toml")
    cfg = dataclasses.replace(cfg, timing=dataclasses.replace(cfg.timing, duration=duration))
    cfg = dataclasses.replace(
        cfg, controllers=tuple(c for c in cfg.controllers if c.type == "spac")
    )
    with tempfile.TemporaryDirectory() as tmp:
        pipeline.run_and_save(cfg, Path(tmp))
        return float(json.loads((Path(tmp) / "timing.json").read_text())["spac"]["us_per_step"])


def _gym_us(voltages: np.ndarray) -> float:
    """µs per ``env.step`` of the Gymnasium env replaying ``voltages`` (one episode)."""
    from omni_mj.gym import TrackingEnv  # the optional extra: only this benchmark needs it

    env = TrackingEnv("paper_a_exact")
    env.reset(seed=0)
    n = min(len(voltages), env.n_steps)
    t0 = time.perf_counter()
    for k in range(n):
        env.step(voltages[k])
    return (time.perf_counter() - t0) / n * 1e6


WARM = "from omni_mj.experiment.warm import warm; print(warm())"


def jit_seconds() -> dict[str, float]:
    """Seconds of :func:`omni_mj.experiment.warm.warm` in a fresh interpreter with an empty
    numba cache (what a fresh venv's first run pays) and then with the cache it filled."""
    with tempfile.TemporaryDirectory() as cache:
        env = {"NUMBA_CACHE_DIR": cache, **_inherited()}
        first = float(subprocess.check_output([sys.executable, "-c", WARM], env=env, text=True))
        warm = float(subprocess.check_output([sys.executable, "-c", WARM], env=env, text=True))
    return {"jit_first_s": first, "jit_warm_s": warm}


def _inherited() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}


def ratios(duration: float = 5.0, rounds: int = ROUNDS) -> dict[str, float]:
    prepared, ctrl = spac_prepared(duration)
    best = dict.fromkeys(("loop", "run", "gym", "replay", "drive"), np.inf)
    out = None
    for _ in range(rounds):
        loop, voltages, _ = _time_closed_loop(prepared, ctrl)
        if out is None:
            import mujoco

            n_state = mujoco.mj_stateSize(prepared.model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            out = np.empty((1, len(voltages) * prepared.config.timing.substeps, n_state))
        measured = {
            "loop": loop,
            "run": _run_us(duration),
            "gym": _gym_us(voltages),
            "replay": replay_step_us(prepared, voltages, out),
            "drive": _time_constant_drive(prepared, out.shape[1]),
        }
        for key, value in measured.items():
            best[key] = min(best[key], value)
    return {
        **{f"{k}_us": v for k, v in best.items()},
        "loop_over_replay": best["loop"] / best["replay"],
        "run_over_mj_step": best["run"] / best["drive"],
        "gym_over_replay": best["gym"] / best["replay"],
    }


def main() -> dict[str, float]:
    r = ratios()
    print(
        f"SPAC closed loop, no recording / open-loop replay:      {r['loop_over_replay']:5.2f}"
        f"  (target ≤ 1.15; {r['loop_us']:.1f} / {r['replay_us']:.1f} µs)\n"
        f"omni-mj run us_per_step (timing.json) / bare mj_step:   {r['run_over_mj_step']:5.2f}"
        f"  (target ≤ 1.3; {r['run_us']:.1f} / {r['drive_us']:.1f} µs)\n"
        f"Gym env.step loop / replay:                             {r['gym_over_replay']:5.2f}"
        f"  (target ≤ 1.3; {r['gym_us']:.1f} / {r['replay_us']:.1f} µs)"
    )
    if "--no-jit" not in sys.argv:
        j = jit_seconds()
        print(
            f"JIT: first run with an empty cache {j['jit_first_s']:.1f} s (target ≤ 15 s), "
            f"warm start {j['jit_warm_s']:.2f} s (target ≤ 1 s)"
        )
        r.update(j)
    return r


if __name__ == "__main__":
    main()
