"""REPORT.md's settle-band and chattering tables (omni_mj.paper.report.bands), on small numbers."""

from __future__ import annotations

from omni_mj.paper.report.bands import (
    band_sentence,
    chattering_table,
    measure_sentence,
    settle_band_table,
)

BANDS = [0.02, 0.03, 0.05, 0.07, 0.1]


def _m(bands, tv=(5.0, 6.0, 7.0), hp=(1.0, 2.0, 0.5), **kw):
    m = {
        "convergence_bands": BANDS,
        "convergence_time_bands": list(bands),
        "iae": 0.25,
        "chattering_T_per_s": list(tv),
        "chattering_v_per_s": 40.0,
        "chattering_T_hp_rms": list(hp),
        "chattering_v_hp_rms": 0.125,
        "chattering_cutoff_hz": 5.0,
    }
    m.update(kw)
    return m


def _scenario(spac, tsmc):
    return {"spac": spac, "tsmc": tsmc, "_setup": {"settle_time": 5.0}}


def test_settle_band_table_shows_each_band_never_and_noise_floors():
    A = _scenario(
        _m([None, None, 19.8, 4.5, 1.2]),  # SPAC: never within 2 or 3 cm (None: NaN in JSON)
        _m([7.5, 7.0, 6.57, 6.0, 5.0], iae=1.5),
    )
    floors = {"spac": {"convergence_time_bands": [0.0, 0.0, None, 0.2, 0.0], "iae": 0.01}}
    lines = settle_band_table(A, floors)
    assert lines[0] == (
        "| controller | within 2 cm from [s] | within 3 cm from [s] "
        "| within 5 cm (the settle time's) from [s] | within 7 cm from [s] | within 10 cm from [s] "
        "| IAE, whole run [m·s] |"
    )
    assert lines[1] == "|---|---|---|---|---|---|---|"
    # "never" as such; a time some perturbed runs never reach says so; floors where they show
    assert lines[2] == (
        "| spac | never | never | 19.8 (never in some runs) | 4.5 ± 0.2 | 1.2 | 0.25 ± 0.01 |"
    )
    assert lines[3] == "| tsmc | 7.5 | 7 | 6.57 | 6 | 5 | 1.5 |"
    assert all(line.count("|") == lines[0].count("|") for line in lines)
    sentence = band_sentence(A)
    assert "its rule uses 5 cm): 2 cm TSMC, 3 cm TSMC, 5 cm TSMC, 7 cm SPAC, 10 cm SPAC" in sentence
    assert sentence.endswith("so the speed half depends on the band.")


def test_band_sentence_neither_both_and_a_verdict_that_holds_in_every_band():
    A = _scenario(_m([None, 3.0, 2.0, 1.0, 0.5]), _m([None, 3.0, 4.0, 4.0, 4.0]))
    sentence = band_sentence(A)
    assert "2 cm neither settles, 3 cm both at once, 5 cm SPAC, 7 cm SPAC" in sentence
    B = _scenario(_m([2.0, 2.0, 2.0, 1.0, 0.5]), _m([None] * 5))
    assert band_sentence(B).endswith("so the speed half does not depend on the band.")
    # a scenario no claim on speed is judged in: only who settles first
    assert band_sentence(B, claim=False) == (
        "Who stays within each band first, SPAC or TSMC: 2 cm SPAC, 3 cm SPAC, 5 cm SPAC, "
        "7 cm SPAC, 10 cm SPAC."
    )


def test_a_controller_without_the_metric_reads_not_measured_not_never():
    A = _scenario(_m([None, 1.0, 1.0, 1.0, 1.0]), {"convergence_time": 2.0})
    lines = settle_band_table(A, {})
    assert lines[2].startswith("| spac | never | 1 |")
    assert lines[3] == "| tsmc | — | — | — | — | — | — |"
    assert band_sentence(A) == ""


def test_tables_are_left_out_for_numbers_without_the_metrics():
    old = {"spac": {"convergence_time": 1.0}, "tsmc": {}, "_setup": {"settle_time": 5.0}}
    assert settle_band_table(old, {}) == [] and band_sentence(old) == ""
    assert chattering_table(old, {}) == []
    assert measure_sentence({"scenarios": {"A": old}}) == ""


def test_chattering_table_sets_the_amplitude_beside_the_total_variation():
    A = _scenario(
        _m([1.0] * 5, tv=(1.0, 2.0, 3.0), hp=(20.0, 30.0, 4.0)),
        _m([1.0] * 5, tv=(10.0, 20.0, 30.0), hp=(2.0, 3.0, 0.4)),
    )
    floors = {"spac": {"chattering_T_hp_rms": [2.0, 0.0, 0.0], "chattering_v_hp_rms": 0.01}}
    lines = chattering_table(A, floors)
    assert lines[0].startswith("| controller | total variation of the commanded T x / y / θ ")
    assert "| amplitude of the applied T x / y / θ [N, N, N·m] |" in lines[0]
    # a value with a floor is rounded to the floor's decimal place (0.125 → 0.12)
    assert lines[2] == "| spac | 1 / 2 / 3 | 20 ± 2 / 30 / 4 | 40 | 0.12 ± 0.01 |"
    assert lines[3] == "| tsmc | 10 / 20 / 30 | 2 / 3 / 0.4 | 40 | 0.125 |"
    assert "high-pass at 5 Hz" in lines[-1]
    # smaller on the total variation, larger in amplitude: the verdict depends on the measure
    sentence = measure_sentence({"scenarios": {"A": A}})
    assert (
        "in scenario A it is confirmed on the total variation and refuted on the amplitude "
        "(SPAC's applied T is 10× larger in x and 10× larger in y than TSMC's)" in sentence
    )
    assert sentence.endswith("So that verdict depends on the measure.")


def test_measure_sentence_covers_the_papers_world_when_the_numbers_hold_it():
    mujoco = _scenario(_m([1.0] * 5, tv=(50.0, 60.0, 1.0), hp=(20.0, 30.0, 1.0)),
                       _m([1.0] * 5, tv=(5.0, 6.0, 1.0), hp=(2.0, 3.0, 1.0)))  # fmt: skip
    world = _scenario(_m([1.0] * 5, tv=(1.0, 2.0, 1.0), hp=(4.0, 1.0, 1.0)),
                      _m([1.0] * 5, tv=(120.0, 240.0, 1.0), hp=(2.0, 2.0, 1.0)))  # fmt: skip
    sentence = measure_sentence({"scenarios": {"A": mujoco}, "paper_world": {"A": world}})
    assert "in scenario A it is refuted on the total variation and refuted on the amplitude" in (
        sentence
    )
    assert (
        "in the paper's own world (rung 0) it is confirmed on the total variation and partly on "
        "the amplitude (SPAC's applied T is 2× larger in x and 2× smaller in y" in sentence
    )
    assert sentence.endswith("So that verdict depends on the measure.")
