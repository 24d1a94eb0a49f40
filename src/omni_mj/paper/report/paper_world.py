"""REPORT.md's section on the paper's own world (the claim map's rung 0: the analytic plant, no
voltage limit, 0.2 ms) beside the MuJoCo contact plant."""

from __future__ import annotations

from typing import Any

from omni_mj.paper.prose import (
    after_settling,
    fmt,
    fmt_pm,
    last_half,
    num,
)
from omni_mj.paper.report.scenario import Scenario

__all__ = ["paper_world_section"]


def paper_world_section(numbers: dict[str, Any]) -> list[str]:
    """Rung 0 (the paper's own world) beside the MuJoCo plant: SPAC's and TSMC's numbers, and
    the paper's figures in both worlds side by side."""
    world, mj = numbers["paper_world"], numbers["scenarios"]
    floors = numbers.get("noise_floor", {})
    world_fl, mj_fl = floors.get("paper_world", {}), floors.get("scenarios", {})
    A = world["A"]
    typed = Scenario.from_json(A)
    period = 1000 * num(A["_setup"]["timing"]["control_period"])
    mj_setup = mj["A"]["_setup"]
    out = [
        "The paper's Figs. 2–7 regenerated in its own simulation world, the claim map's ladder",
        f"rung 0 (MAP.md): the {A['_setup']['plant']['ode_model']} model integrated by RK4 as "
        "the plant",
        f'(`[plant] backend = "ode"`), no voltage limit, a {period:g} ms control period, no noise;',
        "SPAC and TSMC with the paper's gains from the scenario's start pose; beside the MuJoCo",
        "plant of the scenarios above (rollers and contact, "
        f"{1000 * num(mj_setup['timing']['control_period']):g} ms, "
        f"{fmt(mj_setup['plant']['supply_voltage'], 'V')}).",
        "",
        f"| scenario | controller | RMSE {after_settling(typed).replace('for ', '')}: rung 0 / MuJoCo [m] "
        f"| RMSE {last_half(typed).replace('for ', '')}: rung 0 / MuJoCo [m] "
        "| settle time: rung 0 / MuJoCo [s] | chattering T x + y: rung 0 / MuJoCo [N/s] |",
        "|---|---|---|---|---|---|",
    ]
    for key in ("A", "B"):
        for label in ("spac", "tsmc"):
            w, m = world[key][label], mj[key][label]
            wf = world_fl.get(key, {}).get(label, {})
            mf = mj_fl.get(key, {}).get(label, {})

            def both(k: str, unit: str = "", w=w, m=m, wf=wf, mf=mf) -> str:
                return (
                    f"{fmt_pm(w[k], wf.get(k, 0.0), unit)} / {fmt_pm(m[k], mf.get(k, 0.0), unit)}"
                )

            pair = [both(k) for k in ("position_rmse_after_settle", "position_rmse_last_half")]
            conv = both("convergence_time", "s")
            t_xy = [sum(num(v) for v in d["chattering_T_per_s"][:2]) for d in (w, m)]
            out.append(
                f"| {key} | {label} | {pair[0]} | {pair[1]} | {conv} | "
                f"{fmt(t_xy[0])} / {fmt(t_xy[1])} |"
            )
    out += ["", "| | rung 0: the paper's world | MuJoCo: the contact plant |", "|---|---|---|"]
    for key in ("A", "B"):
        for name, title in (("paths", "paths"), ("generalized_forces", "generalized forces")):
            out.append(
                f"| {key}: {title} | ![{key} {title}, rung 0](figures_{key}_rung0/{name}.png) "
                f"| ![{key} {title}, MuJoCo](figures_{key}/{name}.png) |"
            )
    return out
