"""omni_mj_sta: an example controller plugin for omni_mj.

A super-twisting (second-order sliding-mode) tracking controller, registered under the name
``sta`` in the entry-point group ``omni_mj.controllers`` (see this package's ``pyproject.toml``).
"""

from __future__ import annotations

from omni_mj_sta.design import perturbation_rate
from omni_mj_sta.super_twisting import DEFAULT_L, STAGains, SuperTwisting

__all__ = ["DEFAULT_L", "STAGains", "SuperTwisting", "perturbation_rate"]
