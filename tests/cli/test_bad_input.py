"""Every malformed input gets one clear message naming the field, exit status 2, no traceback."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pytest

from omni_mj import cli

BASE = """
name = "t"
seed = 0
[plant]
variant = "nominal"
[nominal]
model = "derived"
params = "mjcf"
[reference]
kind = "circle"
radius = 1.0
rate = 0.5
[timing]
physics_step = 0.001
control_period = 0.002
duration = 1.0
[metrics]
settle_time = 0.5
[[controllers]]
type = "spac"
"""


def edit(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


CASES = [
    # (id, file text, expected fragment of the message)
    (
        "unknown-root-key",
        edit("seed = 0", 'seed = 0\ncolour = "red"'),
        "experiment: unknown key 'colour'",
    ),
    (
        "unknown-timing-key",
        edit("duration = 1.0", "duration = 1.0\nstep = 3"),
        "timing: unknown key 'step'",
    ),
    (
        "duration-string",
        edit("duration = 1.0", 'duration = "long"'),
        "timing.duration must be a finite number > 0, got 'long'",
    ),
    (
        "duration-negative",
        edit("duration = 1.0", "duration = -1.0"),
        "timing.duration must be a finite number > 0, got -1.0",
    ),
    (
        "duration-zero",
        edit("duration = 1.0", "duration = 0"),
        "timing.duration must be a finite number > 0, got 0",
    ),
    (
        "physics-step-zero",
        edit("physics_step = 0.001", "physics_step = 0.0"),
        "timing.physics_step must be a finite number > 0",
    ),
    (
        "period-not-multiple",
        edit("control_period = 0.002", "control_period = 0.0015"),
        "timing.control_period must be a whole multiple",
    ),
    (
        "period-smaller",
        edit("control_period = 0.002", "control_period = 0.0005"),
        "timing.control_period must be a whole multiple",
    ),
    (
        "duration-nan",
        edit("duration = 1.0", "duration = nan"),
        "timing.duration must be a finite number > 0, got nan",
    ),
    (
        "radius-inf",
        edit("radius = 1.0", "radius = inf"),
        "reference.radius must be a finite number > 0, got inf",
    ),
    (
        "unknown-reference",
        edit('kind = "circle"', 'kind = "spiral"'),
        "reference.kind must be one of ['circle', 'figure8', 'line', 'square']",
    ),
    (
        "unknown-heading-mode",
        edit('kind = "circle"', 'kind = "circle"\nheading_mode = "north"'),
        "reference.heading_mode must be one of",
    ),
    ("rate-zero", edit("rate = 0.5", "rate = 0.0"), "reference.rate must be non-zero for a circle"),
    (
        "unknown-controller",
        edit('type = "spac"', 'type = "pid"'),
        "controllers[0].type must be one of "
        "['ctc', 'lqr', 'mpc', 'pid_ff', 'rbf_smc', 'spac', 'tsmc']",
    ),
    (
        "empty-controllers",
        edit("seed = 0", "seed = 0\ncontrollers = []").replace(
            '[[controllers]]\ntype = "spac"\n', ""
        ),
        "controllers must be a non-empty list",
    ),
    (
        "no-controllers",
        BASE.replace('[[controllers]]\ntype = "spac"\n', ""),
        "controllers must be a non-empty list",
    ),
    (
        "duplicate-label",
        BASE + '[[controllers]]\ntype = "spac"\n',
        "controllers[1].label 'spac' is used twice",
    ),
    ("unknown-gain", BASE + "[controllers.gains]\ngama = 3.0\n", "unknown gain 'gama'"),
    (
        "negative-gain",
        BASE + "[controllers.gains]\ngamma = -3.0\n",
        "SPACGains.gamma must be a finite number > 0",
    ),
    ("zero-K", BASE + "[controllers.gains]\nK = 0.0\n", "SPACGains.K"),
    ("gain-wrong-type", BASE + '[controllers.gains]\nLambda = "big"\n', "SPACGains.Lambda"),
    (
        "unknown-variant",
        edit('variant = "nominal"', 'variant = "2F"'),
        "plant.variant must be one of ['1.5F', 'nominal']",
    ),
    (
        "unknown-plant-field",
        edit('variant = "nominal"', 'variant = "nominal"\nmass = 3'),
        "unknown plant field 'mass'",
    ),
    (
        "bad-plant-scale",
        edit('variant = "nominal"', 'variant = "nominal"\nbase_mass_scale = 0'),
        "plant.base_mass_scale must be a finite number > 0, got 0",
    ),
    (
        "bad-friction",
        edit('variant = "nominal"', 'variant = "nominal"\nfloor_friction = -1'),
        "plant.floor_friction must be a finite number > 0",
    ),
    (
        "unknown-nominal-model",
        edit('model = "derived"', 'model = "exact"'),
        "nominal.model must be one of ['derived', 'paper']",
    ),
    (
        "unknown-param-source",
        edit('params = "mjcf"', 'params = "guess"'),
        "nominal.params must be one of ['mjcf', 'plant', 'table1']",
    ),
    (
        "bad-initial",
        BASE + "[initial]\nq = [0.5, 0.5]\n",
        "initial.q must be a list of 3 finite numbers",
    ),
    ("bad-seed", edit("seed = 0", "seed = -4"), "seed must be a whole number ≥ 0, got -4"),
    ("seed-float", edit("seed = 0", "seed = 1.5"), "seed must be a whole number ≥ 0, got 1.5"),
    (
        "settle-after-end",
        edit("settle_time = 0.5", "settle_time = 3.0"),
        "metrics.settle_time must be < timing.duration",
    ),
    (
        "bad-delay",
        BASE + "[disturbances]\ndelay_steps = -1\n",
        "disturbances.delay_steps must be a whole number ≥ 0, got -1",
    ),
    (
        "bad-noise",
        BASE + "[disturbances.noise]\nq = [0.1, -0.1, 0.0]\n",
        "disturbances.noise.q standard deviations must be ≥ 0",
    ),
    (
        "bad-force-kind",
        BASE + '[[disturbances.forces]]\nkind = "kick"\nvalue = [1, 0, 0]\n',
        "disturbances.forces[0].kind must be one of ['constant', 'step', 'impulse', 'sinusoid']",
    ),
    (
        "bad-force-value",
        BASE + '[[disturbances.forces]]\nkind = "step"\nvalue = [1, 0]\n',
        "disturbances.forces[0].value must be a list of 3 finite numbers",
    ),
    (
        "bool-for-number",
        edit("radius = 1.0", "radius = true"),
        "reference.radius must be a finite number > 0, got True",
    ),
    (
        "record-not-bool",
        BASE + '[outputs]\nrecord = "yes"\n',
        "outputs.record must be true or false, got 'yes'",
    ),
    ("not-toml", "name = \n[[[", "is not valid TOML"),
    (
        "duration-below-two-periods",
        edit("duration = 1.0", "duration = 0.003").replace("settle_time = 0.5", "settle_time = 0"),
        "timing.duration must cover at least 2 control periods (≥ 0.004 s), got 0.003",
    ),
    (
        "delay-longer-than-run",
        BASE + "[disturbances]\ndelay_steps = 500\n",
        "disturbances.delay_steps (500 control periods = 1 s) must be shorter than timing.duration",
    ),
    (
        "spin-without-rate",
        edit('kind = "circle"', 'kind = "circle"\nheading_mode = "spin"'),
        "reference.spin_rate must be non-zero with heading_mode = 'spin'",
    ),
    (
        "spin-rate-unused",
        edit('kind = "circle"', 'kind = "circle"\nspin_rate = 0.3'),
        "reference.spin_rate is only used with heading_mode = 'spin', got heading_mode 'fixed'",
    ),
    (
        "back-emf-paper-model",
        edit('model = "derived"', 'model = "paper"\nback_emf = true'),
        "nominal.back_emf = true needs nominal.model = 'derived'",
    ),
    (
        "sweep-file-given",
        'base = "a.toml"\nseeds = 2\n[[axes]]\nfield = "plant.mass_scale"\nvalues = [1.0]\n',
        "is a sweep file (it has base and axes), not an experiment file: run it with omni-mj sweep",
    ),
    (
        "infeasible-reference",
        edit("rate = 0.5", "rate = 3.0"),
        "reference is infeasible for this robot: peak wheel voltage",
    ),
    (
        "physics-step-tiny",
        edit("physics_step = 0.001", "physics_step = 1e-308"),
        "timing.physics_step must be ≤ 0.005 s for stable contacts and ≥ 1e-05 s",
    ),
    (
        "period-huge",
        edit("control_period = 0.002", "control_period = 1e308"),
        "timing.control_period must be a whole multiple (≥ 1) of timing.physics_step, got 1e+308",
    ),
    # --- a key that the table's kind does not use ---
    (
        "width-on-step-force",
        BASE + '[[disturbances.forces]]\nkind = "step"\nvalue = [1, 0, 0]\nwidth = 0.2\n',
        "disturbances.forces[0].width is only used with kind = 'impulse', got kind 'step'",
    ),
    (
        "frequency-on-impulse",
        BASE + '[[disturbances.forces]]\nkind = "impulse"\nvalue = [1, 0, 0]\nfrequency = 2\n',
        "disturbances.forces[0].frequency is only used with kind = 'sinusoid', got kind 'impulse'",
    ),
    (
        "start-on-constant-force",
        BASE + '[[disturbances.forces]]\nkind = "constant"\nvalue = [1, 0, 0]\nstart = 1.0\n',
        "disturbances.forces[0].start is only used with kind = 'step' or 'impulse' or 'sinusoid', "
        "got kind 'constant'",
    ),
    (
        "radius-on-figure8",
        edit('kind = "circle"', 'kind = "figure8"'),
        "reference.radius is only used with kind = 'circle', got kind 'figure8'",
    ),
    (
        "size-on-circle",
        edit('kind = "circle"', 'kind = "circle"\nsize = 2.0'),
        "reference.size is only used with kind = 'figure8' or 'square', got kind 'circle'",
    ),
    (
        "speed-on-circle",
        edit('kind = "circle"', 'kind = "circle"\nspeed = 0.5'),
        "reference.speed is only used with kind = 'square', got kind 'circle'",
    ),
    (
        "square-speed-zero",
        edit('kind = "circle"\nradius = 1.0\nrate = 0.5\n', 'kind = "square"\nspeed = 0\n'),
        "reference.speed must be a finite number > 0, got 0",
    ),
    (
        "velocity-on-circle",
        edit('kind = "circle"', 'kind = "circle"\nvelocity = [1.0, 0.0]'),
        "reference.velocity is only used with kind = 'line', got kind 'circle'",
    ),
    (
        "rate-on-line",
        edit('kind = "circle"\nradius = 1.0\n', 'kind = "line"\n'),
        "reference.rate is only used with kind = 'circle' or 'figure8', got kind 'line'",
    ),
    (
        "center-on-line",
        edit('kind = "circle"\nradius = 1.0\nrate = 0.5', 'kind = "line"\ncenter = [1.0, 0.0]'),
        "reference.center is only used with kind = 'circle' or 'figure8' or 'square', got kind "
        "'line' (the keys of kind 'line': ['heading', 'heading_mode', 'kind', 'spin_rate', "
        "'start', 'velocity'])",
    ),
    (
        "heading-with-tangent",
        edit('kind = "circle"', 'kind = "circle"\nheading_mode = "tangent"\nheading = 1.0'),
        "reference.heading is only used with heading_mode = 'fixed' or 'spin', "
        "got heading_mode 'tangent'",
    ),
    # --- names of what becomes a file or folder ---
    *[
        (f"name-{tag}", edit('name = "t"', f"name = {value}"), f"name must be 1–64 letters{rest}")
        for tag, value, rest in [
            ("parent", '"../x"', ""),
            ("slash", '"a/b"', ""),
            ("dot", '"."', ""),
            ("hidden", '".x"', ""),
            ("option", '"-rf"', ""),
            ("empty", '""', ""),
            ("space", '"a b"', ""),
            ("unicode", '"é"', ""),
            ("long", '"' + "x" * 65 + '"', ""),
            ("number", "3", ", digits, '_', '-' or '.' (not starting with '-' or '.'): it names"),
        ]
    ],
    (
        "label-parent",
        edit('type = "spac"', 'type = "spac"\nlabel = "../../x"'),
        "controllers[0].label must be 1–64 letters, digits",
    ),
    (
        "label-case-twice",
        BASE + '[[controllers]]\ntype = "spac"\nlabel = "SPAC"\n',
        "controllers[1].label 'SPAC' is used twice; labels must be unique (ignoring case",
    ),
    # --- the workspace ---
    (
        "start-far-away",
        BASE + "[initial]\nq = [1e6, 0.0, 0.0]\n",
        "initial.q = [1000000.0, 0.0, 0.0] is outside the workspace: |X|, |Y| must be ≤ 50 m",
    ),
    (
        "start-just-outside",
        BASE + "[initial]\nq = [0.0, -50.5, 0.0]\n",
        "initial.q = [0.0, -50.5, 0.0] is outside the workspace",
    ),
    (
        "start-heading-absurd",
        BASE + "[initial]\nq = [0.0, 0.0, 1e300]\n",
        "and |θ| ≤ 10000 rad",
    ),
    (
        "reference-far-away",
        edit("rate = 0.5", "rate = 0.5\ncenter = [60.0, 0.0]"),
        "reference leaves the workspace: its circle reaches |X| or |Y| = 61 m",
    ),
    (
        "reference-huge",
        edit("radius = 1.0", "radius = 1e300"),
        "reference leaves the workspace: its circle reaches |X| or |Y| = 1e+300 m",
    ),
    (
        "line-runs-away",
        edit(
            'kind = "circle"\nradius = 1.0\nrate = 0.5\n', 'kind = "line"\nvelocity = [100.0, 0]\n'
        ),
        "reference leaves the workspace: its line reaches |X| or |Y| = 100 m",
    ),
    (
        "heading-absurd",
        edit('kind = "circle"', 'kind = "circle"\nheading = -1e20'),
        "reference.heading must be within ±10000 rad, got -1e+20",
    ),
    (
        "rate-absurd",
        edit("rate = 0.5", "rate = 1e308"),
        "reference.rate must be within ±1000 rad/s, got 1e+308",
    ),
    (
        "spin-rate-absurd",
        edit('kind = "circle"', 'kind = "circle"\nheading_mode = "spin"\nspin_rate = -1e300'),
        "reference.spin_rate must be within ±1000 rad/s, got -1e+300",
    ),
    # --- found by the fuzzer (tests/fuzz) ---
    (
        "fuzz-wheel-mass-scale-tiny",  # MuJoCo's compiler raised ValueError: a traceback
        edit('variant = "nominal"', 'variant = "nominal"\nwheel_mass_scale = 1e-9'),
        "plant.wheel_mass_scale must be within [0.001, 1000] (a factor on the nominal robot's "
        "value), got 1e-09",
    ),
    (
        "fuzz-base-mass-scale-huge",
        edit('variant = "nominal"', 'variant = "nominal"\nbase_mass_scale = 1e300'),
        "plant.base_mass_scale must be within [0.001, 1000]",
    ),
    (
        "fuzz-gain-huge",  # the run overflowed: numpy RuntimeWarnings on stderr, then diverged
        BASE + "[controllers.gains]\nLambda = [1e300, 1e300, 1e300]\n",
        "controllers[0].gains: SPACGains.Lambda must be within ±1e+06 (larger gains only "
        "saturate the motors), got [1e+300, 1e+300, 1e+300]",
    ),
    (
        "fuzz-adaptation-gain-huge",
        BASE + "[controllers.gains]\ngamma = 1e300\n",
        "controllers[0].gains: SPACGains.gamma must be within ±1e+06",
    ),
    (
        "fuzz-noise-huge",  # the controllers overflowed: RuntimeWarnings, then diverged
        BASE + "[disturbances.noise]\nq = [1e300, 0.0, 0.0]\n",
        "disturbances.noise.q standard deviations must be ≤ 50 (the workspace's half-width in "
        "m: more is no measurement), got [1e+300, 0.0, 0.0]",
    ),
    (
        "fuzz-wheel-noise-huge",
        BASE + "[disturbances.noise]\nwheel_speed = 1e300\n",
        "disturbances.noise.wheel_speed standard deviations must be ≤ 50",
    ),
    (
        "fuzz-leakage-unstable",  # check said valid, run refused it: now check builds them too
        BASE + "[controllers.gains]\nleakage = 1e3\n",
        "controllers[0] ('spac'): SPACGains.leakage: sigma*gamma*dt must be <= 1 for the "
        "forward-Euler update",
    ),
    (
        "fuzz-force-huge",  # the ode plant's RK4 overflowed: a ValueError traceback
        BASE.replace('variant = "nominal"', 'variant = "nominal"\nbackend = "ode"')
        + '[[disturbances.forces]]\nkind = "constant"\nvalue = [1e300, 0, 0]\n',
        "disturbances.forces[0].value must be within ±1e+12 (N, N, N m), got [1e+300, 0.0, 0.0]",
    ),
    (
        "fuzz-payload-huge",  # with run_anyway on the ode plant: RuntimeWarnings in the metrics
        edit('variant = "nominal"', 'variant = "nominal"\npayload_mass = 1e300'),
        "plant.payload_mass must be ≤ 1000 kg, got 1e+300",
    ),
    # --- nesting ---
    (
        "nested-deeper-than-the-limit",
        BASE + "deep = " + "[" * 40 + "]" * 40 + "\n",
        "is nested deeper than 32 levels of tables and arrays",
    ),
    (
        "nested-deeper-than-python",
        BASE + "deep = " + "[" * 5000 + "]" * 5000 + "\n",
        "is nested deeper than 32 levels of tables and arrays",
    ),
    (
        "nested-tables",
        BASE + "[" + ".".join(["a"] * 40) + "]\n",
        "is nested deeper than 32 levels of tables and arrays",
    ),
]


def run_cli(argv: list[str], capsys) -> tuple[int, str, str]:
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(("text", "fragment"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_experiment_file(tmp_path: Path, capsys, text: str, fragment: str):
    path = tmp_path / "bad.toml"
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    code, out, err = run_cli(["check", str(path)], capsys)
    assert code == 2, (out, err)
    assert fragment in err, err
    assert "Traceback" not in err + out
    assert len(err.strip().splitlines()) == 1, err


def test_good_file_passes_check(tmp_path: Path, capsys):
    path = tmp_path / "good.toml"
    path.write_text(BASE, encoding="utf-8")
    code, out, _ = run_cli(["check", str(path)], capsys)
    assert code == 0
    assert "valid" in out


def test_unreadable_file(tmp_path: Path, capsys):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00garbage")
    code, _, err = run_cli(["check", str(path)], capsys)
    assert code == 2
    assert "cannot read experiment file" in err or "is not valid TOML" in err


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (
            ["run", "/no/such/file.toml"],
            "argument file: no such file nor bundled experiment: '/no/such/file.toml'; "
            "bundled experiments: paper_a_exact, paper_b_uncertain",
        ),
        (
            ["sweep", "/no/such/sweep.toml"],
            "argument file: no such file nor bundled sweep: '/no/such/sweep.toml'; "
            "bundled sweeps: smoke, uncertainty",
        ),
        (["check", "paper_c"], "no such file nor bundled experiment: 'paper_c'"),
        (["sweep", "paper_a_exact"], "no such file nor bundled sweep: 'paper_a_exact'"),
        (["replay", ".", "--web", "--port", "0"], "must be a port number from 1 to 65535"),
        (["replay", ".", "--port", "http"], "must be a port number from 1 to 65535, got 'http'"),
        (["run"], "the following arguments are required: file"),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
        (["run", "experiments/paper_a_exact.toml", "--bogus"], "unrecognized arguments: --bogus"),
        (["validate-model", "--duration", "-3"], "must be a finite number > 0, got '-3'"),
        (["validate-model", "--seed", "x"], "must be a whole number ≥ 0, got 'x'"),
        (["replay", "/no/such/run"], "no such run folder: /no/such/run"),
        (["replay", "/dev/null"], "/dev/null is not a folder, so not a run folder"),
        (["replay", __file__], f"{__file__} is not a folder, so not a run folder"),
        # found by the fuzzer: Path.exists() raised OSError (ENAMETOOLONG) through argparse
        (["check", "a" * 5000], f"cannot read {'a' * 5000}: File name too long"),
        (["replay", "a" * 5000], f"cannot read {'a' * 5000}: File name too long"),
    ],
    ids=lambda v: " ".join(v)[:40] if isinstance(v, list) else None,
)
def test_bad_cli_flags(argv: list[str], fragment: str, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    _, err = capsys.readouterr()
    assert fragment in err
    assert "Traceback" not in err
    assert err.startswith("omni-mj: error: ") and len(err.splitlines()) == 1, err  # the fuzzer


@pytest.mark.parametrize(
    "argv",
    [
        ["run", str(cli.EXPERIMENTS_DIR / "paper_a_exact.toml"), "--no-record", "--out"],
        ["validate-model", "--duration", "1", "--out"],
        ["sweep", str(cli.EXPERIMENTS_DIR / "sweeps" / "smoke.toml"), "--out"],
    ],
    ids=["run", "validate-model", "sweep"],
)
def test_output_folder_name_too_long(tmp_path: Path, capsys, monkeypatch, argv: list[str]):
    """Found by the fuzzer: an --out name too long for the file system was an OSError
    traceback (Path.exists raises ENAMETOOLONG)."""
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli([*argv, "x" * 5000], capsys)
    assert code == 2, (out, err)
    last = err.splitlines()[-1]  # run and sweep announce themselves first
    assert last == f"omni-mj: error: --out: {'x' * 5000}: File name too long", err[-200:]
    assert "Traceback" not in err and list(tmp_path.iterdir()) == []


def test_unknown_controller_flag(tmp_path: Path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the default run folder is runs/<name> under the current one
    code, _, err = run_cli(
        [
            "run",
            str(cli.EXPERIMENTS_DIR / "paper_a_exact.toml"),
            "--controller",
            "pid",
            "--no-record",
        ],
        capsys,
    )
    assert code == 2
    assert err == (
        "omni-mj: error: --controller: no controller labelled 'pid' nor of that type; "
        "labels: ['spac', 'tsmc', 'rbf_smc', 'ctc']\n"
    )
    assert list(tmp_path.iterdir()) == []  # refused before the run folder was made


def test_validate_model_step_limit(capsys):
    code, _, err = run_cli(["validate-model", "--physics-step", "0.01"], capsys)
    assert code == 2
    assert "--physics-step must be ≤ 0.005 s" in err
    code, _, err = run_cli(["validate-model", "--physics-step", "1e-300"], capsys)
    assert code == 2
    assert "and ≥ 1e-05 s (smaller steps only cost time), got 1e-300" in err


def test_replay_without_recording(tmp_path: Path, capsys):
    code, _, err = run_cli(["replay", str(tmp_path)], capsys)
    assert code == 2
    assert "has no recording.rrd" in err


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", str(cli.EXPERIMENTS_DIR / "sweeps" / "smoke.toml"), "--out", "{file}"],
        ["validate-model", "--duration", "1", "--out", "{file}"],
        ["run", str(cli.EXPERIMENTS_DIR / "paper_a_exact.toml"), "--no-record", "--out", "{file}"],
    ],
    ids=["sweep", "validate-model", "run"],
)
def test_output_folder_is_a_file(tmp_path: Path, capsys, argv: list[str]):
    target = tmp_path / "f"
    target.write_text("mine", encoding="utf-8")
    code, out, err = run_cli([a.format(file=target) for a in argv], capsys)
    assert code == 2, (out, err)
    assert f"--out: {target} is a file, not a folder" in err
    assert "Traceback" not in err + out
    assert target.read_text(encoding="utf-8") == "mine"


@pytest.mark.parametrize(
    ("argv", "kind", "marker"),
    [
        (["sweep", str(cli.EXPERIMENTS_DIR / "sweeps" / "smoke.toml")], "sweep", "sweep.json"),
        (["validate-model", "--duration", "1"], "model-validation", "validation.json"),
    ],
)
def test_foreign_folder_is_not_written_into(tmp_path: Path, capsys, argv, kind, marker):
    (tmp_path / "mine.txt").write_text("mine", encoding="utf-8")
    code, _, err = run_cli([*argv, "--out", str(tmp_path)], capsys)
    assert code == 2
    assert f"is a non-empty folder that is not a {kind} folder (it has no {marker})" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt"]


def test_replay_without_a_display_points_to_the_web_viewer(tmp_path: Path, capsys, monkeypatch):
    (tmp_path / "recording.rrd").write_bytes(b"")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(cli.sys, "platform", "linux")
    code, _, err = run_cli(["replay", str(tmp_path)], capsys)
    assert code == 2
    assert "no display for the native viewer" in err and f"replay {tmp_path} --web" in err


SMOKE = cli.EXPERIMENTS_DIR / "sweeps" / "smoke.toml"
BIG = 1 << 20  # the documented input-file limit, 1 MiB


def _make(tmp_path: Path, what: str) -> str:
    """An input path of the kind ``what``, made under ``tmp_path``."""
    if what == "directory":
        return str(tmp_path)
    if what == "link-to-directory":
        (tmp_path / "link.toml").symlink_to(tmp_path)
        return str(tmp_path / "link.toml")
    if what == "fifo":  # opening it for reading would block: it must be refused unopened
        os.mkfifo(tmp_path / "pipe.toml")
        return str(tmp_path / "pipe.toml")
    if what == "oversized":
        path = tmp_path / "big.toml"
        path.write_text(BASE + "#" * (BIG - len(BASE.encode())) + "\n", encoding="utf-8")
        return str(path)
    if what == "sweep-name-escapes":
        path = tmp_path / "escape.toml"
        base = cli.EXPERIMENTS_DIR / "paper_b_uncertain.toml"
        path.write_text(f'name = "../../x"\nbase = "{base}"\n[[axes]]\nfield = "uncertainty"\n'
                        "values = [1.0]\n", encoding="utf-8")  # fmt: skip
        return str(path)
    if what == "sweep-base-device":
        path = tmp_path / "dev.toml"
        path.write_text('base = "/dev/zero"\n[[axes]]\nfield = "uncertainty"\nvalues = [1.0]\n')
        return str(path)
    return what  # a device such as /dev/null


FILE_CASES = [
    # (id, command, input kind, expected message; {path} is the input path)
    ("check-directory", "check", "directory", "experiment file {path}: it is a directory, not a"),
    ("run-directory", "run", "directory", "experiment file {path}: it is a directory, not a"),
    ("check-link-to-dir", "check", "link-to-directory", "{path}: it is a directory, not a"),
    ("check-dev-null", "check", "/dev/null", "file /dev/null: it is a character device, not a"),
    ("run-dev-zero", "run", "/dev/zero", "file /dev/zero: it is a character device, not a"),
    ("check-fifo", "check", "fifo", "{path}: it is a named pipe (FIFO), not a regular file"),
    ("sweep-directory", "sweep", "directory", "sweep file {path}: it is a directory, not a"),
    ("sweep-dev-zero", "sweep", "/dev/zero", "sweep file /dev/zero: it is a character device"),
    (
        "check-oversized",
        "check",
        "oversized",
        f"experiment file {{path}} is {BIG + 1} bytes, over the limit of {BIG} bytes (1 MiB)",
    ),
    (
        "sweep-oversized",
        "sweep",
        "oversized",
        f"sweep file {{path}} is {BIG + 1} bytes, over the limit of {BIG} bytes (1 MiB)",
    ),
    (
        "sweep-name-escapes",
        "sweep",
        "sweep-name-escapes",
        "name must be 1–64 letters, digits, '_', '-' or '.' (not starting with '-' or '.'): it "
        "names a file or folder; got '../../x'",
    ),
    (
        "sweep-base-device",
        "sweep",
        "sweep-base-device",
        "base: cannot read experiment file /dev/zero: it is a character device, not a regular",
    ),
]


@pytest.mark.parametrize(
    ("command", "what", "fragment"), [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES]
)
def test_input_files_that_cannot_be_experiments(
    tmp_path: Path, capsys, monkeypatch, command: str, what: str, fragment: str
):
    work = tmp_path / "work"  # the current folder: default outputs would land here
    work.mkdir()
    monkeypatch.chdir(work)
    (tmp_path / "in").mkdir()
    path = _make(tmp_path / "in", what)
    code, out, err = run_cli([command, path], capsys)
    assert code == 2, (out, err)
    assert fragment.format(path=path) in err, err
    assert "Traceback" not in err + out
    assert len(err.strip().splitlines()) == 1, err
    assert list(work.iterdir()) == []  # nothing written


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--backend", "dask"], "--backend: unknown backend 'dask'; backends: process, ray"),
        (["--workers", "0"], "--workers: the worker count must be a whole number ≥ 1, got 0"),
        (["--address", "x:1"], "--address: a cluster address is only used by the ray backend"),
    ],
)
def test_the_cli_names_the_flag_of_a_bad_argument(tmp_path: Path, capsys, flags, message):
    code, _, err = run_cli(["sweep", str(SMOKE), "--out", str(tmp_path / "o"), *flags], capsys)
    assert code == 2
    assert f"omni-mj: error: {message}" in err
    assert not (tmp_path / "o").exists()
