"""docs/benchmark.md's three commands run as printed: copy the example plugin, install it,
evaluate it through its entry-point name.

``pip install`` goes to a folder of the test's own (``--target``, no dependencies: omni_mj is
the one under test), which only the ``omni-mj`` subprocess gets on its ``PYTHONPATH``, so this
interpreter and its registry stay as they are; every other line runs as printed, in an empty
folder that sees the repository's ``examples/``.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from omni_mj import resources

ROOT = resources.checkout_root()
assert ROOT is not None, "the tests run from a checkout"
PAGE = ROOT / "docs" / "benchmark.md"
FENCE = re.compile(r"^```(\w*)\n(.*?)^```$", re.M | re.S)


def _sh_lines() -> list[list[str]]:
    blocks = [
        body for lang, body in FENCE.findall(PAGE.read_text(encoding="utf-8")) if lang == "sh"
    ]
    return [
        words
        for b in blocks
        for line in b.splitlines()
        if (words := shlex.split(line, comments=True))
    ]


def test_the_page_has_the_three_commands():
    assert [w[0] for w in _sh_lines()] == ["cp", "pip", "omni-mj"]


@pytest.mark.slow
def test_the_three_commands_score_the_example_plugin(tmp_path: Path):
    work, site = tmp_path / "work", tmp_path / "site"
    work.mkdir()
    (work / "examples").symlink_to(ROOT / "examples")
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(site), os.environ.get("PYTHONPATH")])),
    }
    for words in _sh_lines():
        if words[0] == "pip":
            argv = [
                sys.executable,
                "-m",
                "pip",
                "install",
                "--quiet",
                "--no-deps",
                "--target",
                str(site),
                *words[2:],
            ]
        elif words[0] == "omni-mj":
            argv = [sys.executable, "-m", "omni_mj.cli", *words[1:]]
        else:
            argv = words
        done = subprocess.run(argv, cwd=work, env=env, capture_output=True, text=True, timeout=1800)
        assert done.returncode == 0, f"{shlex.join(words)}\n{done.stdout}\n{done.stderr}"
    card = (work / "runs" / "evaluate" / "sta" / "SCORECARD.md").read_text(encoding="utf-8")
    assert card.startswith("# Scorecard: sta\n\n`sta` (plugin), against ctc, mpc.")
    assert "| sta | " in card  # its compute-time row: it was timed, not "could not be timed"
