"""The README's and docs/' snippets run as printed, and their links resolve.

Every fenced ```python block of the pages in :data:`PAGES` is executed, each in a fresh empty
folder (the snippets are short runs: well under 5 s of CPU each). Every line of a ```sh block
that calls ``omni-mj`` (after optional ``VAR=value`` assignments) is run, the lines of one block
in one empty folder, in order, and must exit with status 0. The pages keep the commands that
take minutes (a bundled experiment's run, ``reproduce``, a sweep) and the syntax summaries with
placeholders (``FILE``, ``[--json]``) in ```text blocks, which are not run: nothing here is
skipped. Other ```sh lines (``make demo``) are not ``omni-mj`` calls and are not run either.
"""

from __future__ import annotations

import os
import re
import runpy
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from omni_mj import resources

ROOT = resources.checkout_root()
assert ROOT is not None, "the tests run from a checkout"
DOCS = ("usage", "experiment-files", "controllers", "interfaces", "outputs", "findings")
PAGES = ("README.md", *(f"docs/{name}.md" for name in DOCS))
"""The pages whose snippets are run (DESIGN.md and the generated reports have none to run)."""
LINKED = (
    *PAGES,
    "docs/DESIGN.md",
    "docs/benchmark.md",  # its commands take minutes: tests/bench/test_benchmark_doc.py runs them
    "docs/benchmark/LEADERBOARD.md",
    "examples/omni_mj_sta/README.md",
)
"""The pages whose relative links must resolve."""
FENCE = re.compile(r"^```(\w*)\n(.*?)^```$", re.M | re.S)
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
OMNI_MJ = Path(sys.executable).with_name("omni-mj")


def _blocks(page: str, language: str) -> list[str]:
    text = (ROOT / page).read_text(encoding="utf-8")
    return [body for lang, body in FENCE.findall(text) if lang == language]


def _cases(language: str) -> list[tuple[str, int, str]]:
    return [(p, i, b) for p in PAGES for i, b in enumerate(_blocks(p, language))]


def _id(case: tuple[str, int, str]) -> str:
    return f"{case[0]}#{case[1]}"


@pytest.mark.parametrize("case", _cases("python"), ids=_id)
def test_python_snippet_runs(case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    page, i, code = case
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    snippet = tmp_path / f"snippet_{i}.py"
    snippet.write_text(f"# {page}, python block {i}\n{code}", encoding="utf-8")
    runpy.run_path(str(snippet), run_name="__snippet__")  # a module while it runs (dataclasses)


def _commands(block: str) -> list[tuple[dict[str, str], list[str]]]:
    """The block's ``omni-mj`` calls: (environment assignments, argv), comments dropped."""
    out = []
    for line in block.splitlines():
        words = shlex.split(line, comments=True)
        env = {}
        while words and re.fullmatch(r"[A-Z_][A-Z0-9_]*=.*", words[0]):
            key, _, value = words.pop(0).partition("=")
            env[key] = value
        if words and words[0] == "omni-mj":
            out.append((env, words[1:]))
    return out


SH_CASES = [c for c in _cases("sh") if _commands(c[2])]


def test_the_pages_have_snippets_to_run():
    assert len(_cases("python")) >= 6
    assert sum(len(_commands(b)) for _, _, b in SH_CASES) >= 5


@pytest.mark.parametrize("case", SH_CASES, ids=_id)
def test_sh_commands_run(case, tmp_path: Path):
    page, _, block = case
    for env, argv in _commands(block):
        done = subprocess.run(
            [str(OMNI_MJ), *argv],
            cwd=tmp_path,
            env={**os.environ, **env},
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, f"{page}: omni-mj {shlex.join(argv)}\n{done.stderr}"


def _anchors(page: Path) -> set[str]:
    """GitHub's anchors of the page's headings."""
    anchors = set()
    for line in page.read_text(encoding="utf-8").splitlines():
        if line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            anchors.add(re.sub(r"\s", "-", re.sub(r"[^\w\s-]", "", title)))
    return anchors


@pytest.mark.parametrize("page", LINKED)
def test_links_resolve(page: str):
    source = ROOT / page
    text = FENCE.sub("", source.read_text(encoding="utf-8"))
    broken = []
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target):
            continue  # an external address
        path, _, anchor = target.partition("#")
        resolved = (source.parent / path).resolve() if path else source
        if not resolved.exists() or (anchor and anchor not in _anchors(resolved)):
            broken.append(target)
    assert not broken, f"{page}: links that do not resolve: {broken}"
