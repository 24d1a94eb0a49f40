"""Faults of numba's on-disk cache cost a compile, never a run: a corrupt cache file, no
writable cache folder anywhere, two processes compiling into one empty cache at once. Each
runs in fresh interpreters with its own ``NUMBA_CACHE_DIR``; the run must succeed with at most
one line of note and give the numbers of a run with a sound cache, to the bit (the same
compiled code: no tolerance is needed).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

RUN = """
import dataclasses, json
from omni_mj import resources
from omni_mj.experiment import config
from omni_mj.experiment.config import ControllerConfig
from omni_mj.experiment.runner import run_experiment
cfg = config.load(resources.experiments_dir() / "paper_a_exact.toml")
cfg = dataclasses.replace(
    cfg,
    timing=dataclasses.replace(cfg.timing, duration=0.05),
    controllers=tuple(ControllerConfig(k, k, {}) for k in ("spac", "tsmc", "rbf_smc", "ctc")),
)
runs = run_experiment(cfg).runs
out = {r.controller: [r.status, r.q[-1].tolist(), r.voltage[-1].tolist()] for r in runs}
print(json.dumps(out))
"""

pytestmark = pytest.mark.slow  # fresh interpreters compile every kernel: tens of seconds each


def _run(cache: Path, **env: str) -> tuple[dict, str]:
    """The experiment in a fresh interpreter with ``cache`` as numba's cache folder: its
    numbers and its stderr."""
    full = {**os.environ, "NUMBA_CACHE_DIR": str(cache), **env}
    done = subprocess.run(
        [sys.executable, "-c", RUN], env=full, capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1]), _notes(done.stderr)


def _notes(stderr: str) -> str:
    return "\n".join(line for line in stderr.splitlines() if line.startswith("omni_mj:"))


@pytest.fixture(scope="module")
def sound(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    """The numbers with a sound cache (filled by a first run), and that cache."""
    cache = tmp_path_factory.mktemp("cache")
    first, notes = _run(cache)
    assert notes == ""
    assert list(cache.rglob("*.nbi")) and list(cache.rglob("*.nbc"))  # the cache was filled
    again, notes = _run(cache)
    assert again == first and notes == ""
    return first, cache


def test_corrupt_cache_files_cost_a_compile_and_are_replaced(sound, tmp_path):
    numbers, filled = sound
    cache = tmp_path / "cache"
    subprocess.run(["cp", "-r", str(filled), str(cache)], check=True)
    files = list(cache.rglob("*.nbi")) + list(cache.rglob("*.nbc"))
    for i, f in enumerate(files):  # garbage, or truncated
        f.write_bytes(
            b"\x80\x04not a pickle" if i % 2 else f.read_bytes()[: len(f.read_bytes()) // 3]
        )
    got, notes = _run(cache)
    assert got == numbers
    assert len(notes.splitlines()) == 1 and "unreadable" in notes
    got, notes = _run(cache)  # the cache was mended: no note, the same numbers
    assert got == numbers and notes == ""


def test_no_writable_cache_folder_anywhere_still_runs(sound, tmp_path):
    numbers, _ = sound
    blocked = tmp_path / "a_file"
    blocked.write_text("not a folder")
    # only the user-provided locator, pointing below a file: numba finds nowhere to write
    got, notes = _run(blocked / "cache", NUMBA_CACHE_LOCATOR_CLASSES="UserProvidedCacheLocator")
    assert got == numbers
    assert len(notes.splitlines()) == 1 and "no writable folder" in notes


def test_two_processes_compiling_into_one_empty_cache_at_once(sound, tmp_path):
    numbers, _ = sound
    cache = tmp_path / "cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", RUN], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]  # fmt: skip
    for p in procs:
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, err[-2000:]
        assert json.loads(out.strip().splitlines()[-1]) == numbers and _notes(err) == ""
    got, notes = _run(cache)  # and the cache they left is sound
    assert got == numbers and notes == ""
