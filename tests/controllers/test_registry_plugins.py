"""How the registry finds controllers outside omni_mj, and what it says when it cannot use one.

Entry points are made here as an installed distribution's metadata would be (a ``.dist-info``
folder with ``entry_points.txt`` on ``sys.path``), so that no package needs installing;
``tests/cli/test_plugins.py`` installs the real example plugin. After each test the registry
forgets what it read (``refresh_plugins``), so the others see only the built-in controllers.
"""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from omni_mj.controllers import (
    CTC,
    ENTRY_POINT_GROUP,
    available,
    controller_class,
    default_label,
    make_controller,
    refresh_plugins,
)
from omni_mj.errors import ConfigError
from omni_mj.experiment import config
from omni_mj.robot.dynamics import make_nominal
from omni_mj.robot.params import Params

NOMINAL = make_nominal("derived", Params.table1())

CONTROLLER_MODULE = """
    from dataclasses import dataclass
    from omni_mj.controllers import CTC, Controller

    @dataclass(frozen=True)
    class HalfGains:
        scale: float = 0.5

    class Half(CTC):
        gains_type = HalfGains

        def __init__(self, nominal, dt, gains=None):
            super().__init__(nominal, dt)
            self.half = gains or HalfGains()

    class NoGains(Controller):
        def reset(self):
            pass

        def compute(self, t, meas, ref):
            raise NotImplementedError

    not_a_class = 3
"""


@pytest.fixture()
def site(tmp_path: Path, monkeypatch) -> Path:
    """A folder on sys.path for made-up modules and distributions; the registry re-reads."""
    monkeypatch.syspath_prepend(str(tmp_path))
    (tmp_path / "plugmod.py").write_text(textwrap.dedent(CONTROLLER_MODULE), encoding="utf-8")
    refresh_plugins()
    yield tmp_path
    refresh_plugins()


def distribution(site: Path, name: str, entry_points: dict[str, str]) -> None:
    """An installed distribution ``name`` 1.0 declaring ``entry_points`` in our group."""
    info = site / f"{name.replace('-', '_')}-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    lines = "".join(f"{k} = {v}\n" for k, v in entry_points.items())
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\n{lines}")
    refresh_plugins()


def test_an_entry_point_is_a_controller_name_loaded_on_first_use(site: Path) -> None:
    distribution(site, "half-plugin", {"half": "plugmod:Half"})
    assert "half" in available() and "spac" in available()
    cls = controller_class("half")
    assert cls.__name__ == "Half" and controller_class("half") is cls  # imported once
    ctl = make_controller("half", NOMINAL, 0.001, {"scale": 0.25})
    assert ctl.half.scale == 0.25


def test_a_module_path_names_a_class_and_its_label_is_the_class_name(site: Path) -> None:
    assert controller_class("plugmod:Half").__name__ == "Half"
    assert controller_class("omni_mj.controllers.ctc:CTC") is CTC
    assert default_label("omni_mj.controllers.ctc:CTC") == "CTC"
    assert default_label("sta") == "sta"
    doc = {
        "controllers": [{"type": "omni_mj.controllers.tsmc:TSMC"}, {"type": "ctc"}],
        "timing": {"duration": 1.0},
        "metrics": {"settle_time": 0.5},
    }
    cfg = config.parse(doc)
    assert [(c.type, c.label) for c in cfg.controllers] == [
        ("omni_mj.controllers.tsmc:TSMC", "TSMC"),
        ("ctc", "ctc"),
    ]


BROKEN_CASES = [
    ("no_such_module:X", "controller 'no_such_module:X': no module named 'no_such_module' "
     "(is its package installed?)"),
    ("plugmod:Missing", "controller 'plugmod:Missing': module plugmod has no 'Missing'"),
    ("plugmod:not_a_class", "controller 'plugmod:not_a_class' must be a Controller subclass, "
     "got 3"),
    ("plugmod:NoGains", "controller 'plugmod:NoGains': NoGains.gains_type must be a dataclass of "
     "its gains (it declares none), got <class 'object'>"),
    ("plug mod:X", "controller 'plug mod:X' must be a registered name or "
     "'package.module:Class'"),
]  # fmt: skip


@pytest.mark.parametrize(("name", "message"), BROKEN_CASES)
def test_a_module_path_that_cannot_be_used_is_one_line(site: Path, name: str, message: str):
    with pytest.raises(ConfigError, match="^" + re.escape(message) + "$"):
        controller_class(name)
    doc = {"controllers": [{"type": name}], "timing": {"duration": 1.0}}
    with pytest.raises(ConfigError, match="^" + re.escape(f"controllers[0].type: {message}")):
        config.parse({**doc, "metrics": {"settle_time": 0.5}})


def test_an_entry_point_that_fails_to_import_names_its_distribution(site: Path) -> None:
    (site / "brokenmod.py").write_text("raise ImportError('needs libfoo')\n", encoding="utf-8")
    distribution(
        site, "broken-plugin", {"broken": "brokenmod:Thing", "notctl": "plugmod:HalfGains"}
    )
    with pytest.raises(ConfigError) as info:
        controller_class("broken")
    assert str(info.value) == (
        "controller 'broken' (entry point 'brokenmod:Thing' of distribution broken-plugin 1.0) "
        "failed to import: ImportError: needs libfoo"
    )
    with pytest.raises(ConfigError, match=r"of distribution broken-plugin 1.0\) must be a Contr"):
        controller_class("notctl")
    assert controller_class("spac").__name__ == "SPAC"  # a broken plugin breaks only itself


def test_one_name_from_two_distributions_is_refused(site: Path) -> None:
    distribution(site, "first-plugin", {"twice": "plugmod:Half"})
    distribution(site, "second-plugin", {"twice": "plugmod:Half"})
    with pytest.raises(ConfigError, match=r"^controller 'twice' is declared by several installed"):
        controller_class("twice")


def test_a_registered_name_comes_before_an_entry_point_of_that_name(site: Path) -> None:
    distribution(site, "shadow-plugin", {"ctc": "plugmod:Half"})
    assert controller_class("ctc") is CTC
    assert available().count("ctc") == 1
