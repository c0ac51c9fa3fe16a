"""Verdict maps and elasticities: every claim judged over the paper's unknowns, cell by cell.

``verdict_map``
    The damped halfcar (the study's reference physics) on a grid of the unknowns the paper does not
    state: the wavelength s over a span around the fitted one (each s with its own best spring k,
    refitted to the printed tables for each section length) times rows of 2, 3, 4, 5 waves, the
    damping ratios, the pitch-inertia factors and the other reading of the geometry ("front wheel
    1/3 from the CG"). Every cell is a case of the claims table: its outcome per claim, and whether
    it is plausible (the printed tables' RMS on that road and geometry within
    ``settings.plausible_rms_factor`` of the fit's).
``elasticities``
    busopt's exact local derivatives (:class:`busopt.sensitivity.LocalModel`, CVODES forward
    sensitivities) of each claim's key number in the reference case with respect to s, the damping
    ratio and the pitch inertia, and the first-order relative change of each that would move the key
    number to its verdict's threshold: a verdict is first-order robust to a parameter when that
    change lies outside the parameter's plausible span. One elasticity is checked against a central
    difference of two re-simulated crossings in the same run.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

from busopt.bus import Bus
from busopt.sensitivity import LocalModel, Output, elasticities, resolve_parameters

from .closed_form import paper_omega
from .compute import bus_of, dampers_of, spec_by_key
from .fit import FitSpec, verify
from .models import RoadParameters, damped
from .outcomes import case_outcomes, case_speeds, crossing
from .settings import StudySettings
from .values import paper_values, table_entries

__all__ = ["elasticity_section", "map_cases", "map_section", "plausible_span"]


def _reachable_entries(fits: dict) -> tuple:
    head = spec_by_key(fits, fits["headline"])
    reach = set(head["fit_reachable"]["cells"])
    return head, [e for e in table_entries() if e.key in reach]


def road_rms(bus: Bus, fits: dict, h: float, s: float, k: float, periods: int) -> float:
    """RMS relative residual of the printed cells the headline fit uses: its closed forms at
    (s, k, P) with ``bus``'s geometry."""
    head, entries = _reachable_entries(fits)
    spec = FitSpec("closed_form", head["spec"]["reading"], periods, head["spec"]["clock"] or "absolute")
    values = verify(spec, bus, h, s, k, entries)
    return float(np.sqrt(np.mean([((values[e.key] - e.value) / e.value) ** 2 for e in entries])))


def best_spring(bus: Bus, fits: dict, h: float, s: float, periods: int, k_start: float) -> tuple[float, float]:
    """The spring [N/m] with the lowest RMS at wavelength ``s`` on ``periods`` waves, and that RMS
    (bounded scalar search on ln k within a factor e either side of ``k_start``)."""
    res = minimize_scalar(lambda z: road_rms(bus, fits, h, s, math.exp(z), periods),
                          bounds=(math.log(k_start) - 1.0, math.log(k_start) + 1.0), method="bounded",
                          options={"xatol": 5e-3})
    return float(math.exp(res.x)), float(res.fun)


# -- the verdict map ------------------------------------------------------------------------------------


def map_rows(bus: Bus, settings: StudySettings, periods: int) -> list[dict]:
    """Rows of the map: each section length at the reference damping, inertia and geometry, then
    each other damping ratio, pitch inertia and the other geometry reading on ``periods`` waves."""
    alt = bus.replace(cg_to_front_axle=bus.cg_to_rear_axle, cg_to_rear_axle=bus.cg_to_front_axle)
    rows = [{"row": f"P={P} waves", "periods": P, "bus": bus, "zeta": settings.zeta, "geometry": "paper"}
            for P in settings.map_periods]
    rows += [{"row": f"ζ = {z:g}", "periods": periods, "bus": bus, "zeta": z, "geometry": "paper"}
             for z in settings.zeta_range]
    rows += [{"row": f"pitch inertia x{f:g}", "periods": periods, "bus": bus.replace(pitch_inertia=bus.pitch_inertia * f),
              "zeta": settings.zeta, "geometry": "paper"} for f in settings.pitch_inertia_factors]
    rows.append({"row": "front wheel 1/3 from the CG", "periods": periods, "bus": alt, "zeta": settings.zeta,
                 "geometry": "front wheel 1/3 from the CG"})
    return rows


def map_wavelengths(s_fit: float, settings: StudySettings) -> list[float]:
    """``settings.map_s_points`` wavelengths [m], geometric, from ``s_fit / map_s_span`` to ``s_fit * map_s_span``."""
    f = settings.map_s_span
    return [float(x) for x in s_fit * np.geomspace(1.0 / f, f, settings.map_s_points)]


def _road_plausibility(bus: Bus, fits: dict, sets: dict, settings: StudySettings, rows, wavelengths) -> dict:
    """``{(geometry, P, s): (k, rms, plausible)}``: each road refitted (its best k), for every geometry
    and section length the rows use."""
    fit = sets["fit"]
    limit = settings.plausible_rms_factor * spec_by_key(fits, fits["headline"])["fit_reachable"]["rms"]
    out = {}
    for r in rows:
        geo_bus = bus if r["geometry"] == "paper" else r["bus"]
        for s in wavelengths:
            key = (r["geometry"], r["periods"], s)
            if key not in out:
                k, rms = best_spring(geo_bus, fits, settings.h, s, r["periods"], fit["k"])
                out[key] = (k, rms, bool(rms <= limit))
    return out


def map_section(bus: Bus, sets: dict, fits: dict, settings: StudySettings, progress) -> dict:
    """The verdict map: one case per (row, wavelength), its outcome per claim and its plausibility.

    Each cell: the Table 6 medium group at the paper's four speeds and the low and high groups at the
    Table 6 speed, damped halfcar with fixed dampers of damping ratio ``zeta`` at the medium springs
    (as the study's reference case), whole crossings with the study's tail.
    """
    pv = paper_values()
    v6 = pv["table6"]["v"]
    speeds = list(pv["speeds"]["values"])
    fit = sets["fit"]
    rows = map_rows(bus, settings, fit["periods"])
    wavelengths = map_wavelengths(fit["s"], settings)
    progress("audit: verdict map (roads refitted)")
    roads = _road_plausibility(bus, fits, sets, settings, rows, wavelengths)
    groups = {g["group"]: g for g in pv["table6"]["groups"]}
    cells = []
    for r in rows:
        progress(f"audit: verdict map, {r['row']}")
        d = damped(r["bus"], r["zeta"])
        dampers = (d.c_front, d.c_rear)
        for s in wavelengths:
            k, rms, plausible = roads[(r["geometry"], r["periods"], s)]
            road = RoadParameters(settings.h, s, k, r["periods"])
            cell_groups = {g: {str(v): crossing("halfcar_damped", r["bus"], groups[g]["k_front"], groups[g]["k_rear"],
                                                road, v, dampers, settings) for v in case_speeds(g, speeds, v6)}
                           for g in groups}
            case = {"model": "halfcar_damped", "groups": cell_groups}
            oc = case_outcomes(case, settings, pv)
            cells.append({"key": f"map | {r['row']} | s = {s:.2f} m", "row": r["row"], "s": s, "k": k, "k_kN": k / 1e3,
                          "periods": r["periods"], "zeta": r["zeta"], "rms": rms, "plausible": plausible,
                          "outcomes": {cid: o for cid, (o, _) in oc.items()},
                          "numbers": {cid: n for cid, (_, n) in oc.items()}})
    limit = settings.plausible_rms_factor * spec_by_key(fits, fits["headline"])["fit_reachable"]["rms"]
    ref = [c for c in cells if c["row"] == f"P={fit['periods']} waves"] or cells[: len(wavelengths)]
    return {"rows": [r["row"] for r in rows], "wavelengths": wavelengths, "cells": cells, "rms_limit": limit,
            "plausible_s": plausible_span([c["s"] for c in ref], [c["rms"] for c in ref], limit),
            "model": "halfcar_damped"}


def plausible_span(s, rms, limit: float) -> list[float] | None:
    """The wavelengths [m] around the best one whose RMS is within ``limit``: the RMS profile
    interpolated linearly in ln s between the map's points (None if no point is within it)."""
    s_m, rms = np.asarray(s, float), np.asarray(rms, float)
    s = np.log(s_m)
    i = int(np.argmin(rms))
    if rms[i] > limit:
        return None
    ends = []
    for step in (-1, 1):
        j = i
        while 0 <= j + step < len(s) and rms[j + step] <= limit:
            j += step
        k = j + step
        if not 0 <= k < len(s):
            ends.append(float(s_m[j]))  # the map's edge: the span may go on beyond it
            continue
        f = (limit - rms[j]) / (rms[k] - rms[j])
        ends.append(float(np.exp(s[j] + f * (s[k] - s[j]))))
    return sorted(ends)


def map_cases(vmap: dict) -> list[dict]:
    """The map's cells as per-case records of the claims table (``{claim id: (outcome, numbers)}``)."""
    return [{"key": c["key"], "road": "map", "plausible": c["plausible"], "reference": False,
             **{cid: (c["outcomes"][cid], c["numbers"][cid]) for cid in c["outcomes"]}} for c in vmap["cells"]]


# -- elasticities -----------------------------------------------------------------------------------------


def _local(bus: Bus, road: RoadParameters, settings: StudySettings, names) -> LocalModel:
    outputs = [Output("front_axle", 0.0, "peak_acceleration"), Output("rear_axle", bus.wheelbase, "peak_acceleration")]
    params = resolve_parameters(names, bus, road.route(), "halfcar", 1.0)
    return LocalModel(bus, road.route(), params, outputs, model="halfcar", tail=settings.tail, options=settings.options)


def reference_derivatives(bus: Bus, sets: dict, settings: StudySettings) -> dict:
    """Local values and elasticities of the reference case's peaks (fitted road, damped halfcar):
    ``{group: {v: {"front"|"rear"|"worst": (value, elasticities)}}}`` w.r.t. s, ζ and the pitch inertia."""
    pv = paper_values()
    fit = sets["fit"]
    road = RoadParameters(settings.h, fit["s"], fit["k"], fit["periods"])
    c_front, c_rear = dampers_of(bus, settings)
    names = ["road.wavelength", "c_front", "c_rear", "pitch_inertia"]
    out = {}
    for g in pv["table6"]["groups"]:
        b = bus_of(bus, g["k_front"], g["k_rear"]).replace(c_front=c_front, c_rear=c_rear)
        lm = _local(b, road, settings, names)
        nominal = [p.value for p in lm.parameters]
        out[g["group"]] = {}
        for v in case_speeds(g["group"], pv["speeds"]["values"], pv["table6"]["v"]):
            entry = {}
            for criterion, lv in lm.evaluate(v).items():
                side = criterion.point.split("_")[0]
                e = elasticities(lv.value, lv.gradient, nominal)
                # Fixed dampers scale with ζ: the elasticity to ζ is the sum over both dampers.
                entry[side] = {"value": lv.value, "s": float(e[0]), "zeta": float(e[1] + e[2]), "pitch_inertia": float(e[3]),
                               "tie": lv.tie}
            entry["worst"] = max(entry["front"], entry["rear"], key=lambda x: x["value"])
            out[g["group"]][str(v)] = entry
    return out


def _margin(x: float, threshold: float, e: dict) -> dict:
    """Key number ``x``, its threshold, and per parameter the elasticity and the first-order relative
    change ``exp(ln(threshold/x)/e) − 1`` that would bring it there (None where e = 0)."""
    out = {"value": x, "threshold": threshold}
    for p in ("s", "zeta", "pitch_inertia"):
        ep = e[p]
        out[p] = {"elasticity": ep,
                  "change_to_threshold": (math.exp(math.log(threshold / x) / ep) - 1.0) if abs(ep) > 1e-9 else None}
    return out


def _ratio(a: dict, b: dict) -> tuple[float, dict]:
    """``a/b`` and its elasticities (differences of the two's)."""
    return a["value"] / b["value"], {p: a[p] - b[p] for p in ("s", "zeta", "pitch_inertia")}


def elasticity_section(bus: Bus, sets: dict, settings: StudySettings, vmap: dict) -> dict:
    """Each claim's key number in the reference case, its elasticities to s, ζ and the pitch inertia,
    and the relative change of each that would reach the verdict's threshold.

    Also the plausible relative span of each parameter (s from the map; ζ and the pitch inertia from
    the ranges tried), and one elasticity (the medium group's worst peak at the Table 6 speed to s)
    against a central difference of two re-simulated crossings.
    """
    pv = paper_values()
    der = reference_derivatives(bus, sets, settings)
    speeds = [str(v) for v in pv["speeds"]["values"]]
    v6 = str(pv["table6"]["v"])
    med = der["medium"]
    tol = settings.tolerance
    keys = {}
    ratios = [_ratio(med[v]["rear"], med[v]["front"]) for v in speeds]
    i = int(np.argmin([abs(math.log(r)) for r, _ in ratios]))
    keys["c1"] = {"what": f"rear/front peak at {float(speeds[i]):g} m/s (of the four speeds, the one nearest 1)",
                  **_margin(ratios[i][0], 1.0, ratios[i][1])}
    steps = [_ratio(med[b]["worst"], med[a]["worst"]) for a, b in zip(speeds, speeds[1:])]
    j = int(np.argmin([r for r, _ in steps]))
    keys["c2"] = {"what": f"worst peak {float(speeds[j + 1]):g} m/s over {float(speeds[j]):g} m/s (smallest step)",
                  **_margin(steps[j][0], 1.0 - tol, steps[j][1])}
    hi = max(speeds, key=lambda v: med[v]["worst"]["value"])
    lo = min(speeds, key=lambda v: med[v]["worst"]["value"])
    r, e = _ratio(med[hi]["worst"], med[lo]["worst"])
    keys["c2_similar"] = {"what": f"largest/smallest worst peak ({float(hi):g} over {float(lo):g} m/s)",
                          **_margin(r, settings.similar_factor, e)}
    J = {g: der[g][v6]["worst"] for g in ("low", "medium", "high")}
    other = min(("low", "medium"), key=lambda g: J[g]["value"])
    r, e = _ratio(J[other], J["high"])
    keys["c3"] = {"what": f"best other group ({other}) over high at {float(v6):g} m/s", **_margin(r, 1.0 + tol, e)}
    rival = max(("medium", "high"), key=lambda g: J[g]["value"])
    r, e = _ratio(J["low"], J[rival])
    keys["c3_low"] = {"what": f"low over the worse other group ({rival}) at {float(v6):g} m/s", **_margin(r, 1.0 + tol, e)}
    # Resonance speeds are ω s/(2π): elasticity 1 to s exactly, 0 to ζ (undamped ω) in Eq. 11.
    v_res = paper_omega(sets["fit"]["k"], bus.mass, bus.cg_to_front_axle, bus.cg_to_rear_axle) * sets["fit"]["s"] / (2 * math.pi)
    claim = pv["resonance_claim"]["v"]
    keys["resonance"] = {"what": "Eq. 11 resonance speed over the claimed 8 m/s", "value": v_res / claim, "threshold": 1.0,
                         "s": {"elasticity": 1.0, "change_to_threshold": claim / v_res - 1.0},
                         "zeta": {"elasticity": 0.0, "change_to_threshold": None},
                         "pitch_inertia": {"elasticity": 0.0, "change_to_threshold": None}}
    s_span = vmap["plausible_s"]
    spans = {"s": [s_span[0] / sets["fit"]["s"] - 1.0, s_span[1] / sets["fit"]["s"] - 1.0] if s_span else None,
             "zeta": [min(settings.zeta_range) / settings.zeta - 1.0, max(settings.zeta_range) / settings.zeta - 1.0],
             "pitch_inertia": [min(settings.pitch_inertia_factors) - 1.0, max(settings.pitch_inertia_factors) - 1.0]}
    for k in keys.values():
        for p, span in spans.items():
            ch = k[p]["change_to_threshold"]
            k[p]["within_span"] = bool(span is not None and ch is not None and span[0] <= ch <= span[1])
        k["first_order_robust"] = not any(k[p]["within_span"] for p in spans)
    return {"keys": keys, "spans": spans, "check": _central_difference(bus, sets, settings, der),
            "parameters": {"s": "road wavelength", "zeta": "damping ratio (both dampers)", "pitch_inertia": "pitch inertia"}}


def _central_difference(bus: Bus, sets: dict, settings: StudySettings, der: dict) -> dict:
    """The medium group's worst peak at the Table 6 speed: elasticity to s by busopt's forward
    sensitivities against a central difference (s ± 0.1 %, two crossings)."""
    pv = paper_values()
    v6 = pv["table6"]["v"]
    fit = sets["fit"]
    c = dampers_of(bus, settings)
    med = next(g for g in pv["table6"]["groups"] if g["group"] == "medium")
    step = 1e-3
    vals = []
    for f in (1 + step, 1 - step):
        road = RoadParameters(settings.h, fit["s"] * f, fit["k"], fit["periods"])
        vals.append(crossing("halfcar_damped", bus, med["k_front"], med["k_rear"], road, v6, c, settings)["worst"])
    w = der["medium"][str(v6)]["worst"]
    return {"what": f"medium group, worst peak at {v6:g} m/s, elasticity to s", "forward_sensitivity": w["s"],
            "central_difference": (vals[0] - vals[1]) / (2 * step * w["value"]), "relative_step": step}
