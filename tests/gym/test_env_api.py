"""The Gymnasium API of ``omni_mj/Tracking-v0``: registration, gymnasium's own env checker,
spaces, a random rollout, rendering, and the errors of bad arguments."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import omni_mj
from omni_mj import resources
from omni_mj.errors import ConfigError
from omni_mj.experiment import config
from omni_mj.gym import ENV_ID, OBSERVATION_FIELDS, TrackingEnv, load_experiment

MADE_ID = f"omni_mj.gym:{ENV_ID}"
EXPECTED_WARNINGS = {  # recommendations of check_env that the env declines, on purpose
    "For Box action spaces, we recommend using a symmetric and normalized space",  # volts
    "A Box observation space minimum value is -infinity",  # unbounded measurements
    "A Box observation space maximum value is infinity",
}


def _checker_warnings(env: gymnasium.Env) -> set[str]:
    """Run check_env; return the warnings it raised, each cut to its known prefix."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    out = set()
    for w in caught:
        text = str(w.message)
        out.add(next((p for p in EXPECTED_WARNINGS if p in text), text))
    return out


def test_check_env_passes_on_the_registered_env(paper_a):
    """check_env on the made env's unwrapped env (as gymnasium recommends); its spec lets the
    checker also make and render an ``rgb_array`` env."""
    env = gymnasium.make(MADE_ID, experiment=paper_a)
    assert env.spec is not None and env.spec.id == ENV_ID
    assert _checker_warnings(env.unwrapped) == EXPECTED_WARNINGS
    env.close()


def test_check_env_passes_on_the_wrapped_env_too(paper_a):
    env = gymnasium.make(MADE_ID, experiment=paper_a)
    wrapped = "is different from the unwrapped version"
    assert {w if wrapped not in w else wrapped for w in _checker_warnings(env)} == {
        *EXPECTED_WARNINGS,
        wrapped,
    }


def test_spaces_are_the_nominal_battery_and_nineteen_measured_and_reference_values(paper_a):
    env = TrackingEnv(paper_a)
    np.testing.assert_array_equal(env.action_space.high, 24.0)
    np.testing.assert_array_equal(env.action_space.low, -24.0)
    assert env.action_space.dtype == env.observation_space.dtype == np.float64
    assert env.observation_space.shape == (19,)
    covered = sorted(i for s in OBSERVATION_FIELDS.values() for i in range(19)[s])
    assert covered == list(range(19))  # the fields tile the vector
    obs, info = env.reset(seed=0)
    cfg = env.config
    np.testing.assert_array_equal(obs[OBSERVATION_FIELDS["q"]], cfg.initial.q)  # no noise here
    np.testing.assert_array_equal(obs[OBSERVATION_FIELDS["q_ref"]], env.prepared.samples.q[0])
    assert info == {
        "t": 0.0,
        "voltage": info["voltage"],
        "supply": info["supply"],
        "q": info["q"],
        "reason": "",
    }
    np.testing.assert_array_equal(info["supply"], 24.0)
    assert env.n_steps == round(cfg.timing.duration / cfg.timing.control_period) == 20000


def test_a_random_50_step_rollout_stays_finite():
    env = gymnasium.make(MADE_ID)  # the default experiment: paper_a_exact
    env.action_space.seed(3)
    obs, _ = env.reset(seed=3)
    for _ in range(50):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs in env.observation_space and np.all(np.isfinite(obs))
        assert np.isfinite(reward) and reward <= 0.0
        assert not terminated and not truncated
        assert np.all(np.abs(info["voltage"]) <= info["supply"])
    assert info["t"] == pytest.approx(0.05, abs=1e-12)  # 50 periods of 1 ms


def test_rgb_array_render_shows_the_scene(paper_a):
    env = gymnasium.make(
        MADE_ID, experiment=paper_a, render_mode="rgb_array", width=160, height=120
    )
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 10.0  # not a blank image: floor, sky and robot
    env.close()
    env.close()


def test_render_without_opengl_names_mujoco_gl_and_the_values_that_work():
    """MUJOCO_GL=disable (a common cluster setting): one clear error, and close() still works."""
    code = (
        "from omni_mj.gym import TrackingEnv\n"
        "env = TrackingEnv('paper_a_exact', render_mode='rgb_array', width=64, height=48)\n"
        "env.reset(seed=0)\n"
        "try:\n"
        "    env.render()\n"
        "except RuntimeError as exc:\n"
        "    print(exc)\n"
        "env.close()\n"
        "env.close()\n"
        "print(env.step(env.action_space.sample())[0].shape)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={**os.environ, "MUJOCO_GL": "disable"},
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    message, shape = out.stdout.strip().splitlines()
    assert message.startswith("cannot render offscreen: MUJOCO_GL=disable, and mujoco could not")
    assert message.endswith(
        "set MUJOCO_GL to one of egl (a GPU driver, headless), osmesa (software rendering, "
        "headless), glfw (a display) before mujoco is first imported"
    )
    assert shape == "(19,)"


def test_close_is_idempotent_before_and_after_an_episode(paper_a):
    env = TrackingEnv(paper_a, render_mode="rgb_array")
    env.close()
    env.close()
    env.reset(seed=0)
    env.render()
    env.close()
    env.close()
    assert env.render().shape == (480, 640, 3)  # a new renderer after close
    env.close()


def test_no_render_mode_renders_nothing(paper_a):
    env = TrackingEnv(paper_a)
    env.reset(seed=0)
    assert env.render() is None


def test_experiment_by_name_path_or_config_and_a_helpful_error():
    path = resources.experiments_dir() / "paper_b_uncertain.toml"
    assert load_experiment("paper_b_uncertain").name == "paper_b_uncertain"
    assert load_experiment(path).name == load_experiment(str(path)).name == "paper_b_uncertain"
    cfg = config.load(path)
    assert load_experiment(cfg) is cfg
    with pytest.raises(ConfigError, match=r"'nope' is neither .* bundled: \['paper_a_exact'"):
        load_experiment("nope")
    with pytest.raises(ConfigError, match="experiment must be a bundled experiment's name"):
        load_experiment(3)  # type: ignore[arg-type]


def test_bad_arguments_are_refused_with_the_field_named(paper_a):
    with pytest.raises(ConfigError, match="heading_weight must be finite and ≥ 0, got -1"):
        TrackingEnv(paper_a, heading_weight=-1.0)
    with pytest.raises(ConfigError, match="render_mode must be None or 'rgb_array', got 'human'"):
        TrackingEnv(paper_a, render_mode="human")
    env = TrackingEnv(paper_a)
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(4))
    env.reset(seed=0)
    bounds = r"of shape \(4,\) within ±24 V \(beyond it the plant clips to the battery\)"
    for action, got in (
        (np.zeros(3), r"got shape \(3,\)"),
        (np.zeros((1, 4)), r"got shape \(1, 4\)"),
        ([np.nan, 0, 0, 0], r"got \[nan  0\.  0\.  0\.\]"),
        (np.zeros(4, dtype=complex), "got ndarray of dtype complex128"),
        ("1234", "got str of dtype <U4"),
        (None, "got NoneType of dtype object"),
        ([1.0, 2.0, [3.0], 4.0], "got list"),
    ):
        with pytest.raises(
            ValueError, match=rf"^action must be 4 finite voltages \[V\] {bounds}, {got}$"
        ):
            env.step(action)
    env.step(np.array([1e6, -1e6, 0, 0]))  # legal: the plant clips it to the battery


@pytest.mark.slow
def test_make_works_from_a_clean_interpreter():
    """gymnasium imports omni_mj.gym itself (the "module:id" form): nothing imported first."""
    code = (
        "import sys, gymnasium\n"
        "assert 'omni_mj' not in sys.modules\n"
        f"env = gymnasium.make('{MADE_ID}')\n"
        "obs, info = env.reset(seed=0)\n"
        "obs, r, term, trunc, info = env.step(env.action_space.sample())\n"
        "print(type(env.unwrapped).__name__, obs.shape, term, trunc)\n"
    )
    src = str(Path(omni_mj.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": src}
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        cwd=os.path.dirname(src),
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "TrackingEnv (19,) False False"


@pytest.mark.slow
def test_nothing_else_in_omni_mj_imports_gymnasium():
    """gymnasium is an optional extra: importing the rest of the package must not need it."""
    code = (
        "import sys\n"
        "import omni_mj.cli, omni_mj.paper.report.reproduce, omni_mj.sweep.run\n"
        "import omni_mj.viz.artifacts\n"
        "import omni_mj.experiment.environment\n"
        "print(sorted(m for m in sys.modules if m.startswith(('gymnasium', 'omni_mj.gym'))))\n"
    )
    src = str(Path(omni_mj.__file__).resolve().parents[1])
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": src},
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
