"""Two measures the report shows beside the verdicts' own: settling per band, chattering amplitude.

- :func:`settle_band_table`: per controller, the time after which ‖e_xy‖ stays within each band
  of ``convergence_bands`` (2, 3, 5, 7, 10 cm; the metric ``convergence_time_bands``), "never"
  where it does not within the run, and the whole-run IAE; :func:`band_sentence` says who stays
  within each band first, SPAC or TSMC (the speed half of §IV.A, whose rule uses one band).
- :func:`chattering_table`: the total variation per second of the commanded T and of the
  voltages (the §IV.A smoothness rule's measure) beside their amplitude: the RMS of the
  *applied* T and voltages high-passed at ``chattering_cutoff_hz``
  (:mod:`omni_mj.experiment.signals`); :func:`measure_sentence` judges the smoothness rule on
  the amplitude too and says whether the verdict depends on the measure.

Every function returns ``[]`` or ``""`` for numbers written before these metrics existed.
"""

from __future__ import annotations

import math
from typing import Any

from omni_mj.experiment.signals import CONVERGENCE_BAND
from omni_mj.paper.prose import fmt_pm, num, times
from omni_mj.paper.report.claims import smoother

__all__ = ["band_sentence", "chattering_table", "measure_sentence", "settle_band_table"]


def _controllers(scenario: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    return [(k, m) for k, m in scenario.items() if not k.startswith("_")]


def _bands(scenario: dict[str, Any]) -> list[float]:
    """The bands [m] of ``convergence_time_bands`` (from the first controller that has them)."""
    for _, m in _controllers(scenario):
        bands = m.get("convergence_bands")
        if bands and m.get("convergence_time_bands") is not None:
            return [num(b) for b in bands]
    return []


def _cm(band: float) -> str:
    return f"{100 * band:g} cm"


def _list_pm(values: object, floors: object, n: int, unit: str = "", digits: int = 3) -> list[str]:
    """Each of ``n`` values with its noise floor (a floor list shorter or absent reads 0); "—"
    for each where the metric is missing (a None inside the list is a NaN: "never" for a
    time)."""
    if not isinstance(values, (list, tuple)):
        return ["—"] * n
    values = list(values)
    floors = list(floors) if isinstance(floors, (list, tuple)) else [0.0] * n
    floors += [0.0] * (n - len(floors))
    return [fmt_pm(values[i] if i < len(values) else None, floors[i], unit, digits)
            for i in range(n)]  # fmt: skip


def settle_band_table(scenario: dict[str, Any], floors: dict[str, Any]) -> list[str]:
    """The settle-band table of one scenario (medians ± noise floors; ``[]`` without bands)."""
    bands = _bands(scenario)
    if not bands:
        return []
    marks = [_cm(b) + (" (the settle time's)" if b == CONVERGENCE_BAND else "") for b in bands]
    lines = [
        "| controller | " + " | ".join(f"within {m} from [s]" for m in marks)
        + " | IAE, whole run [m·s] |",
        "|" + "---|" * (len(bands) + 2),
    ]  # fmt: skip
    for label, m in _controllers(scenario):
        fl = floors.get(label, {})
        cells = _list_pm(m.get("convergence_time_bands"), fl.get("convergence_time_bands"),
                         len(bands), "s")  # fmt: skip
        iae = fmt_pm(m.get("iae"), fl.get("iae", 0.0))
        cells = [c.replace(" s (", " (").removesuffix(" s") for c in cells]  # [s] in the head
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {iae} |")
    return lines


def _first(spac_t: float, tsmc_t: float) -> str:
    """Who stays within a band first (NaN: never; equal times: both)."""
    s = math.inf if math.isnan(spac_t) else spac_t
    t = math.inf if math.isnan(tsmc_t) else tsmc_t
    if s == t:
        return "neither settles" if math.isinf(s) else "both at once"
    return "SPAC" if s < t else "TSMC"


def band_sentence(scenario: dict[str, Any], claim: bool = True) -> str:
    """``"Who stays within each band first, SPAC or TSMC (…): 2 cm TSMC, …; so the speed half
    of §IV.A depends on the band."`` ("" without bands or without SPAC and TSMC).

    Args:
        scenario: One scenario's numbers.
        claim: The scenario is the one §IV.A's speed claim is judged on (A): say what the bands
            do to it; else only who settles first.
    """
    bands = _bands(scenario)
    if not bands or any(not isinstance(scenario.get(k, {}).get("convergence_time_bands"), list)
                        for k in ("spac", "tsmc")):  # fmt: skip
        return ""
    times_ = [
        [num(v) for v in scenario[label]["convergence_time_bands"]] for label in ("spac", "tsmc")
    ]
    first = [_first(a, b) for a, b in zip(*times_, strict=True)]
    listed = ", ".join(f"{_cm(b)} {who}" for b, who in zip(bands, first, strict=True))
    if not claim:
        return f"Who stays within each band first, SPAC or TSMC: {listed}."
    same = len(set(first)) == 1
    return (
        f"Who stays within each band first, SPAC or TSMC (the speed half of §IV.A; its rule "
        f"uses {_cm(CONVERGENCE_BAND)}): {listed}; so "
        + ("the speed half does not depend on the band." if same
           else "the speed half depends on the band.")
    )  # fmt: skip


def chattering_table(scenario: dict[str, Any], floors: dict[str, Any]) -> list[str]:
    """Total variation beside the high-passed amplitude, per controller (``[]`` without it)."""
    rows = _controllers(scenario)
    cutoff = next((num(m.get("chattering_cutoff_hz")) for _, m in rows
                   if m.get("chattering_cutoff_hz") is not None), math.nan)  # fmt: skip
    if math.isnan(cutoff):
        return []
    lines = [
        "| controller | total variation of the commanded T x / y / θ "
        "[N/s, N/s, N·m/s] | amplitude of the applied T x / y / θ "
        "[N, N, N·m] | total variation of the voltages [V/s] | amplitude of the voltages [V] |",
        "|---|---|---|---|---|",
    ]
    for label, m in rows:
        fl = floors.get(label, {})
        tv_t = " / ".join(_list_pm(m.get("chattering_T_per_s"), fl.get("chattering_T_per_s"), 3))
        hp_t = " / ".join(_list_pm(m.get("chattering_T_hp_rms"), fl.get("chattering_T_hp_rms"), 3))
        tv_v = fmt_pm(m.get("chattering_v_per_s"), fl.get("chattering_v_per_s", 0.0))
        hp_v = fmt_pm(m.get("chattering_v_hp_rms"), fl.get("chattering_v_hp_rms", 0.0))
        lines.append(f"| {label} | {tv_t} | {hp_t} | {tv_v} | {hp_v} |")
    lines += [
        "",
        "Total variation: Σ|Δx| per second of the commanded signal (it grows with the sample "
        "rate at a fixed amplitude, so tiny fast flips weigh as much as large ones). Amplitude: "
        f"the RMS of the applied signal (T = B(θ) τ from the motors' recorded torques; the "
        f"clipped voltages) after a 2nd-order Butterworth high-pass at {cutoff:g} Hz "
        "(the reference's 0.08 Hz is kept with a factor 2.6·10⁻⁴), i.e. the size of what the "
        "input does beyond following the reference.",
    ]
    return lines


def _xy(m: dict[str, Any], key: str) -> tuple[float, float]:
    v = m.get(key) or [None, None]
    return num(v[0]), num(v[1])


def measure_sentence(numbers: dict[str, Any]) -> str:
    """Which verdicts depend on the chattering measure: the smoothness rule of §IV.A judged on
    the amplitude as on the total variation, in scenario A and in the paper's own world when
    the numbers hold it ("" without the amplitudes)."""
    worlds = [("scenario A", numbers["scenarios"]["A"])]
    if "paper_world" in numbers:
        worlds.append(("the paper's own world (rung 0)", numbers["paper_world"]["A"]))
    said = []
    depends = False
    for name, A in worlds:
        if "spac" not in A or "tsmc" not in A:
            continue
        tv = smoother(_xy(A["spac"], "chattering_T_per_s"), _xy(A["tsmc"], "chattering_T_per_s"))
        (sx, sy) = _xy(A["spac"], "chattering_T_hp_rms")
        (tx, ty) = _xy(A["tsmc"], "chattering_T_hp_rms")
        hp = smoother((sx, sy), (tx, ty))
        if hp == "not measured":
            continue
        depends |= hp != tv
        said.append(
            f"in {name} it is {tv} on the total variation and {hp} on the amplitude (SPAC's "
            f"applied T is {times(sx, tx, 'larger', 'smaller')} in x and "
            f"{times(sy, ty, 'larger', 'smaller')} in y than TSMC's)"
        )
    if not said:
        return ""
    return (
        "Only the §IV.A smoothness verdict rests on a chattering measure (the other verdicts use "
        "none): "
        + "; ".join(said)
        + ". So that verdict "
        + ("depends on the measure." if depends else "does not depend on the measure.")
    )
