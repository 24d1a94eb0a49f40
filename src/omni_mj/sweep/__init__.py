"""Sweeps: a grid of experiments × seeds, run in parallel and resumable.

A sweep file (TOML) names a base experiment, the axes to vary and the seeds
(:mod:`~omni_mj.sweep.spec`); the cells run on a process pool or on Ray
(:mod:`~omni_mj.sweep.backends`), each cell's record is written as it finishes, and
:mod:`~omni_mj.sweep.run` gathers them into ``table.csv`` and a figure.
"""

from omni_mj.sweep.run import load_sweep, parse_sweep, run_sweep

__all__ = ["load_sweep", "parse_sweep", "run_sweep"]
