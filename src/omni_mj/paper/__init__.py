"""The paper's claims, checked: model validation, controller cost, verdicts and the report.

:mod:`~omni_mj.paper.validation` measures the nominal models against MuJoCo;
:mod:`~omni_mj.paper.cost` times the control laws apart from the simulation;
:mod:`~omni_mj.paper.claims` turns numbers into verdicts with generated reasons (prose helpers
in :mod:`~omni_mj.paper.prose`); :mod:`~omni_mj.paper.report` renders ``REPORT.md``;
:mod:`~omni_mj.paper.reproduce` runs it all (``omni-mj reproduce``) with the settings of
:mod:`~omni_mj.paper.settings`.
"""

from omni_mj.paper import claims, report, reproduce, validation

__all__ = ["claims", "report", "reproduce", "validation"]
