"""Closed-loop cost and memory (the runner's overhead; flat memory).

Reports, from one process each:
* the engine ratios, measured side by side (interleaved rounds, best of each):
  SPAC's closed loop without recording (1 kHz, physics 1 ms, the paper's circle) against an
  open-loop replay of the very voltages it applied (``mujoco.rollout`` from the same initial
  state: the honest floor, since chattering voltages cost more to simulate than a steady
  drive) and against bare ``mj_step`` under a constant drive;
* the recording ratios, side by side (interleaved rounds, best of each, rerun
  imported beforehand, a 20 s run): the loop plus writing the ``.rrd`` against the open-loop
  replay, and the loop streaming live (``--live``) to a local headless gRPC server
  (``rerun --serve-grpc`` on 127.0.0.1: the viewer's receiving end, without its rendering)
  against the loop without recording;
* closed-loop wall time per control step with SPAC / bare ``mj_step``;
* the same with the Rerun recording written (recording time spread over the steps);
* peak RSS of a 10-minute simulated run (control period 5 ms) and its RSS growth from 10 % of
  the run to 90 % of it: the result arrays are allocated (and their pages written) before the
  loop, so any growth is a leak.
"""

from __future__ import annotations

import dataclasses
import resource
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from bench_step import bench_mj_step

from omni_mj import cli
from omni_mj.controllers import BatchLaw
from omni_mj.experiment import config, pipeline
from omni_mj.experiment.results import SAMPLED_FIELDS
from omni_mj.experiment.runner import make_plant, run_controller, run_experiment
from omni_mj.paper.map.floor import replay_step_us, spac_prepared
from omni_mj.viz import live, recording  # imports rerun: before anything is timed
from omni_mj.viz.artifacts import write_recording

LEAK_LIMIT_MB = 5.0
"""RSS growth during the long run above which `make bench` fails: allocator noise is < 1 MB."""


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize() / 2**20


def closed_loop_us(duration: float = 5.0, record: bool = False) -> float:
    cfg = config.load(cli.EXPERIMENTS_DIR / "paper_a_exact.toml")
    cfg = dataclasses.replace(cfg, timing=dataclasses.replace(cfg.timing, duration=duration))
    spac = [c for c in cfg.controllers if c.type == "spac"]
    cfg = dataclasses.replace(cfg, controllers=tuple(spac))
    n = round(duration / cfg.timing.control_period)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        pipeline.run_and_save(cfg, Path(tmp), artifacts=[write_recording] if record else [])
        return (time.perf_counter() - t0) / n * 1e6


def _time_closed_loop(prepared, ctrl) -> tuple[float, np.ndarray, float]:
    """µs per control step of run_controller (loop and post-run signals), the voltages, and
    the controller's mean µs per step (its own clock, ``compute_us``)."""
    t0 = time.perf_counter()
    run = run_controller(prepared, ctrl)
    us = (time.perf_counter() - t0) / run.n_steps * 1e6
    assert run.status == "completed", run.reason
    return us, run.voltage, float(np.mean(run.compute_us))


class _Replay(BatchLaw):
    """A one-row law that costs nothing: it returns the voltages of a recorded run, in order."""

    def __init__(self, voltages: np.ndarray) -> None:  # no nominal model, no allocation
        self.voltages, self.k, self.n, self.diagnostics = voltages, -1, 1, {}
        self._voltage = np.zeros((1, 4))

    @property
    def voltage(self) -> np.ndarray:
        return self._voltage

    def reset(self) -> None:
        self.k = -1

    def step(self, t, q, qdot, wheel, q_d, qdot_d, qddot_d) -> np.ndarray:
        self.k += 1
        self._voltage[0] = self.voltages[self.k]
        return self._voltage


def _time_runner_alone(prepared, ctrl, voltages: np.ndarray) -> float:
    """µs per control step of the runner around a zero-cost controller (same trajectory)."""
    t0 = time.perf_counter()
    run = run_controller(prepared, ctrl, controller=_Replay(voltages))  # type: ignore[arg-type]
    return (time.perf_counter() - t0) / run.n_steps * 1e6


def _time_constant_drive(prepared, n_steps: int) -> float:
    """µs per bare ``mj_step`` driving at constant voltages (bench_step's drive)."""
    model, data, _ = make_plant(prepared)
    data.ctrl[:] = np.array([-8.0, 6.0, 9.0, -7.0])
    mujoco.mj_step(model, data, nstep=500)  # warm up, get moving
    t0 = time.perf_counter()
    mujoco.mj_step(model, data, nstep=n_steps)
    return (time.perf_counter() - t0) / n_steps * 1e6


def engine_ratios(duration: float = 5.0, rounds: int = 3) -> dict[str, float]:
    """Closed loop / replay and / constant drive, best of ``rounds`` interleaved rounds."""
    prepared, ctrl = spac_prepared(duration)
    best = {"loop": np.inf, "runner": np.inf, "replay": np.inf, "drive": np.inf, "law": np.inf}
    out = None
    for _ in range(rounds):
        loop, voltages, law = _time_closed_loop(prepared, ctrl)
        if out is None:
            model = prepared.model
            n_state = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            out = np.empty((1, len(voltages) * prepared.config.timing.substeps, n_state))
        runner = _time_runner_alone(prepared, ctrl, voltages)
        replay = replay_step_us(prepared, voltages, out)
        drive = _time_constant_drive(prepared, out.shape[1])
        for key, value in (
            ("loop", loop),
            ("runner", runner),
            ("replay", replay),
            ("drive", drive),
            ("law", law),
        ):
            best[key] = min(best[key], value)
    return {
        "loop_us": best["loop"],
        "runner_us": best["runner"],
        "law_us": best["law"],
        "replay_us": best["replay"],
        "drive_us": best["drive"],
        "loop_over_replay": best["loop"] / best["replay"],
        "loop_over_drive": best["loop"] / best["drive"],
        "runner_over_replay": best["runner"] / best["replay"],
        "replay_over_drive": best["replay"] / best["drive"],
    }


def print_engine_ratios(r: dict[str, float]) -> None:
    print(
        f"SPAC closed loop, no recording / open-loop replay (mujoco.rollout): "
        f"{r['loop_over_replay']:5.2f}  (target ≤ 1.3)\n"
        f"SPAC closed loop, no recording / constant-drive mj_step:           "
        f"{r['loop_over_drive']:5.2f}  (target ≤ 1.6)\n"
        f"runner around a zero-cost controller / replay:                    "
        f"{r['runner_over_replay']:5.2f}  (the loop's own cost)\n"
        f"replay of SPAC's voltages / constant-drive mj_step:                "
        f"{r['replay_over_drive']:5.2f}  (chattering costs physics)\n"
        f"per control step (best of the rounds): closed loop {r['loop_us']:.1f} µs = replay "
        f"{r['replay_us']:.1f} + SPAC law.step {r['law_us']:.1f} + loop and signals "
        f"{r['loop_us'] - r['replay_us'] - r['law_us']:.1f} µs (runner around a zero-cost law: "
        f"{r['runner_us']:.1f} µs)"
    )


def _grpc_sink() -> tuple[subprocess.Popen[bytes], str]:
    """A headless Rerun gRPC server on a free loopback port, listening: (process, its URL)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    cmd = [*live.rerun_cli(), "--serve-grpc", "--bind", "127.0.0.1", "--port", str(port)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return proc, f"rerun+http://127.0.0.1:{port}/proxy"
        except OSError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("the Rerun gRPC server did not start")


def _recording_round(prepared, ctrl, url: str, rrd: Path, out) -> dict[str, float]:
    """One round, side by side [µs per control step]: the loop alone, streaming live, the
    replay of its voltages, and the loop followed by writing the ``.rrd``; each as wall time
    and as CPU time of this process (all its threads: rerun's batcher and gRPC client too)."""
    n = len(prepared.samples.time)
    clocks = (time.perf_counter, time.process_time)
    marks = [tuple(c() for c in clocks)]

    def mark() -> None:
        marks.append(tuple(c() for c in clocks))

    _, voltages, _ = _time_closed_loop(prepared, ctrl)
    mark()
    stream = live.open_live([ctrl.label], url)
    run_controller(prepared, ctrl, on_chunk=stream)  # flushes at its end
    mark()
    stream.close()
    mark()
    replay_step_us(prepared, voltages, out)
    mark()
    run = run_controller(prepared, ctrl)
    recording.write_recording(rrd, prepared.model, [run])
    mark()
    legs = {"loop": (0, 1), "live": (1, 2), "replay": (3, 4), "record": (4, 5)}
    out_us = {}
    for name, (i, j) in legs.items():
        for c, suffix in ((0, ""), (1, "_cpu")):
            out_us[name + suffix] = (marks[j][c] - marks[i][c]) / n * 1e6
    return out_us


def recording_ratios(duration: float = 20.0, rounds: int = 3) -> dict[str, float]:
    """Loop + .rrd / replay and live-streamed loop / loop over interleaved rounds: the best
    and the median of the rounds' ratios (each from measurements side by side), in wall
    time and in CPU time."""
    prepared, ctrl = spac_prepared(duration)
    n = len(prepared.samples.time) * prepared.config.timing.substeps
    n_state = mujoco.mj_stateSize(prepared.model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    out = np.empty((1, n, n_state))
    proc, url = _grpc_sink()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            times = [_recording_round(prepared, ctrl, url, Path(tmp) / "r.rrd", out)
                     for _ in range(rounds)]  # fmt: skip
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    pairs = {"record_over_replay": ("record", "replay"), "record_over_loop": ("record", "loop"),
             "live_over_loop": ("live", "loop")}  # fmt: skip
    result = {f"{k}_us": min(t[k] for t in times) for k in times[0]}
    for key, (a, b) in pairs.items():
        for suffix in ("", "_cpu"):
            values = [t[a + suffix] / t[b + suffix] for t in times]
            result[key + suffix] = min(values)
            result[key + suffix + "_median"] = float(np.median(values))
    return result


def print_recording_ratios(r: dict[str, float]) -> None:
    def line(key: str) -> str:
        return (
            f"{r[key]:5.2f} (median {r[key + '_median']:4.2f}; CPU time {r[key + '_cpu']:4.2f}, "
            f"median {r[key + '_cpu_median']:4.2f})"
        )

    print(
        "recording ratios, per round side by side, best of rounds (and median):\n"
        f"SPAC 20 s run + writing the .rrd (rerun imported) / open-loop replay: "
        f"{line('record_over_replay')}  target ≤ 1.5\n"
        f"  of which the recording itself (run + .rrd / no-record run):        "
        f"{line('record_over_loop')}\n"
        f"SPAC loop streaming --live to a local gRPC server / no-record loop:  "
        f"{line('live_over_loop')}  target ≤ 1.2"
    )


def long_run_memory(minutes: float = 10.0) -> dict[str, float]:
    cfg = config.load(cli.EXPERIMENTS_DIR / "paper_a_exact.toml")
    timing = dataclasses.replace(cfg.timing, duration=60.0 * minutes, control_period=0.005)
    spac = tuple(c for c in cfg.controllers if c.type == "spac")
    cfg = dataclasses.replace(cfg, timing=timing, controllers=spac)
    samples: dict[int, float] = {}

    def progress(_label: str, fraction: float, _final: bool) -> None:
        samples.setdefault(int(fraction * 10), _rss_mb())

    rss0 = _rss_mb()
    t0 = time.perf_counter()
    result = run_experiment(cfg, progress=progress)
    wall = time.perf_counter() - t0
    run = result.runs[0]
    stored = sum(getattr(run, f).nbytes for f in SAMPLED_FIELDS)
    stored += sum(v.nbytes for v in run.diagnostics.values()) + run.qpos.nbytes + run.qpos_t.nbytes
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {
        "wall_s": wall,
        "rss_start_mb": rss0,
        "rss_10pct_mb": samples.get(1, float("nan")),
        "rss_end_mb": samples.get(9, float("nan")),
        "peak_rss_mb": peak,
        "result_arrays_mb": stored / 2**20,
        "status": run.status,
    }


def main() -> dict[str, float]:
    ratios = engine_ratios()
    print_engine_ratios(ratios)
    rec_ratios = recording_ratios()
    print_recording_ratios(rec_ratios)
    if "--ratios" in sys.argv:
        return {**ratios, **rec_ratios}
    step = bench_mj_step()
    loop = closed_loop_us()
    loop_rec = closed_loop_us(record=True)
    print(f"bare mj_step:                      {step:8.1f} µs")
    print(f"closed loop, SPAC, no recording:   {loop:8.1f} µs/step  ratio {loop / step:5.2f}")
    print(
        f"closed loop, SPAC, with recording: {loop_rec:8.1f} µs/step  ratio {loop_rec / step:5.2f}"
    )
    if "--quick" in sys.argv:
        return {"mj_step_us": step, "loop_us": loop, "loop_rec_us": loop_rec}
    mem = long_run_memory()
    growth = mem["rss_end_mb"] - mem["rss_10pct_mb"]
    print(
        f"10-min simulated run (5 ms control): {mem['wall_s']:.0f} s wall, peak RSS "
        f"{mem['peak_rss_mb']:.0f} MB (of which result arrays {mem['result_arrays_mb']:.0f} MB, "
        f"allocated up front); RSS at 10 % of the run {mem['rss_10pct_mb']:.0f} MB -> at 90 % "
        f"{mem['rss_end_mb']:.0f} MB: growth {growth:+.1f} MB (flat memory: ≈ 0)"
    )
    if growth > LEAK_LIMIT_MB:
        print(f"FAIL: memory grew {growth:.1f} MB during the run (limit {LEAK_LIMIT_MB} MB)")
        sys.exit(1)
    return {"mj_step_us": step, "loop_us": loop, "loop_rec_us": loop_rec, **mem}


if __name__ == "__main__":
    main()
