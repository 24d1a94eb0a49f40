"""The paper's claims, checked against the testbed, by concept:

- :mod:`omni_mj.paper.stats.intervals`: statistics of paired seeds (intervals, exact tests, censored
  settling, multiplicity);
- :mod:`omni_mj.paper.validation.models`: the nominal models measured against MuJoCo;
- :mod:`omni_mj.paper.cost`: the control laws timed apart from the simulation;
- :mod:`omni_mj.paper.report.render`: REPORT.md, the claims judged on single runs with noise floors
  (``omni-mj reproduce``);
- :mod:`omni_mj.paper.map`: MAP.md, the claims judged across conditions on paired seeds
  (``omni-mj reproduce --map``).

Shared by the report and the map: :mod:`~omni_mj.paper.noise` (noise floors),
:mod:`~omni_mj.paper.committed` (where the committed numbers live, and how a check of them
reports), :mod:`~omni_mj.paper.prose` and :mod:`~omni_mj.paper.blocks`. The map does not import
the report (an import-linter contract); the report reads the map's committed numbers.
"""
