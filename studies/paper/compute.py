"""The numbers of the paper study, section by section, as JSON-ready dicts.

Each ``*_section`` function returns the part of ``tables.json`` for one section of the report; the
report and the figures are drawn from these dicts only. Time series needed by the figures are
returned separately (they are not tables).
"""

from __future__ import annotations

import math

import numpy as np

from busopt.bus import Bus
from busopt.loads import axle_load_table, equal_load_acceleration, unloading_accelerations
from .closed_form import paper_omega, paper_peak_table

from .fit import FitSpec, column_quantity, fit, grid_scan
from .models import CONDITIONS, RoadParameters, damped, model_peaks, simulate_model, simulated_peaks
from .settings import StudySettings
from .values import QUANTITIES, paper_values, table_entries

__all__ = [
    "SIM_MODELS",
    "comparison_section",
    "conclusions_section",
    "design_section",
    "fit_section",
    "groups_section",
    "loads_section",
    "modal_frequencies",
    "nlp_section",
    "resonance_section",
]

#: Models that are simulated (the closed forms are evaluated, not simulated).
SIM_MODELS = ("paper", "halfcar", "halfcar_damped")
ALL_MODELS = ("closed_form",) + SIM_MODELS


def _quiet(_message: str) -> None:
    """Discard a progress message."""


# -- §2 -----------------------------------------------------------------------------------------------


def loads_section(bus: Bus) -> dict:
    """Axle-load table over Fig. 2's range (every 1 m/s²) and the take-off points."""
    pv = paper_values()
    a = np.arange(pv["fig2"]["a_min"], pv["fig2"]["a_max"] + 0.5, 1.0)
    geometry = (bus.mass, bus.cg_to_front_axle, bus.cg_to_rear_axle, bus.cg_height)
    lift = unloading_accelerations(*geometry)
    rows = axle_load_table(*geometry, a)
    for row in rows:
        row["F_front_kN"] = row["F_front"] / 1e3
        row["F_rear_kN"] = row["F_rear"] / 1e3
        row["rear_minus_front_kN"] = (row["F_rear"] - row["F_front"]) / 1e3
    return {
        "units": {"acceleration": "m/s^2", "F_front": "N", "F_rear": "N", "F_front_kN": "kN", "F_rear_kN": "kN",
                  "front_share": "1", "rear_share": "1"},
        "geometry": {"mass": bus.mass, "b": bus.cg_to_front_axle, "c": bus.cg_to_rear_axle, "cg_height": bus.cg_height},
        "rows": rows,
        "takeoff": {"front": lift.front, "rear": lift.rear},
        "equal_load_acceleration": equal_load_acceleration(bus.cg_to_front_axle, bus.cg_to_rear_axle, bus.cg_height),
        "range": {"a_min": pv["fig2"]["a_min"], "a_max": pv["fig2"]["a_max"]},
    }


# -- §3–§4: the fit -----------------------------------------------------------------------------------


def _grid_seeds(rms: np.ndarray, s_axis, k_axis, count: int) -> list[tuple[float, float]]:
    """The best grid points, each at least two grid cells away from the ones already taken."""
    order = np.argsort(rms, axis=None)
    taken: list[tuple[int, int]] = []
    for flat in order:
        i, j = np.unravel_index(flat, rms.shape)
        if all(abs(i - a) > 2 or abs(j - b) > 2 for a, b in taken):
            taken.append((int(i), int(j)))
        if len(taken) == count:
            break
    return [(float(s_axis[i]), float(k_axis[j])) for i, j in taken]


def _pairs(entries) -> list[tuple[int, int, str]]:
    """(front index, rear index, kind) of every printed (front, rear) pair of Tables 3–5."""
    index = {(e.table, e.v, e.quantity): i for i, e in enumerate(entries)}
    out = []
    for e in entries:
        if e.quantity in ("net_front_cm", "acc_front"):
            rear = e.quantity.replace("front", "rear")
            kind = "displacement" if e.quantity.startswith("net") else "acceleration"
            out.append((index[(e.table, e.v, e.quantity)], index[(e.table, e.v, rear)], kind))
    return out


def fit_cells(spec: FitSpec, bus: Bus, settings: StudySettings, cells, scan, bounds, n: int):
    """The best verified least-squares fit of ``cells``: coarse grid, local grids, IPOPT.

    The landscape is rugged (the printed forms multiply two oscillations, whose alignment jumps with
    (s, k)), with basins a few per cent wide: the best distinct points of the coarse grid are each
    refined on a local grid one coarse step either side, and IPOPT starts from the best local point.
    Returns ``(best FitResult, coarse grid RMS, every start's outcome)``.
    """
    scan_entries = table_entries()
    index = {e.key: i for i, e in enumerate(scan_entries)}
    V = scan.cell_values(scan_entries, spec.reading)
    sub = [index[e.key] for e in cells]
    target = np.array([e.value for e in cells])

    def rms_of(values):
        return np.sqrt(np.mean(((values[..., sub] - target) / target) ** 2, axis=-1))

    grid_rms = rms_of(V)
    step_s = math.log(scan.s[1] / scan.s[0])
    step_k = math.log(scan.k[1] / scan.k[0])
    results = []
    seeds = settings.seeds if spec.model == "closed_form" else settings.ode_seeds
    m = settings.local_grid if spec.model == "closed_form" else settings.ode_local_grid
    for s0, k0 in _grid_seeds(grid_rms, scan.s, scan.k, seeds):
        s_axis = np.clip(s0 * np.exp(np.linspace(-step_s, step_s, m)), *bounds["s"])
        k_axis = np.clip(k0 * np.exp(np.linspace(-step_k, step_k, m)), *bounds["k"])
        local = grid_scan(spec.model, bus, settings.h, spec.periods, s_axis, k_axis, sorted(scan.samples), n=n,
                          clock=spec.clock, integrator_key=(*settings.fit_tolerances, "adams"))
        local_rms = rms_of(local.cell_values(scan_entries, spec.reading))
        i, j = np.unravel_index(int(np.argmin(local_rms)), local_rms.shape)
        seed = (float(s_axis[i]), float(k_axis[j]))
        results.append(fit(spec, bus, settings.h, cells, seed, bounds, n=n, max_outer=settings.max_outer,
                           max_iter=settings.max_iter, integrator_key=(*settings.fit_tolerances, "adams"),
                           betas=settings.betas))
    best = min(results, key=lambda r: r.rms)
    starts = [{"seed_s": r.seed[0], "seed_k": r.seed[1], "s": r.s, "k": r.k, "k_kN": r.k / 1e3, "rms": r.rms,
               "success": r.success} for r in results]
    return best, grid_rms, starts


def _spec_fit(spec: FitSpec, bus: Bus, settings: StudySettings, entries, values: np.ndarray, scan, bounds,
              n: int) -> dict:
    """Reachability of every cell and the two fits (all cells, reachable cells) of one spec."""
    tol = settings.tolerance
    V = scan.cell_values(entries, spec.reading)
    lo, hi = V.min(axis=(0, 1)), V.max(axis=(0, 1))
    cells = []
    alone = []
    for i, e in enumerate(entries):
        ok = bool(lo[i] <= e.value * (1 + tol) and hi[i] >= e.value * (1 - tol))
        cells.append({"key": e.key, "table": e.table, "condition": e.condition, "v": e.v, "quantity": e.quantity,
                      "printed": e.value, "model_min": float(lo[i]), "model_max": float(hi[i]), "reachable_alone": ok})
        if not ok:
            alone.append(e.key)
    pairs, paired = [], []
    for i_front, i_rear, kind in _pairs(entries):
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = V[:, :, i_rear] / V[:, :, i_front]
        ratio = ratio[np.isfinite(ratio)]
        printed = entries[i_rear].value / entries[i_front].value
        r_lo, r_hi = float(ratio.min()), float(ratio.max())
        ok = bool(r_lo <= printed * (1 + tol) / (1 - tol) and r_hi >= printed * (1 - tol) / (1 + tol))
        e = entries[i_front]
        pairs.append({"table": e.table, "condition": e.condition, "v": e.v, "kind": kind, "printed_ratio": printed,
                      "model_ratio_min": r_lo, "model_ratio_max": r_hi, "reachable": ok})
        if not ok:
            paired += [entries[i_front].key, entries[i_rear].key]
    unreachable = [e.key for e in entries if e.key in set(alone) | set(paired)]
    # A printed row is one run of the authors' model at one speed: if any of its cells cannot come
    # from the model, none of the row's cells is evidence about (s, k), so the whole row is left out.
    bad_rows = {(e.table, e.v) for e in entries if e.key in set(unreachable)}
    excluded = [e.key for e in entries if (e.table, e.v) in bad_rows]
    excluded_rows = sorted({(e.table, e.v, e.condition) for e in entries if (e.table, e.v) in bad_rows})

    def best_fit(subset):
        return fit_cells(spec, bus, settings, subset, scan, bounds, n)

    fit_all, grid_rms_all, _ = best_fit(list(entries))
    reachable_entries = [e for e in entries if e.key not in set(excluded)]
    fit_reach, grid_rms_reach, starts = best_fit(reachable_entries)
    together = [k for k, r in fit_reach.residuals.items() if abs(r) > tol]
    t35 = [fit_reach.residuals[e.key] for e in reachable_entries if e.table in (3, 5)]
    by_table = {}
    for t in sorted({e.table for e in reachable_entries}):
        r = [fit_reach.residuals[e.key] for e in reachable_entries if e.table == t]
        by_table[str(t)] = float(np.sqrt(np.mean(np.square(r))))
    return {
        "spec": spec.to_dict(),
        "name": spec.name,
        "grid": {"s": scan.s.tolist(), "k": scan.k.tolist(), "samples": scan.n,
                 "rms_all": grid_rms_all.tolist(), "rms_reachable": grid_rms_reach.tolist()},
        "cells": cells,
        "pairs": pairs,
        "unreachable_alone": alone,
        "unreachable_pair": sorted(set(paired), key=[e.key for e in entries].index),
        "unreachable": unreachable,
        "excluded_rows": [{"table": t, "v": v, "condition": c} for t, v, c in excluded_rows],
        "excluded": excluded,
        "fit_all": fit_all.to_dict(),
        "fit_reachable": fit_reach.to_dict(),
        "starts_reachable": starts,
        "not_reproduced_together": together,
        "rms_tables_3_5": float(np.sqrt(np.mean(np.square(t35)))) if t35 else None,
        "rms_by_table": by_table,
        "n_cells_reachable": len(reachable_entries),
        "n_excluded": len(excluded),
        "n_excluded_rows": len(excluded_rows),
        "n_not_reproduced_together": len(together),
    }


def fit_section(bus: Bus, settings: StudySettings, progress=_quiet) -> dict:
    """Fits of (s, k) to Tables 3–5 for every model, reading, P and Eq. 26 clock."""
    entries = table_entries()
    values = np.array([e.value for e in entries])
    speeds = sorted({e.v for e in entries})
    L = bus.wheelbase
    specs = []
    for model in ("closed_form", "paper"):
        periods = settings.periods if model == "closed_form" else settings.ode_periods
        clocks = ("absolute", "phase") if model == "closed_form" else ("absolute",)
        n_grid = settings.cf_grid if model == "closed_form" else settings.ode_grid
        n = settings.cf_samples if model == "closed_form" else settings.ode_samples
        for P in periods:
            s_lo = L / P * (1 + settings.s_margin)
            s_axis = np.geomspace(s_lo, settings.s_max, n_grid)
            k_axis = np.geomspace(settings.k_min, settings.k_max, n_grid)
            bounds = {"s": (s_lo, settings.s_max), "k": (settings.k_min, settings.k_max)}
            for clock in clocks:
                progress(f"fit: grid of {model} (P = {P}{', clock ' + clock if model == 'closed_form' else ''})")
                scan = grid_scan(model, bus, settings.h, P, s_axis, k_axis, speeds, n=n, clock=clock,
                                 integrator_key=(*settings.fit_tolerances, "adams"))
                for reading in ("net", "absolute"):
                    spec = FitSpec(model, reading, P, clock)
                    progress(f"fit: IPOPT for {spec.name}")
                    specs.append(_spec_fit(spec, bus, settings, entries, values, scan, bounds, n))
    headline = min(specs, key=lambda d: d["fit_reachable"]["rms"])
    best_ode = min((d for d in specs if d["spec"]["model"] == "paper"), key=lambda d: d["fit_reachable"]["rms"])
    readings = {}
    for model in ("closed_form", "paper"):
        for reading in ("net", "absolute"):
            ds = [d for d in specs if d["spec"]["model"] == model and d["spec"]["reading"] == reading]
            best = min(ds, key=lambda d: d["fit_reachable"]["rms"])
            readings[f"{model}-{reading}"] = {"model": model, "reading": reading, "key": best["spec"]["key"],
                                              "rms": best["fit_reachable"]["rms"], "rms_all": best["fit_all"]["rms"]}
    # The §3 text's single cases (speed not stated): their rear/front ratios test the readings too,
    # because under the net reading Eq. 13 locks every rear/front ratio at b/c.
    section3 = [{"where": r["where"], "condition": r["condition"],
                 "displacement_ratio": r["net_rear_cm"] / r["net_front_cm"], "acceleration_ratio": r["acc_rear"] / r["acc_front"]}
                for r in paper_values()["section3_text"]]
    cf = [readings[f"closed_form-{r}"]["rms"] for r in ("net", "absolute")]
    return {
        "section3_ratios": section3,
        "reading_rms_ratio": max(cf) / min(cf),
        # A reading "clearly" fits better when the other one's RMS is half as large again.
        "reading_clear_ratio": 1.5,
        "cells": [{"key": e.key, "table": e.table, "condition": e.condition, "row": e.row, "v": e.v,
                   "quantity": e.quantity, "printed": e.value} for e in entries],
        "specs": specs,
        "n_cells": len(entries),
        "headline": headline["spec"]["key"],
        "best_ode": best_ode["spec"]["key"],
        "readings": readings,
        "reading": headline["spec"]["reading"],
        "tolerance": settings.tolerance,
        "bounds": {"s_max": settings.s_max, "k_min": settings.k_min, "k_max": settings.k_max,
                   "s_min_by_periods": {str(P): L / P * (1 + settings.s_margin) for P in sorted(set(settings.periods) | set(settings.ode_periods))}},
    }


def spec_by_key(fits: dict, key: str) -> dict:
    return next(d for d in fits["specs"] if d["spec"]["key"] == key)


# -- parameter sets -----------------------------------------------------------------------------------


def parameter_sets(fits: dict, settings: StudySettings) -> dict:
    """The road and spring sets every later section is run on."""
    head = spec_by_key(fits, fits["headline"])
    ode = spec_by_key(fits, fits["best_ode"])
    sets = {
        "nominal": {"label": "busopt default road, paper spring", "h": settings.h, "s": settings.nominal_s,
                    "k": settings.nominal_k, "periods": settings.periods[0], "clock": "absolute",
                    "source": "busopt's default road (s chosen so that Eq. 11 resonates at the paper's resonance speed) and the Table 6 medium spring"},
        "fit": {"label": "least-squares fit (headline)", "h": settings.h, "s": head["fit_reachable"]["s"],
                "k": head["fit_reachable"]["k"], "periods": head["spec"]["periods"],
                "clock": head["spec"]["clock"] or "absolute", "source": head["name"]},
        "fit_ode": {"label": "least-squares fit of the ODE", "h": settings.h, "s": ode["fit_reachable"]["s"],
                    "k": ode["fit_reachable"]["k"], "periods": ode["spec"]["periods"], "clock": "absolute",
                    "source": ode["name"]},
    }
    for d in sets.values():
        d["section_length"] = d["s"] * d["periods"]
    return sets


def road_of(pset: dict) -> RoadParameters:
    return RoadParameters(pset["h"], pset["s"], pset["k"], pset["periods"])


def dampers_of(bus: Bus, settings: StudySettings) -> tuple[float, float]:
    """Dampers of the damped halfcar [N s/m]: damping ratio ``settings.zeta`` at the preset's springs
    (Table 6 medium), kept when the springs change (as busopt's NLP layer keeps them)."""
    d = damped(bus, settings.zeta)
    return (d.c_front, d.c_rear)


def bus_of(bus: Bus, k_front: float, k_rear: float) -> Bus:
    return bus.replace(k_front=float(k_front), k_rear=float(k_rear), c_front=0.0, c_rear=0.0)


# -- §3–§4: side by side ------------------------------------------------------------------------------


def comparison_section(bus: Bus, sets: dict, settings: StudySettings, progress=_quiet) -> dict:
    """Tables 3–5 side by side: printed, closed forms, paper ODE, halfcar with and without damping."""
    pv = paper_values()
    printed = {(r["v"], r["condition"]): r for r in pv["tables_3_5"]}
    out = {}
    for name, pset in sets.items():
        progress(f"tables 3-5: parameter set {name}")
        road = road_of(pset)
        b = bus_of(bus, pset["k"], pset["k"])
        rows = []
        for v in pv["speeds"]["values"]:
            peaks = {m: model_peaks(m, b, road, v, dampers=dampers_of(bus, settings), clock=pset["clock"]) for m in ALL_MODELS}
            for cond in CONDITIONS:
                p = printed[(v, cond)]
                rows.append({
                    "v": v, "condition": cond, "table": p["table"],
                    "printed": {q: p[q] for q in QUANTITIES},
                    **{m: peaks[m][cond] for m in ALL_MODELS},
                })
        out[name] = {"rows": rows}
    return out


# -- resonance ----------------------------------------------------------------------------------------


def modal_frequencies(bus: Bus) -> list[float]:
    """Undamped natural frequencies of the halfcar's heave and pitch [rad/s], ascending."""
    b, c, kf, kr = bus.cg_to_front_axle, bus.cg_to_rear_axle, bus.k_front, bus.k_rear
    K = np.array([[kf + kr, kf * b - kr * c], [kf * b - kr * c, kf * b * b + kr * c * c]])
    M = np.diag([bus.mass, bus.pitch_inertia])
    w2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
    return sorted(float(math.sqrt(x)) for x in w2)


def paper_model_frequency(bus: Bus) -> float:
    """Natural frequency of Eq. 11 generalised to k_f != k_r [rad/s]: ``K/M`` of ``busopt.models.paper``."""
    b, c, kf, kr = bus.cg_to_front_axle, bus.cg_to_rear_axle, bus.k_front, bus.k_rear
    L = b + c
    rho = kf * b / (kr * c)
    return math.sqrt((kf * L / c) / (bus.mass * (c + b * rho) / L))


def _local_maxima(v: np.ndarray, y: np.ndarray) -> list[float]:
    return [float(v[i]) for i in range(1, len(v) - 1) if y[i] > y[i - 1] and y[i] >= y[i + 1]]


def resonance_section(bus: Bus, sets: dict, settings: StudySettings, progress=_quiet) -> dict:
    """Resonance speeds implied by each model and parameter set; peak-versus-speed curves."""
    pv = paper_values()
    claim = pv["resonance_claim"]
    speeds = np.asarray(settings.sweep, float)
    out = {}
    for name, pset in sets.items():
        progress(f"resonance: speed sweep on parameter set {name}")
        road = road_of(pset)
        b = bus_of(bus, pset["k"], pset["k"])
        omega_paper = paper_omega(pset["k"], bus.mass, bus.cg_to_front_axle, bus.cg_to_rear_axle)
        modes = modal_frequencies(b)
        implied = {
            "paper": [omega_paper * pset["s"] / (2 * math.pi)],
            "halfcar": [w * pset["s"] / (2 * math.pi) for w in modes],
            "halfcar_damped": [w * pset["s"] / (2 * math.pi) for w in modes],
            "closed_form": [],
        }
        curves = {}
        for model in ALL_MODELS:
            cols = {key: [] for key in ("II_acc_front", "II_acc_rear", "II_net_front_cm", "II_net_rear_cm",
                                        "all_acc_front", "all_acc_rear", "all_net_front_cm", "all_net_rear_cm")}
            for v in speeds:
                if model == "closed_form":
                    table = paper_peak_table(h=road.h, s=road.s, k=road.k, mass=bus.mass, b=bus.cg_to_front_axle,
                                             c=bus.cg_to_rear_axle, v=float(v), section_length=road.section_length,
                                             condition_iii_clock=pset["clock"])
                    ii = table["II"]
                    vals = {"II_acc_front": ii.max_acc_front, "II_acc_rear": ii.max_acc_rear,
                            "II_net_front_cm": 100 * ii.max_net_front, "II_net_rear_cm": 100 * ii.max_net_rear,
                            "all_acc_front": max(r.max_acc_front for r in table.rows),
                            "all_acc_rear": max(r.max_acc_rear for r in table.rows),
                            "all_net_front_cm": 100 * max(r.max_net_front for r in table.rows),
                            "all_net_rear_cm": 100 * max(r.max_net_rear for r in table.rows)}
                else:
                    res = simulate_model(model, b, road, float(v), dampers=dampers_of(bus, settings), tail=settings.tail, options=settings.options)
                    pk = simulated_peaks(res, road, windows=("II", "all"))
                    vals = {}
                    for w in ("II", "all"):
                        vals[f"{w}_acc_front"] = pk[w]["absacc_front"]
                        vals[f"{w}_acc_rear"] = pk[w]["absacc_rear"]
                        vals[f"{w}_net_front_cm"] = pk[w]["net_front_cm"]
                        vals[f"{w}_net_rear_cm"] = pk[w]["net_rear_cm"]
                for key in cols:
                    cols[key].append(float(vals[key]))
            worst_ii = np.maximum(cols["II_acc_front"], cols["II_acc_rear"])
            worst_net = np.maximum(cols["II_net_front_cm"], cols["II_net_rear_cm"])
            at_paper = {}
            for v in pv["speeds"]["values"]:
                if model == "closed_form":
                    row = paper_peak_table(h=road.h, s=road.s, k=road.k, mass=bus.mass, b=bus.cg_to_front_axle,
                                           c=bus.cg_to_rear_axle, v=v, section_length=road.section_length,
                                           condition_iii_clock=pset["clock"])["II"]
                    at_paper[v] = max(row.max_acc_front, row.max_acc_rear)
                else:
                    res = simulate_model(model, b, road, v, dampers=dampers_of(bus, settings), tail=0.0, options=settings.options)
                    pk = simulated_peaks(res, road, windows=("II",))["II"]
                    at_paper[v] = max(pk["absacc_front"], pk["absacc_rear"])
            largest = max(at_paper, key=at_paper.get)
            spread = (max(worst_ii) - min(worst_ii)) / max(worst_ii)
            argmax = float(speeds[int(np.argmax(worst_ii))])
            curves[model] = {
                **cols,
                "II_worst_acc": worst_ii.tolist(),
                "II_worst_net_cm": worst_net.tolist(),
                "argmax_II": argmax,
                "argmax_II_net": float(speeds[int(np.argmax(worst_net))]),
                "local_maxima_II": _local_maxima(speeds, worst_ii),
                "local_maxima_II_net": _local_maxima(speeds, worst_net),
                "relative_spread_II": float(spread),
                "at_paper_speeds_II": [{"v": v, "worst_acc": at_paper[v]} for v in pv["speeds"]["values"]],
                "largest_paper_speed_II": largest,
                "claim_speed_is_largest": bool(largest == claim["v"]),
                "implied_resonance_speeds": implied[model],
            }
        out[name] = {"speeds": speeds.tolist(), "omega_paper": omega_paper, "modal_omegas": modes,
                     "modal_hz": [w / (2 * math.pi) for w in modes], "models": curves}
    return out


# -- §5: stiffness groups -----------------------------------------------------------------------------


def groups_section(bus: Bus, sets: dict, settings: StudySettings, progress=_quiet) -> tuple[dict, dict]:
    """Table 6's three stiffness groups at each condition and every model, on two roads.

    Returns the tables and the crossings at the paper's Table 6 speed (for the figures).
    """
    pv = paper_values()
    t6 = pv["table6"]
    out, crossings = {}, {}
    for name in ("nominal", "fit"):
        pset = sets[name]
        progress(f"table 6: stiffness groups on parameter set {name}")
        road = road_of(pset)
        rows, crossings[name] = [], {}
        for v in pv["speeds"]["values"]:
            for g in t6["groups"]:
                b = bus_of(bus, g["k_front"], g["k_rear"])
                for model in ALL_MODELS:
                    row = {"v": v, "group": g["group"], "k_front": g["k_front"], "k_rear": g["k_rear"],
                           "ratio": g["k_rear"] / g["k_front"], "model": model}
                    if model == "closed_form":
                        if g["k_front"] != g["k_rear"]:
                            row["defined"] = False
                            rows.append(row)
                            continue
                        pk = model_peaks(model, b, road, v, clock=pset["clock"])
                        pk["all"] = {q: max(pk[c][q] for c in CONDITIONS) for q in pk["I"]}
                    else:
                        res = simulate_model(model, b, road, v, dampers=dampers_of(bus, settings), tail=settings.tail, options=settings.options)
                        pk = simulated_peaks(res, road, windows=CONDITIONS + ("all",))
                        if v == t6["v"]:
                            crossings[name][(model, g["group"])] = res
                    row["defined"] = True
                    row["peaks"] = pk
                    row["worst_acc"] = max(pk["all"]["absacc_front"], pk["all"]["absacc_rear"])
                    rows.append(row)
        out[name] = {"rows": rows, "v": t6["v"]}
    return out, crossings


# -- brute-force design grid (pending the NLP layer) --------------------------------------------------


def design_section(bus: Bus, sets: dict, settings: StudySettings, progress=_quiet) -> dict:
    """Worst peak |acceleration| above the axles over a (k_front, k_rear) grid, per model and road.

    Objective: the larger of the front and rear whole-crossing peaks (conditions I–III and the
    flat tail), at the paper's Table 6 speed and, separately, the worst over the paper's four speeds.
    """
    pv = paper_values()
    speeds = pv["speeds"]["values"]
    v6 = pv["table6"]["v"]
    ks = np.asarray(settings.design_k, float)
    out = {}
    for name in ("nominal", "fit"):
        road = road_of(sets[name])
        out[name] = {}
        for model in ("paper", "halfcar_damped"):
            progress(f"design grid: {model} on parameter set {name}")
            J = np.zeros((len(speeds), ks.size, ks.size))
            travel = np.zeros_like(J)
            for i, kf in enumerate(ks):
                for j, kr in enumerate(ks):
                    b = bus_of(bus, kf, kr)
                    for iv, v in enumerate(speeds):
                        res = simulate_model(model, b, road, v, dampers=dampers_of(bus, settings), tail=settings.tail, options=settings.options)
                        J[iv, i, j] = max(res.peak("front_axle", "acceleration"), res.peak("rear_axle", "acceleration"))
                        travel[iv, i, j] = max(res.peak("front_axle", "deflection"), res.peak("rear_axle", "deflection"))
            J6 = J[speeds.index(v6)]
            Jall = J.max(axis=0)
            travel_all = 100 * travel.max(axis=0)
            # Rattle space of the paper's reference design (Table 6 medium, the preset bus).
            medium = next(g for g in pv["table6"]["groups"] if g["group"] == "medium")
            ref = bus_of(bus, medium["k_front"], medium["k_rear"])
            ref_travel = 100 * max(
                max(r.peak("front_axle", "deflection"), r.peak("rear_axle", "deflection"))
                for r in (simulate_model(model, ref, road, v, dampers=dampers_of(bus, settings), tail=settings.tail,
                                         options=settings.options) for v in speeds)
            )
            entry = {"k": ks.tolist(), "k_kN": (ks / 1e3).tolist(), "J_table6_speed": J6.tolist(),
                     "J_all_speeds": Jall.tolist(), "travel_all_speeds_cm": travel_all.tolist(),
                     "reference_travel_cm": ref_travel}
            feasible = travel_all <= ref_travel * (1 + 1e-9)
            for label, grid, mask in (("table6_speed", J6, None), ("all_speeds", Jall, None),
                                      ("all_speeds_travel_limited", Jall, feasible)):
                masked = grid if mask is None else np.where(mask, grid, np.inf)
                if not np.isfinite(masked).any():
                    entry[f"optimum_{label}"] = None
                    continue
                i, j = np.unravel_index(int(np.argmin(masked)), grid.shape)
                entry[f"optimum_{label}"] = {"k_front": float(ks[i]), "k_rear": float(ks[j]),
                                             "k_front_kN": float(ks[i] / 1e3), "k_rear_kN": float(ks[j] / 1e3),
                                             "ratio": float(ks[j] / ks[i]), "J": float(grid[i, j]),
                                             "travel_cm": float(travel_all[i, j]),
                                             "on_boundary": bool(i in (0, ks.size - 1) or j in (0, ks.size - 1))}
            groups = []
            for g in pv["table6"]["groups"]:
                gb = bus_of(bus, g["k_front"], g["k_rear"])
                Jg = max(max(r.peak("front_axle", "acceleration"), r.peak("rear_axle", "acceleration"))
                         for r in (simulate_model(model, gb, road, v, dampers=dampers_of(bus, settings), tail=settings.tail,
                                                  options=settings.options) for v in speeds))
                groups.append({"group": g["group"], "J_all_speeds": float(Jg)})
            entry["groups"] = groups
            out[name][model] = entry
    return out


# -- the NLP layer (busopt.optimize) ------------------------------------------------------------------


def table6_comparisons(pv: dict) -> tuple:
    """The paper's Table 6 stiffness groups as :func:`busopt.optimize.optimize` comparisons,
    (name, k_front, k_rear) [N/m], named ``paper low ratio 150/100 kN/m`` and so on."""
    return tuple((f"paper {g['group']} ratio {g['k_front'] / 1e3:g}/{g['k_rear'] / 1e3:g} kN/m", g["k_front"], g["k_rear"])
                 for g in pv["table6"]["groups"])


def nlp_section(bus: Bus, sets: dict, design: dict, settings: StudySettings, progress=_quiet) -> dict:
    """busopt's IPOPT stiffness design against the paper's three groups.

    Objective: the worse axle's whole-crossing peak |a| over the paper's four speeds (``comfort``
    objective with the two axle points as the comfort seats), the same as the brute-force grid.
    Two sets of constraints: ``box`` — only the grid's stiffness box, the grid's own problem, with
    IPOPT also started from the grid's best point (so the NLP can only refine it between grid points;
    from its own scan alone it ended 8.8 % above the grid on the nominal set with the paper model in
    the full run: a neighbouring valley of the jagged undamped objective);
    ``busopt limits`` — the NLP layer's defaults (static sag and suspension travel of a real bus).
    """
    from busopt.optimize import OptimizeSettings, optimize

    pv = paper_values()
    speeds = tuple(pv["speeds"]["values"])
    dampers = dampers_of(bus, settings)
    k_box = (min(settings.design_k), max(settings.design_k))
    runs = []
    for name in settings.nlp_sets:
        route = road_of(sets[name]).route()
        for model in settings.nlp_models:
            b = bus_of(bus, bus.k_front, bus.k_rear)
            if model == "halfcar_damped":
                b = b.replace(c_front=dampers[0], c_rear=dampers[1])
            for variant in ("box", "busopt limits"):
                options = {"objective": "comfort", "scan_points": settings.nlp_scan_points, "starts": settings.nlp_starts,
                           "max_iter": settings.nlp_max_iter}
                start = b
                grid = design.get(name, {}).get(model, {}).get("optimum_all_speeds") if variant == "box" else None
                if variant == "box":
                    options.update(sag_bounds=None, travel_max=None, k_front_bounds=k_box, k_rear_bounds=k_box)
                if grid:
                    # The undamped objective is jagged in k (exit phases): from its own scan alone IPOPT can
                    # settle in a neighbouring valley above the grid's best point, so it starts there too.
                    start = b.replace(k_front=grid["k_front"], k_rear=grid["k_rear"])
                    options.update(start_from_bus=True)
                progress(f"NLP layer: {model} on parameter set {name}, {variant}")
                opt = OptimizeSettings(**options)
                r = optimize(start, (route,), speeds, opt, model="paper" if model == "paper" else "halfcar",
                             tail=settings.tail, options=settings.options, seats=(0.0, bus.wheelbase),
                             comparisons=table6_comparisons(pv)).to_dict()
                entry = {
                    "set": name, "model": model, "variant": variant, "success": r["success"], "status": r["status"],
                    "message": r["message"], "k_front": r["k_front"], "k_rear": r["k_rear"],
                    "k_front_kN": r["k_front"] / 1e3, "k_rear_kN": r["k_rear"] / 1e3, "ratio": r["ratio"],
                    "objective": r["objective"],
                    "active": [{"name": c["name"], "value": c["value"], "bound": c["bound"], "unit": c["unit"],
                                "multiplier": c.get("multiplier")} for c in r["constraints"] if c["active"]],
                    "groups": [{"name": c["name"], "objective": c["objective"], "feasible": c["feasible"]}
                               for c in r["comparisons"] if c["name"].startswith("paper")],
                    "settings": {"sag_bounds": r["settings"]["sag_bounds"], "travel_max": r["settings"]["travel_max"],
                                 "k_front_bounds": r["settings"]["k_front_bounds"],
                                 "k_rear_bounds": r["settings"]["k_rear_bounds"]},
                }
                if variant == "box" and model in design.get(name, {}):
                    grid = design[name][model]["optimum_all_speeds"]
                    entry["grid_optimum"] = grid
                    entry["nlp_over_grid"] = r["objective"] / grid["J"] if r["objective"] is not None else None
                runs.append(entry)
    tolerance = 1e-3
    box = [r for r in runs if r.get("nlp_over_grid") is not None]
    return {"runs": runs, "dampers": {"c_front": dampers[0], "c_rear": dampers[1]}, "k_box": list(k_box),
            "grid_check_tolerance": tolerance,
            "grid_check": {"box_problems": len(box),
                           "no_worse_than_grid": sum(r["nlp_over_grid"] <= 1 + tolerance for r in box)},
            "k_box_kN": [k / 1e3 for k in k_box], "speeds": list(speeds)}


# -- conclusions --------------------------------------------------------------------------------------


def _bands(speeds, mask) -> list[list[float]]:
    """Speed intervals [first, last] where ``mask`` holds, from a sampled sweep."""
    bands, start = [], None
    for v, m in zip(speeds, mask):
        if m and start is None:
            start = v
        if not m and start is not None:
            bands.append([start, prev])
            start = None
        prev = v
    if start is not None:
        bands.append([start, speeds[-1]])
    return [[float(a), float(b)] for a, b in bands]


def conclusions_section(resonance: dict, groups: dict, design: dict, settings: StudySettings, nlp: dict | None = None) -> dict:
    """A verdict per paper conclusion, per model and parameter set, with the deciding numbers."""
    pv = paper_values()
    threshold = pv["comfort_threshold"]["value"]
    out = {"c1": {}, "c2": {}, "c3": {}, "threshold": threshold}
    for name in ("nominal", "fit"):
        speeds = np.asarray(resonance[name]["speeds"])
        c1, c2 = {}, {}
        for model in SIM_MODELS + ("closed_form",):
            cur = resonance[name]["models"][model]
            front, rear = np.asarray(cur["all_acc_front"]), np.asarray(cur["all_acc_rear"])
            ratio = rear / front
            rear_worse = ratio > 1.0
            if rear_worse.all():
                verdict = "holds"
            elif not rear_worse.any():
                verdict = "fails"
            else:
                verdict = "depends on speed"
            c1[model] = {
                "verdict": verdict, "ratio_min": float(ratio.min()), "ratio_max": float(ratio.max()),
                "v_ratio_min": float(speeds[int(np.argmin(ratio))]), "v_ratio_max": float(speeds[int(np.argmax(ratio))]),
                "front_worse_bands": _bands(speeds, ~rear_worse),
                "deflection_ratio_min": float(np.min(np.asarray(cur["all_net_rear_cm"]) / np.asarray(cur["all_net_front_cm"]))),
                "deflection_ratio_max": float(np.max(np.asarray(cur["all_net_rear_cm"]) / np.asarray(cur["all_net_front_cm"]))),
                "ratio": ratio.tolist(),
            }
            worst = np.maximum(front, rear)
            drops = [[float(speeds[i]), float(speeds[i + 1])] for i in range(len(speeds) - 1)
                     if worst[i + 1] < worst[i] * (1 - 1e-9)]
            # The largest comfort gain from driving faster: 1 - min_{u > v} J(u) / J(v) over v.
            gain, v_from, v_to = 0.0, None, None
            for i in range(len(speeds) - 1):
                j = i + 1 + int(np.argmin(worst[i + 1 :]))
                g = 1.0 - worst[j] / worst[i]
                if g > gain:
                    gain, v_from, v_to = float(g), float(speeds[i]), float(speeds[j])
            below = worst <= threshold
            limit = None
            if below[0]:
                first_bad = np.flatnonzero(~below)
                limit = float(speeds[first_bad[0] - 1]) if first_bad.size else float(speeds[-1])
            c2[model] = {
                "verdict": "holds" if gain <= settings.tolerance else "fails",
                "monotone": not drops,
                "largest_gain_from_faster": gain, "gain_from": v_from, "gain_to": v_to,
                "argmax": float(speeds[int(np.argmax(worst))]),
                "max": float(worst.max()),
                "min": float(worst.min()),
                "v_min": float(speeds[0]), "v_max": float(speeds[-1]),
                "at_v_min": float(worst[0]), "at_v_max": float(worst[-1]),
                "falling_intervals": _merge(drops),
                "comfort_limit_speed": limit,
                "worst": worst.tolist(),
            }
        out["c1"][name] = c1
        out["c2"][name] = c2

        c3 = {}
        rows = groups[name]["rows"]
        for model in SIM_MODELS:
            per_speed = {}
            for v in pv["speeds"]["values"]:
                J = {r["group"]: r["worst_acc"] for r in rows if r["model"] == model and r["v"] == v}
                best = min(J, key=J.get)
                worstg = max(J, key=J.get)
                spread = J[worstg] / J[best] - 1.0
                # Groups within the tolerance of each other are a tie: no ratio is better there.
                outcome = "tie" if spread <= settings.tolerance else ("holds" if best == "high" else "fails")
                per_speed[str(v)] = {"J": J, "best": best, "worst": worstg, "spread": spread, "outcome": outcome}
            at6 = per_speed[str(pv["table6"]["v"])]
            speeds_high_best = [float(v) for v, d in per_speed.items() if d["outcome"] == "holds"]
            outcomes = {d["outcome"] for d in per_speed.values()}
            if outcomes == {"tie"}:
                overall = "no difference"
            elif "fails" not in outcomes:
                overall = "holds"
            elif "holds" not in outcomes:
                overall = "fails"
            else:
                overall = "depends on speed"
            opt = design[name].get(model)
            c3[model] = {"verdict_table6_speed": {"tie": "no difference", "holds": "holds", "fails": "fails"}[at6["outcome"]],
                         "spread_table6_speed": at6["spread"],
                         "best_table6_speed": at6["best"], "verdict_all_speeds": overall, "per_speed": per_speed,
                         "speeds_high_best": speeds_high_best,
                         "design_optimum": opt and {k: opt[k] for k in opt if k.startswith("optimum")},
                         "nlp": [r for r in (nlp or {}).get("runs", []) if r["set"] == name and r["model"] == model]}
        out["c3"][name] = c3
    undamped = [c["verdict"] for d in out["c2"].values() for m, c in d.items() if m in ("paper", "halfcar")]
    damped_v = [c["verdict"] for d in out["c2"].values() for m, c in d.items() if m == "halfcar_damped"]
    out["c2_counts"] = {"undamped_fails": undamped.count("fails"), "undamped_cases": len(undamped),
                        "damped_fails": damped_v.count("fails"), "damped_cases": len(damped_v)}
    optima = [e[k] for d in design.values() for e in d.values() for k in e if k.startswith("optimum_") and e[k]]
    out["design_counts"] = {"optima": len(optima), "on_boundary": sum(o["on_boundary"] for o in optima)}
    return out


def _merge(intervals: list[list[float]]) -> list[list[float]]:
    merged: list[list[float]] = []
    for a, b in intervals:
        if merged and abs(merged[-1][1] - a) < 1e-12:
            merged[-1][1] = b
        else:
            merged.append([a, b])
    return merged
