"""The second edition's audit: every claim of the paper judged over the plausible range of what it
does not state, with the evidence computed in the same run.

Sections (each a JSON-ready dict of ``tables.json``):

``envelope``
    Eq. 11 solved in closed form on the cosine section (the exit-phase factor that makes the undamped
    whole-crossing peak jagged, its envelope over exit phases and the phase average), for
    Conclusion 2.
``critique``
    Eq. 16 substituted into Eq. 11: the residual force, the true particular solution, δ ≈ 2h.
``cases``
    Crossings of the three Table 6 groups at the paper's speeds on every road and model variant of
    the plausible range (fitted s and k with either section length, s ± a few per cent, the
    nominal what-if, damping ratio, pitch inertia, equal damping ratio per group, the other reading
    of the paper's geometry); ``plausible`` is decided by the printed tables' RMS on each road.
``claims``
    One row per quoted claim: the outcome of every case and the verdict by :func:`claim_verdict`.
``geometry``
    Plausibility flags: static sags of the Table 6 springs, overhangs, the NLP's sag-set ratio.
"""

from __future__ import annotations

import math

import numpy as np

from busopt.bus import Bus
from busopt.loads import unloading_accelerations

from .closed_form import paper_closed_form_condition, paper_omega
from .compute import bus_of, dampers_of, paper_model_frequency, road_of, spec_by_key
from .consistent import NAME as CONSISTENT
from .fit import FitSpec, verify
from .models import RoadParameters, damped, simulate_model, simulated_peaks
from .outcomes import case_outcomes, case_speeds, crossing, groups_outcome, trend
from .robustness import elasticity_section, map_cases, map_section
from .settings import StudySettings
from .values import paper_values, table_entries

__all__ = ["CLAIM_VERDICTS", "OUTCOMES", "audit_sections", "claim_verdict", "eq11_exit_factor", "eq11_tail_envelope"]

#: Verdicts of a claim, strongest first.
CLAIM_VERDICTS = ("robust holds", "holds", "depends", "fails", "untestable")
#: Outcomes of one case; ``None`` = the case cannot judge the claim.
OUTCOMES = ("holds", "depends", "tie", "fails")
#: The case every claim is read on first: the fitted road, damped halfcar, the study's dampers.
REFERENCE = "fit | halfcar, damped"


def claim_verdict(cases: list[dict], majority: float = 2 / 3) -> str:
    """The verdict of a claim from its cases (``{"outcome", "plausible", "reference"}``).

    ``robust holds``: it holds in every plausible case (at least two). ``holds``: it holds in the
    reference case(s) and in at least ``majority`` of the plausible cases, so that one case near a
    tolerance cannot decide it. ``fails``: it holds or depends in no plausible case. ``depends``:
    anything else. ``untestable``: no plausible case can judge it.
    """
    judged = [c for c in cases if c["plausible"] and c["outcome"] in OUTCOMES]
    if not judged:
        return "untestable"
    outcomes = [c["outcome"] for c in judged]
    if all(o == "holds" for o in outcomes) and len(outcomes) >= 2:
        return "robust holds"
    ref = [c for c in judged if c.get("reference")]
    if ref and all(c["outcome"] == "holds" for c in ref) and outcomes.count("holds") >= majority * len(outcomes):
        return "holds"
    if not any(o in ("holds", "depends") for o in outcomes):
        return "fails"
    return "depends"


# -- Eq. 11 in closed form --------------------------------------------------------------------------


def eq11_exit_factor(omega: float, section_length: float, v: float) -> float:
    """``|sin(ω Λ/(2v))|``: the share of its envelope the free vibration keeps after the front wheel
    leaves the section (Eq. 11 from rest, ``δ = A (cos Ωt − cos ωt)``, leaves with ``cos ΩΛ/v = 1``)."""
    return abs(math.sin(omega * section_length / (2.0 * v)))


def eq11_tail_envelope(omega: float, h: float, s: float, rho: float, v: float) -> float:
    """Envelope over exit phases of the rear axle's |acceleration| after the section [m/s²].

    Eq. 11 from rest on ``y = h cos Ωt``, ``Ω = 2πv/s``: ``δ_A = A (cos Ωt − cos ωt)``,
    ``A = h Ω²/(ω² − Ω²)``; the free vibration after the section has amplitude
    ``2|A| |sin(ωΛ/2v)|`` and the rear acceleration ``ρ ω²`` times that (Eq. 13, ``ρ = δ_B/δ_A``).
    """
    Om = 2.0 * math.pi * v / s
    return 2.0 * rho * omega**2 * h * Om**2 / abs(omega**2 - Om**2)


def envelope_section(bus: Bus, sets: dict, resonance: dict, settings: StudySettings) -> dict:
    """Conclusion 2 on the envelope: Eq. 11's exit-phase factor, envelope and phase average."""
    pv = paper_values()
    speeds = np.asarray(resonance["fit"]["speeds"])
    rho = bus.cg_to_front_axle / bus.cg_to_rear_axle
    out = {}
    for name in ("nominal", "fit"):
        ps = sets[name]
        w = paper_omega(ps["k"], bus.mass, bus.cg_to_front_axle, bus.cg_to_rear_axle)
        lam = ps["s"] * ps["periods"]
        env = [eq11_tail_envelope(w, ps["h"], ps["s"], rho, float(v)) for v in speeds]
        # The closed form costs nothing: a fine speed grid for the figure, whatever the sweep's step.
        fine = np.linspace(speeds[0], speeds[-1], 721)
        env_fine = [eq11_tail_envelope(w, ps["h"], ps["s"], rho, float(v)) for v in fine]
        factor = [eq11_exit_factor(w, lam, float(v)) for v in speeds]
        raw = np.maximum(resonance[name]["models"]["paper"]["all_acc_front"], resonance[name]["models"]["paper"]["all_acc_rear"])
        v_res = w * ps["s"] / (2 * math.pi)
        at = {str(v): eq11_tail_envelope(w, ps["h"], ps["s"], rho, v) for v in pv["speeds"]["values"]}
        out[name] = {
            "omega": w, "v_resonance": v_res, "section_length": lam,
            "envelope": env, "phase_average": [2 / math.pi * e for e in env], "exit_factor": factor,
            "fine_speeds": fine.tolist(), "fine_envelope": env_fine,
            "tail_estimate": [e * fa for e, fa in zip(env, factor)], "raw_worst": raw.tolist(),
            # One exit-phase cycle in speed: ω Λ/v changes by 2π (the period of the jagged curve).
            "exit_cycle_dv_at_10": 2 * math.pi * 10.0**2 / (w * lam),
            "envelope_at_paper_speeds": at,
            "envelope_rising_at_paper_speeds": bool(np.all(np.diff(list(at.values())) > 0)),
        }
    return {"speeds": speeds.tolist(), "rho": rho, "sets": out}


# -- the central critique -------------------------------------------------------------------------------


def critique_section(bus: Bus, sets: dict, comparison: dict, settings: StudySettings) -> dict:
    """Eq. 16 put into Eq. 11 on the fitted set: residual force, true particular solution, δ ≈ 2h."""
    pv = paper_values()
    ps = sets["fit"]
    b, c, m, k, h, s = bus.cg_to_front_axle, bus.cg_to_rear_axle, bus.mass, ps["k"], ps["h"], ps["s"]
    L = b + c
    w = paper_omega(k, m, b, c)
    rows = []
    for v in pv["speeds"]["values"]:
        x = np.linspace(0.0, L, 4001)
        r = paper_closed_form_condition("I", x, h=h, s=s, k=k, mass=m, b=b, c=c, v=v,
                                        section_length=ps["s"] * ps["periods"], condition_iii_clock=ps["clock"])
        spring = k * L * np.asarray(r.net_front)
        residual = spring + m * (b * b + c * c) / L * np.asarray(r.acc_front)
        Om = 2 * math.pi * v / s
        A = h * Om**2 / (w**2 - Om**2)
        t = x / v
        delta_true = A * (np.cos(Om * t) - np.cos(w * t))
        cmp = next(row for row in comparison["fit"]["rows"] if row["v"] == v and row["condition"] == "I")
        rows.append({
            "v": v, "Omega": Om, "max_residual_kN": float(np.abs(residual).max() / 1e3),
            "max_spring_kN": float(np.abs(spring).max() / 1e3),
            "particular_gain": w**2 / (w**2 - Om**2),
            "closed_form_net_front_cm": float(100 * np.abs(r.net_front).max()),
            "eq11_net_front_cm": float(100 * np.abs(delta_true).max()),
            "ode_net_front_cm": cmp["paper"]["net_front_cm"],
            "printed_net_front_cm": cmp["printed"]["net_front_cm"],
        })
    return {"set": "fit", "omega": w, "two_h_cm": 200 * h, "rows": rows}


def profile_section(bus: Bus, fits: dict, settings: StudySettings) -> dict:
    """The fit's RMS profile over s (best k of the grid at each s) and Eq. 11's resonance speed there.

    From the headline spec's (s, k) grid of the run (no new evaluation): the wavelengths whose best
    RMS is within ``plausible_rms_factor`` of the fit's, the resonance speeds ``ω(k) s/2π`` they imply,
    and the grid point whose resonance is nearest the paper's 8 m/s with its RMS.
    """
    head = spec_by_key(fits, fits["headline"])
    s_axis, k_axis = np.asarray(head["grid"]["s"]), np.asarray(head["grid"]["k"])
    rms = np.asarray(head["grid"]["rms_reachable"])
    j = np.argmin(rms, axis=1)
    prof = rms[np.arange(s_axis.size), j]
    kbest = k_axis[j]
    v_res = np.array([paper_omega(k, bus.mass, bus.cg_to_front_axle, bus.cg_to_rear_axle) * s / (2 * math.pi)
                      for s, k in zip(s_axis, kbest)])
    ok = prof <= settings.plausible_rms_factor * head["fit_reachable"]["rms"]
    claim = paper_values()["resonance_claim"]["v"]
    i8 = int(np.argmin(np.abs(v_res - claim)))
    return {"s": s_axis.tolist(), "k_best": kbest.tolist(), "k_best_kN": (kbest / 1e3).tolist(), "rms": prof.tolist(), "v_resonance": v_res.tolist(),
            "plausible": ok.tolist(),
            "plausible_s": [float(s_axis[ok].min()), float(s_axis[ok].max())] if ok.any() else None,
            "plausible_v_resonance": [float(v_res[ok].min()), float(v_res[ok].max())] if ok.any() else None,
            "nearest_8": {"s": float(s_axis[i8]), "k_kN": float(kbest[i8] / 1e3), "v_resonance": float(v_res[i8]),
                          "rms": float(prof[i8])}}


def derivation_section(bus: Bus, sets: dict) -> dict:
    """Eq. 11 derived from the paper's own Eqs. 8–10 and 13: the forcing it should have.

    With ``δ_B = (b/c) δ_A`` (Eq. 10), ``u_B = δ_B + y_B`` (Eq. 13) and ``u_G = (c u_A + b u_B)/L``
    (Eq. 8), Eq. 9 gives ``m (b² + c²)/L δ̈_A + k L δ_A = −m c (c ÿ_A + b ÿ_B)/L``; the printed
    Eq. 11 has ``−m (b² + c²)/L ÿ_A``. Same ω, different forcing: in condition I (``ÿ_B = 0``) the
    printed forcing is ``(b² + c²)/c²`` times the consistent one; in condition II, with
    ``ÿ_B(t) = ÿ_A(t − L/v)``, the ratio of amplitudes is ``(b² + c²)/(c |c + b e^{−iκL}|)``,
    ``κ = 2π/s``: independent of speed.
    """
    b, c = bus.cg_to_front_axle, bus.cg_to_rear_axle
    L = b + c
    out = {"ratio_condition_I": (b * b + c * c) / (c * c), "sets": {}}
    for name in ("nominal", "fit"):
        kl = 2 * math.pi * L / sets[name]["s"]
        mod = abs(c + b * complex(math.cos(kl), -math.sin(kl)))
        out["sets"][name] = {"kappa_L": kl, "ratio_condition_II": (b * b + c * c) / (c * mod)}
    return out


def consistent_section(bus: Bus, sets: dict, settings: StudySettings) -> dict:
    """The printed Eq. 11 beside the consistent one (:mod:`.consistent`), same road, same crossings.

    Per set (nominal what-if, fitted) and paper speed: both models' peaks per road condition and
    their ratio printed/consistent; the speed of the largest condition II net displacement over the
    study's sweep for both (their common ω puts the resonance at the same speed).
    """
    pv = paper_values()
    qs = ("net_front_cm", "net_rear_cm", "absacc_front", "absacc_rear")
    out = {}
    for name in ("nominal", "fit"):
        ps = sets[name]
        road = road_of(ps)
        b = bus_of(bus, ps["k"], ps["k"])
        rows = []
        for v in pv["speeds"]["values"]:
            pk = {m: simulated_peaks(simulate_model(m, b, road, v, options=settings.options), road) for m in ("paper", CONSISTENT)}
            for cond in ("I", "II", "III"):
                rows.append({"v": v, "condition": cond, "printed": {q: pk["paper"][cond][q] for q in qs},
                             "consistent": {q: pk[CONSISTENT][cond][q] for q in qs},
                             "ratio": {q: pk["paper"][cond][q] / pk[CONSISTENT][cond][q] for q in qs}})
        sweep = {}
        for m in ("paper", CONSISTENT):
            net = [max(simulated_peaks(simulate_model(m, b, road, float(v), options=settings.options), road, windows=("II",))
                       ["II"][q] for q in ("net_front_cm", "net_rear_cm")) for v in settings.sweep]
            sweep[m] = {"II_net_cm": net, "argmax_II_net": float(settings.sweep[int(np.argmax(net))])}
        out[name] = {"rows": rows, "omega": paper_model_frequency(b), "sweep": sweep}
    return {"sets": out, "speeds": list(settings.sweep), "models": {"printed": "paper", "consistent": CONSISTENT}}


def consistent_changes(claims: dict) -> list[dict]:
    """Per claim and road: the outcome under the printed Eq. 11 and under the consistent one."""
    out = []
    for c in claims["claims"]:
        by = {r["case"]: r["outcome"] for r in c["cases"]}
        for key, outcome in by.items():
            road, _, variant = key.partition(" | ")
            if variant != "paper ODE (Eq. 11)":
                continue
            other = by.get(f"{road} | Eq. 11, consistent forcing")
            out.append({"claim": c["id"], "road": road, "printed": outcome, "consistent": other,
                        "changed": other != outcome})
    return out


def seats_section(bus: Bus, sets: dict, settings: StudySettings) -> dict:
    """ISO 2631-1 a_w, VDV and MTVV at every seat row, damped halfcar on the fitted road, medium springs.

    busopt's seat selection (:func:`busopt.seats.comfort_report`): its default rows from the front to
    the rear end of the body, the whole crossing with the study's tail, at the paper's speeds. Returns
    one row per speed and seat row and, per metric, whether the rear third of the rows is worse than
    the front third (busopt's rule, :func:`busopt.comfort.seat_verdict`) at every speed (``holds``),
    at none (``fails``) or at some (``depends``).
    """
    from busopt.seats import comfort_report

    pv = paper_values()
    c_front, c_rear = dampers_of(bus, settings)
    b = bus_of(bus, bus.k_front, bus.k_rear).replace(c_front=c_front, c_rear=c_rear)
    report = comfort_report(b, road_of(sets["fit"]).route(), pv["speeds"]["values"], model="halfcar", tail=settings.tail,
                            options=settings.options)
    rows = [{"v": run.speed, "seat": name, "x_seat": s["x_seat"], "a_w": s["all"]["weighted_rms"], "vdv": s["all"]["vdv"],
             "mtvv": s["all"]["mtvv"], "peak_weighted": s["all"]["peak_weighted_acceleration"],
             "peak": s["all"]["peak_acceleration"]} for run in report.runs for name, s in run.seats.items()]
    verdict = report.rear_seats
    rear_worse = {}
    for key, metric in (("a_w", "weighted_rms"), ("vdv", "vdv"), ("mtvv", "mtvv")):
        flags = [e[metric]["verdict"] for e in verdict["per_speed"]]
        rear_worse[key] = ("holds" if all(f == "holds" for f in flags)
                           else "fails" if not any(f == "holds" for f in flags) else "depends")
    ratios = {key: [e[metric]["ratio"] for e in verdict["per_speed"]]
              for key, metric in (("a_w", "weighted_rms"), ("vdv", "vdv"), ("mtvv", "mtvv"))}
    return {"seats": list(report.seat_rows["positions"]), "names": list(report.seat_rows["names"]),
            "pitch": report.seat_rows["pitch"], "front_rows": verdict["front_rows"], "rear_rows": verdict["rear_rows"],
            "rows": rows, "rear_worse": rear_worse, "rear_over_front": ratios, "speeds": list(pv["speeds"]["values"]),
            "units": {"x_seat": "m", "a_w": "m/s^2", "vdv": "m/s^1.75", "mtvv": "m/s^2", "peak_weighted": "m/s^2",
                      "peak": "m/s^2"}}


# -- cases: crossings over the plausible range -------------------------------------------------------


def _roads(bus: Bus, sets: dict, fits: dict, settings: StudySettings) -> dict:
    """Road variants: fitted, the other section length, nominal (the wavelength is varied on the
    verdict map, :mod:`.robustness`).

    Each with the printed tables' RMS under the headline reading (reachable cells) and whether it is
    plausible (RMS within ``settings.plausible_rms_factor`` of the fit's).
    """
    head = spec_by_key(fits, fits["headline"])
    fit = sets["fit"]
    reach = set(head["fit_reachable"]["cells"])
    entries = [e for e in table_entries() if e.key in reach]
    other_p = next(p for p in (2, 4) if p != fit["periods"])
    variants = {
        "fit": (fit["s"], fit["k"], fit["periods"], "fitted s, k and section length"),
        f"fit P={other_p}": (fit["s"], fit["k"], other_p, f"fitted s, k; {other_p} waves"),
        "nominal": (sets["nominal"]["s"], sets["nominal"]["k"], sets["nominal"]["periods"], "what-if: s chosen to resonate at 8 m/s"),
    }
    out = {}
    for key, (s, k, P, label) in variants.items():
        spec = FitSpec("closed_form", head["spec"]["reading"], P, head["spec"]["clock"] or "absolute")
        values = verify(spec, bus, settings.h, s, k, entries)
        rms = float(np.sqrt(np.mean([((values[e.key] - e.value) / e.value) ** 2 for e in entries])))
        out[key] = {"s": s, "k": k, "k_kN": k / 1e3, "periods": P, "label": label, "rms": rms,
                    "plausible": bool(rms <= settings.plausible_rms_factor * head["fit_reachable"]["rms"])}
    return out


def _variants(bus: Bus, settings: StudySettings) -> list[tuple]:
    """(label, model, bus, damping) of the model variants; damping ``None`` (undamped), a fixed pair
    [N s/m], or a damping ratio applied per group (``("zeta", ζ)``). The damped halfcar's other
    damping ratios, pitch inertias and geometry reading are rows of the verdict map
    (:mod:`.robustness`), not cases here."""
    alt = bus.replace(cg_to_front_axle=bus.cg_to_rear_axle, cg_to_rear_axle=bus.cg_to_front_axle)
    fixed = dampers_of(bus, settings)
    out = [("paper ODE (Eq. 11)", "paper", bus, None), ("Eq. 11, consistent forcing", CONSISTENT, bus, None),
           ("halfcar, undamped", "halfcar", bus, None), ("halfcar, damped", "halfcar_damped", bus, fixed)]
    extra = [("halfcar, damped, equal ζ per group", "halfcar_damped", bus, ("zeta", settings.zeta)),
             ("paper ODE, front wheel 1/3 from the CG", "paper", alt, None)]
    return out, extra


def cases_section(bus: Bus, sets: dict, fits: dict, settings: StudySettings, progress) -> dict:
    """Crossings of the Table 6 groups at the paper's speeds for every road x model variant.

    Long because it lays out the whole grid of cases (roads x variants x groups x speeds) in one
    loop that reads top to bottom.
    """
    pv = paper_values()
    roads = _roads(bus, sets, fits, settings)
    base, extra = _variants(bus, settings)
    v6 = pv["table6"]["v"]
    speeds = list(pv["speeds"]["values"])
    near6 = [round(v6 - settings.speed_perturbation, 6), round(v6 + settings.speed_perturbation, 6)]
    plan = [(r, var) for r in roads for var in base] + [("fit", var) for var in extra]
    cases = []
    for road_key, (label, model, b, damping) in plan:
        rd = roads[road_key]
        road = RoadParameters(settings.h, rd["s"], rd["k"], rd["periods"])
        progress(f"audit: {label} on road {road_key}")
        near = near6 if road_key == "fit" else []
        groups = {g["group"]: {str(v): crossing(model, b, g["k_front"], g["k_rear"], road, v, damping, settings)
                               for v in case_speeds(g["group"], speeds, v6, near)} for g in pv["table6"]["groups"]}
        # Eq. 11's exit-phase cycles of each group at the Table 6 speed (an integer = leaves at rest).
        cycles = {}
        if model in ("paper", CONSISTENT):
            for g in pv["table6"]["groups"]:
                w = paper_model_frequency(bus_of(b, g["k_front"], g["k_rear"]))
                cycles[g["group"]] = w * rd["s"] * rd["periods"] / v6 / (2 * math.pi)
        cases.append({"key": f"{road_key} | {label}", "road": road_key, "variant": label, "model": model,
                      "b": b.cg_to_front_axle, "c": b.cg_to_rear_axle, "plausible": rd["plausible"],
                      "reference": f"{road_key} | {label}" == REFERENCE, "speeds": speeds + near, "groups": groups,
                      "exit_cycles_table6": cycles})
    return {"roads": roads, "cases": cases, "near_table6_speeds": near6}


# -- claims -------------------------------------------------------------------------------------------


def _envelope_cases(envelope: dict, cases: dict, pv: dict, settings: StudySettings) -> list[dict]:
    """Eq. 11's envelope as C2 cases (one per road of the envelope section)."""
    out = []
    for name, e in envelope["sets"].items():
        vals = list(e["envelope_at_paper_speeds"].values())
        out.append({"key": f"{name} | Eq. 11 envelope", "road": name, "plausible": cases["roads"][name]["plausible"],
                    "reference": False,
                    "c2": (trend(vals, settings.tolerance), {"worst": vals}),
                    "c2_similar": ("holds" if max(vals) / min(vals) <= settings.similar_factor else "fails",
                                   {"max_over_min": max(vals) / min(vals)})})
    return out


def claims_section(cases: dict, envelope: dict, loads: dict, bus: Bus, settings: StudySettings,
                   seats: dict | None = None, extra_cases: list | None = None) -> dict:
    """One row per quoted claim: every case's outcome and the verdict (:func:`claim_verdict`).

    ``extra_cases``: per-case records judged elsewhere (the verdict map's cells)."""
    pv = paper_values()
    per_case = []
    for case in cases["cases"]:
        oc = case_outcomes(case, settings, pv)
        per_case.append({"key": case["key"], "road": case["road"], "plausible": case["plausible"],
                         "reference": case["reference"], **oc})
        if case["road"] == "fit":
            for v in cases["near_table6_speeds"]:
                J = {g: d[str(v)]["worst"] for g, d in case["groups"].items()}
                o, sp = groups_outcome(J, settings.tolerance, "high", True)
                ol, _ = groups_outcome(J, settings.tolerance, "low", False)
                per_case.append({"key": f"{case['key']} | {v:g} m/s", "road": "fit", "plausible": case["plausible"],
                                 "reference": False, "c3": (o, {"J": J, "spread": sp}), "c3_low": (ol, {"J": J, "spread": sp})})
    per_case += _envelope_cases(envelope, cases, pv, settings)
    per_case += extra_cases or []
    a_min, a_max = pv["fig2"]["a_min"], pv["fig2"]["a_max"]
    takeoff = []
    for label, (b, c) in (("paper's b, c", (bus.cg_to_front_axle, bus.cg_to_rear_axle)),
                          ("front wheel 1/3 from the CG", (bus.cg_to_rear_axle, bus.cg_to_front_axle))):
        lift = unloading_accelerations(bus.mass, b, c, bus.cg_height)
        ok = not (a_min <= lift.front <= a_max or a_min <= lift.rear <= a_max)
        takeoff.append({"key": f"statics | {label}", "road": "statics", "plausible": True, "reference": label == "paper's b, c",
                        "takeoff": ("holds" if ok else "fails", {"front": lift.front, "rear": lift.rear})})
    per_case += takeoff
    # Conclusion 1 where passengers sit: the rearmost against the foremost seat, ISO metrics.
    for key, outcome in ((seats or {}).get("rear_worse") or {}).items():
        per_case.append({"key": f"fit | halfcar, damped | seats, ISO {key}", "road": "fit", "plausible": True,
                         "reference": False, "c1": (outcome, {"metric": key})})
    claims = []
    for cid, q in pv["claims"].items():
        rows = [{"case": c["key"], "outcome": c[cid][0], "plausible": c["plausible"], "reference": c["reference"],
                 "numbers": c[cid][1]} for c in per_case if cid in c and c[cid][0] is not None]
        counts = {o: sum(1 for r in rows if r["plausible"] and r["outcome"] == o) for o in OUTCOMES}
        ref = next((r for r in rows if r["reference"]), None)
        n = sum(counts.values())
        share = counts["holds"] / n if n else None
        spread = ref["numbers"].get("spread") if ref else None
        # Fragile: the share of holding cases near the majority the rule asks for, or the reference's
        # group spread within a factor of two of the tolerance (a finer grid or a quarter m/s flips it).
        fragile = bool((share is not None and 0 < share < 1 and abs(share - 2 / 3) <= 0.15)
                       or (spread is not None and settings.tolerance / 2 <= spread <= 2 * settings.tolerance))
        claims.append({"id": cid, "quote": q["quote"], "where": q["where"], "verdict": claim_verdict(rows),
                       "counts": counts, "n_plausible": n, "share_holding": share, "fragile": fragile,
                       "reference": ref, "cases": rows})
    return {"claims": claims, "verdicts": list(CLAIM_VERDICTS), "reference_case": REFERENCE}


# -- geometry ---------------------------------------------------------------------------------------


def geometry_section(bus: Bus, nlp: dict | None) -> dict:
    """Static sags of the Table 6 springs against busopt's sag range; overhangs; the NLP's ratio."""
    from busopt.optimize import OptimizeSettings

    pv = paper_values()
    g0 = 9.81
    m_front, m_rear = bus.static_axle_masses()
    sag_lo, sag_hi = OptimizeSettings().sag_bounds
    groups = [{"group": g["group"], "sag_front": m_front * g0 / g["k_front"], "sag_rear": m_rear * g0 / g["k_rear"]}
              for g in pv["table6"]["groups"]]
    load_ratio = m_rear / m_front
    runs = []
    for r in (nlp or {}).get("runs", []):
        if r["variant"] != "busopt limits":
            continue
        sag_active = any(a["name"].startswith("sag") for a in r["active"])
        runs.append({"set": r["set"], "model": r["model"], "ratio": r["ratio"], "sag_active": sag_active,
                     "ratio_over_load_ratio": r["ratio"] / load_ratio,
                     "sag_front": m_front * g0 / r["k_front"], "sag_rear": m_rear * g0 / r["k_rear"]})
    body = pv["bus"]["body_length"]
    return {"groups": groups, "sag_bounds": [sag_lo, sag_hi], "load_ratio": load_ratio, "g": g0,
            "sag_max": max(max(x["sag_front"], x["sag_rear"]) for x in groups),
            "sag_min": min(min(x["sag_front"], x["sag_rear"]) for x in groups),
            "wheelbase": bus.wheelbase, "body_length": body, "overhangs_total": body - bus.wheelbase,
            "nlp_sag_runs": runs}


def audit_sections(tables: dict, bus: Bus, settings: StudySettings, progress) -> dict:
    """Every audit section, from the study's earlier tables (``sets``, ``fits``, ``resonance`` ...)."""
    envelope = envelope_section(bus, tables["sets"], tables["resonance"], settings)
    cases = cases_section(bus, tables["sets"], tables["fits"], settings, progress)
    vmap = map_section(bus, tables["sets"], tables["fits"], settings, progress)
    progress("audit: ISO metrics per seat row")
    seats = seats_section(bus, tables["sets"], settings)
    progress("audit: Eq. 11 printed and consistent")
    claims = claims_section(cases, envelope, tables["loads"], bus, settings, seats, map_cases(vmap))
    return {
        "envelope": envelope,
        "critique": critique_section(bus, tables["sets"], tables["comparison"], settings),
        "derivation": derivation_section(bus, tables["sets"]),
        "consistent": {**consistent_section(bus, tables["sets"], settings), "changes": consistent_changes(claims)},
        "profile": profile_section(bus, tables["fits"], settings),
        "seats": seats,
        "cases": cases,
        "map": vmap,
        "elasticities": elasticity_section(bus, tables["sets"], settings, vmap),
        "claims": claims,
        "geometry": geometry_section(bus, tables.get("nlp")),
    }
