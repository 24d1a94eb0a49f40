"""How many cases each fuzz test generates, and the hypothesis settings they share.

``make test`` runs :data:`TOTAL` = 500 cases through the CLI (``OMNI_MJ_FUZZ_EXAMPLES`` raises
it: ``make fuzz`` runs 5000), split between the tests by :data:`SHARES`, and as many again in
each of the engine's fuzz tests; the seed is fixed (``derandomize``), so
every run of ``make test`` tries the same cases. No example database is written.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

TOTAL = int(os.environ.get("OMNI_MJ_FUZZ_EXAMPLES", "500"))
SHARES = {
    "experiment": 0.40,
    "raw": 0.24,
    "sweep": 0.16,
    "argv": 0.20,
    "controller": 1.0,
    "action": 1.0,
}
"""Fraction of :data:`TOTAL` per test: the CLI's (mutated experiment documents, raw bytes of
experiment files, mutated sweep documents, command lines) share it; the engine's (what plugin
controllers return, raise and write; the actions of the Gym and dm_env environments) run
:data:`TOTAL` cases each."""
RUN_STEPS = 4000
"""A case's ``run`` or ``sweep`` is executed only if it simulates at most this many physics
steps (summed over controllers and cells); a longer one (a mutated duration) is checked only."""


def fuzz_settings(share: str) -> settings:
    """Deterministic settings for one fuzz test with its share of the cases."""
    return settings(
        max_examples=max(1, round(TOTAL * SHARES[share])),
        derandomize=True,
        deadline=None,
        database=None,
        print_blob=False,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
