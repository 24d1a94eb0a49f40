"""The command line's conventions: --version, --quiet, --json, help everywhere, bundled names,
``experiments`` and ``init``, the web viewer's port, and where outputs go outside a checkout."""

from __future__ import annotations

import argparse
import json
import socket
import tomllib
from pathlib import Path

import pytest

from omni_mj import cli, resources
from omni_mj.experiment import storage
from omni_mj.experiment.provenance import provenance
from omni_mj.paper.report import reproduce
from omni_mj.sweep import run as sweep
from omni_mj.viz import recording

BASE = (cli.EXPERIMENTS_DIR / "paper_a_exact.toml").read_text(encoding="utf-8")


def short_experiment(folder: Path) -> Path:
    """paper_a_exact for 0.2 s, CTC only, no recording or figures."""
    text = BASE[: BASE.index("[[controllers]]")]
    text = text.replace("duration = 20.0", "duration = 0.2").replace(
        "settle_time = 5.0", "settle_time = 0.1"
    )
    path = folder / "short.toml"
    path.write_text(text + '[[controllers]]\ntype = "ctc"\n\n[outputs]\nrecord = false\n')
    return path


def test_version_is_the_installed_one(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"omni-mj {resources.version()}\n"


def _actions(parser: argparse.ArgumentParser, where: str = "omni-mj"):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _actions(sub, f"{where} {name}")
        else:
            yield where, action


def test_every_argument_of_every_command_has_help() -> None:
    missing = [f"{w}: {a.dest}" for w, a in _actions(cli.build_parser()) if not a.help]
    assert missing == []


def test_experiments_lists_every_bundled_file_with_its_description(capsys) -> None:
    assert cli.main(["experiments"]) == 0
    out = capsys.readouterr().out
    files = sorted(cli.EXPERIMENTS_DIR.glob("*.toml")) + sorted(
        (cli.EXPERIMENTS_DIR / "sweeps").glob("*.toml")
    )
    assert len(files) >= 4
    for path in files:
        description = tomllib.loads(path.read_text(encoding="utf-8"))["description"]
        assert f"  {path.stem}" in out and description in out


def test_a_bundled_name_runs_where_a_path_would(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # no experiments/ here: the name is what finds the file
    assert cli.main(["check", "paper_a_exact", "--json"]) == 0
    by_name = json.loads(capsys.readouterr().out)
    assert cli.main(["check", str(cli.EXPERIMENTS_DIR / "paper_a_exact.toml"), "--json"]) == 0
    by_path = json.loads(capsys.readouterr().out)
    assert by_name == by_path
    assert by_name["status"] == "valid" and by_name["experiment"] == "paper_a_exact"
    feas = by_name["feasibility"]
    assert by_name["feasible"] == (feas["peak_voltage"] <= feas["voltage_limit"])
    assert list(tmp_path.iterdir()) == []


def test_run_json_is_one_object_on_stdout_matching_the_run_folder(tmp_path: Path, capsys):
    path = short_experiment(tmp_path)
    assert cli.main(["run", str(path), "--json", "--out", str(tmp_path / "r")]) == 0
    out, err = capsys.readouterr()
    summary = json.loads(out)  # the whole of stdout is one JSON document
    assert out.count("\n") == 1 and "ctc" in err  # the progress went to stderr
    assert summary["status"] == "completed" and summary["run_folder"] == str(tmp_path / "r")
    metrics = storage.read_json(tmp_path / "r" / "metrics.json")
    for key in cli.commands.HEADLINE:
        assert summary["runs"]["ctc"][key] == metrics["ctc"][key]


@pytest.mark.parametrize("where", ["before", "after"])
def test_quiet_leaves_stderr_empty_and_stdout_the_result(tmp_path: Path, capsys, where: str):
    path = short_experiment(tmp_path)
    args = ["run", str(path), "--out", str(tmp_path / "r"), "--no-figures"]
    assert cli.main(["-q", *args] if where == "before" else [*args, "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "run folder:" in out and "ctc" in out


def test_init_copies_an_experiment_and_refuses_to_overwrite(tmp_path: Path, capsys) -> None:
    assert cli.main(["init", "paper_b_uncertain", str(tmp_path / "mine")]) == 0
    copy = tmp_path / "mine" / "paper_b_uncertain.toml"
    original = (cli.EXPERIMENTS_DIR / "paper_b_uncertain.toml").read_bytes()
    assert copy.read_bytes() == original
    copy.write_text("# my edits\n", encoding="utf-8")
    assert cli.main(["init", "paper_b_uncertain", str(tmp_path / "mine")]) == 2
    assert "exists already" in capsys.readouterr().err
    assert copy.read_text(encoding="utf-8") == "# my edits\n"
    assert cli.main(["init", "paper_z"]) == 2
    assert "names: paper_a_exact, paper_b_uncertain, smoke, uncertainty" in capsys.readouterr().err


def test_init_of_a_sweep_brings_its_base_and_gives_the_same_grid(tmp_path: Path) -> None:
    assert cli.main(["init", "smoke", str(tmp_path)]) == 0
    copied = sweep.load_sweep(tmp_path / "smoke.toml")
    bundled = sweep.load_sweep(cli.EXPERIMENTS_DIR / "sweeps" / "smoke.toml")
    assert copied.base == tmp_path / "paper_b_uncertain.toml"
    assert [c.cell_id for c in copied.cells] == [c.cell_id for c in bundled.cells]
    assert [c.document for c in copied.cells] == [c.document for c in bundled.cells]


def test_replay_names_a_taken_port_before_any_viewer_starts(tmp_path: Path, capsys, monkeypatch):
    (tmp_path / "recording.rrd").write_bytes(b"")  # replay checks only that the file is there
    monkeypatch.setattr(recording, "open_viewer", lambda *a, **k: pytest.fail("viewer started"))
    with socket.socket() as holder:
        holder.bind(("127.0.0.1", 0))
        holder.listen()
        port = holder.getsockname()[1]
        assert cli.main(["replay", str(tmp_path), "--web", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"omni-mj: error: --port: port {port} on 127.0.0.1 is taken (")
    assert err.endswith("another viewer?); choose a free one\n") and err.count("\n") == 1


def test_outside_a_checkout_outputs_go_under_the_current_folder(tmp_path, monkeypatch) -> None:
    root = resources.checkout_root()
    assert root is not None and reproduce.report_dir() == root / "docs" / "reproduction"
    assert ("git_commit" in provenance()) == (root / ".git").exists()
    monkeypatch.setattr(resources, "checkout_root", lambda: None)  # as an installed wheel
    monkeypatch.chdir(tmp_path)
    assert reproduce.report_dir() == tmp_path / "reproduction"  # evaluated at call time
    meta = provenance()
    assert "git_commit" not in meta and meta["omni_mj_version"] == resources.version()
