"""The answers-first part of the paper study's report and the audit's detail sections.

Every number is formatted from ``tables["audit"]`` (computed in the same run by
:mod:`busopt_studies.paper.audit`); nothing is computed here.
"""

from __future__ import annotations

from .document import Document

__all__ = ["answers_first", "audit_details"]

CLAIM_TITLES = {
    "c1": "Conclusion 1: rear seats are bumpier",
    "c2": "Conclusion 2: faster is worse",
    "c2_similar": "Conclusion 2: similar peaks at every speed",
    "resonance": "Resonance at 8 m/s in condition II",
    "c3": "Conclusion 3: a stiffer rear spring is better",
    "c3_low": "Conclusion 3: the low ratio is worst",
    "takeoff": "§2: take-off is hard to reach",
}
CLAIM_FIGURES = {"c1": ("map_c1", "conclusions"), "c2": ("map_c2", "envelope"), "c2_similar": ("map_c2", "envelope"),
                 "resonance": ("map_resonance", "resonance"), "c3": ("map_c3", "groups_fit"),
                 "c3_low": ("map_c3", "groups_fit"), "takeoff": ("axle_loads",)}
SET_NAMES = {"nominal": "nominal set (what-if)", "fit": "fitted set"}
PARAMETER_NAMES = {"s": "s", "zeta": "ζ", "pitch_inertia": "pitch inertia"}


def _f(x, d: int = 2) -> str:
    return "–" if x is None else f"{x:.{d}f}"


def _pct(x, d: int = 1) -> str:
    return f"{100 * x:.{d}f} %"


def _claim(tables: dict, cid: str) -> dict:
    return next(c for c in tables["audit"]["claims"]["claims"] if c["id"] == cid)


def _count_text(c: dict) -> str:
    n = c["counts"]
    return (f"holds in {n['holds']} of {c['n_plausible']} plausible cases ({n['depends']} depend, {n['tie']} ties, "
            f"{n['fails']} fail)")


def _key_number(tables: dict, c: dict) -> str:
    """The number that decides a claim, from the audit's stored values."""
    a = tables["audit"]
    ref = c["reference"]["numbers"] if c["reference"] else {}
    env = a["envelope"]["sets"]["fit"]
    if c["id"] == "c1":
        return f"rear/front peak ratio {_f(ref['ratio_min'])}–{_f(ref['ratio_max'])} (damped halfcar, fitted set)"
    if c["id"] == "c2":
        return ("Eq. 11 envelope " + " / ".join(_f(v) for v in env["envelope_at_paper_speeds"].values())
                + f" m/s² at the paper's speeds, rising up to its resonance at {_f(env['v_resonance'], 1)} m/s")
    if c["id"] == "c2_similar":
        return f"largest/smallest peak over the four speeds {_f(ref['max_over_min'])} (damped halfcar)"
    if c["id"] == "resonance":
        return (f"Eq. 11 resonates at {_f(env['v_resonance'], 1)} m/s on the fitted set; largest condition II peak at "
                f"{ref['largest_II_speed']:g} m/s (damped halfcar)")
    if c["id"] in ("c3", "c3_low"):
        J = ref["J"]
        return (f"low / medium / high {_f(J['low'], 3)} / {_f(J['medium'], 3)} / {_f(J['high'], 3)} m/s², spread "
                f"{_pct(ref['spread'])} against the {_pct(tables['settings']['tolerance'], 0)} tolerance")
    return f"lift-off at {_f(ref['front'])} (front) and {_f(ref['rear'])} m/s² (rear)"


def _elasticity_text(tables: dict, cid: str) -> str:
    """The key number's elasticity to s and the first-order change of s that would reach its threshold."""
    k = tables["audit"]["elasticities"]["keys"].get(cid)
    if not k:
        return ""
    return (f"; {k['what']} {_f(k['value'])} against {_f(k['threshold'])}: elasticity to s {_f(k['s']['elasticity'])}, "
            f"threshold {_reach(k['s']['change_to_threshold'])} in s"
            + ("" if k["first_order_robust"] else " (a plausible change of an unknown reaches it)"))


def _reach(change) -> str:
    """A first-order relative change to a threshold, or 'out of reach' beyond -90 % / +900 %."""
    if change is None or change <= -0.9 or change >= 9:
        return "out of first-order reach"
    return f"{_pct(change, 0)} away"


def _sentence(tables: dict, cid: str) -> str:
    """One plain sentence per conclusion."""
    c = _claim(tables, cid)
    v = c["verdict"]
    env = tables["audit"]["envelope"]["sets"]["fit"]
    words = {
        "c1": {"robust holds": "The rear is bumpier in every case tried.",
               "fails": "The front is bumpier in every case tried.",
               }.get(v, "Whether the rear is bumpier depends on speed and on the model: it is built into the paper's "
                        "one-degree model, but with pitch inertia and dampers the front is worse at some speeds."),
        "c2": ("Below the bus's resonance, driving faster does make the ride worse; the zig-zag of the undamped "
               f"curves is the phase at which the bus leaves the waves, not a comfort gain (resonance at "
               f"{_f(env['v_resonance'], 1)} m/s on the fitted set)."
               if v in ("robust holds", "holds") else f"Faster is not always worse ({v})."),
        "c2_similar": ("The peaks are not similar across speeds: they grow several-fold from 4 to 10 m/s."
                       if v == "fails" else f"Similar peaks at every speed: {v}."),
        "resonance": ("On the parameters that reproduce the printed tables nothing resonates at 8 m/s; only a road "
                      "chosen for it (the nominal what-if) does." if v == "fails" else f"Resonance at 8 m/s: {v}."),
        "c3": ("Which spring ratio is best depends on speed, damping and the unknowns: the groups differ by a few per "
               "cent, and the undamped verdicts turn on exact cancellations." if v == "depends"
               else f"A stiffer rear spring is better: {v}."),
        "c3_low": ("That the low ratio is worst depends on the case as much as the high ratio being best does."
                   if v == "depends" else f"The low ratio is worst: {v}."),
        "takeoff": "As the paper says, no wheel lifts off within its range of accelerations.",
    }
    return words[cid]


def answers_first(doc: Document, tables: dict) -> None:
    """The claims table and one plain sentence per conclusion, before any method."""
    a = tables["audit"]["claims"]
    doc.heading(1, "Answers first")
    doc.para(
        "Each claim of the paper, quoted, with a verdict over the plausible range of what the paper does not state "
        "(the verdict map: road wavelength over a span around the fitted one, each with its own best spring, and "
        "section lengths of 2 to 5 waves, plausible only where the printed tables allow them; damping ratio, pitch "
        "inertia and both readings of the paper's geometry; besides, equal damping per spring group, speeds near 6 m/s, "
        "the printed and the consistent Eq. 11). Verdicts: "
        "**robust holds** (every plausible case), **holds** (the reference case, the damped halfcar on the fitted set, "
        "and most cases), **depends**, **fails** (no case), **untestable**. Every verdict is counted from the case table "
        "and the verdict map further below, computed in this run; the elasticities (busopt's exact local derivatives) "
        "say how far the unknowns would have to move the reference case's key number to reach its threshold."
    )
    rows = []
    for c in a["claims"]:
        figs = ", ".join(f"`{tables['figures'][f]}`" for f in CLAIM_FIGURES[c["id"]] if f in tables["figures"])
        rows.append([f"{CLAIM_TITLES[c['id']]}: “{c['quote']}” ({c['where']})",
                     f"**{c['verdict']}**" + (" (fragile)" if c["fragile"] else ""),
                     _key_number(tables, c) + _elasticity_text(tables, c["id"]) + "; " + _count_text(c), figs])
    doc.table(["claim (quoted)", "verdict", "key number", "figure"], rows, "The paper's claims (tables.json: audit.claims)")
    doc.bullets([f"**{CLAIM_TITLES[c['id']]}.** {_sentence(tables, c['id'])}" for c in a["claims"]])
    fragile = [CLAIM_TITLES[c["id"]] for c in a["claims"] if c["fragile"]]
    st = tables["settings"]
    doc.para(
        "**Fragile verdicts** (the share of holding cases near the two-thirds the rule asks for, or the reference's "
        "spread between the groups within a factor of two of the tolerance): " + ("; ".join(fragile) or "none") + ". "
        f"{'This fast run fits only ' if st['fast'] else 'This run fits '}"
        + ", ".join(str(p) for p in sorted(set(st["periods"]))) + " wave(s) for the closed forms"
        + (" (the full run also fits the others): its fitted s, k and section length can differ from the full run's, "
           "which is why every verdict is counted over the verdict map (wavelengths and section lengths around "
           "the fit) rather than read on the fitted road alone." if st["fast"] else "; the fast run fits fewer, and its verdicts are counted over "
           "the same case table.")
    )


# -- details ------------------------------------------------------------------------------------------


def _section_envelope(doc: Document, tables: dict) -> None:
    e = tables["audit"]["envelope"]
    fit = e["sets"]["fit"]
    doc.heading(2, "Conclusion 2 on the envelope, not on the jagged undamped peak")
    doc.para(
        "Eq. 11 from rest on y = h cos Ωt, Ω = 2πv/s, is solved in closed form: δ_A = A (cos Ωt − cos ωt) with "
        "A = h Ω²/(ω² − Ω²). The bus leaves the section with cos(ΩΛ/v) = 1, so the free vibration after it has "
        "amplitude 2|A| |sin(ωΛ/2v)|: the exit-phase factor |sin(ωΛ/2v)| swings between 0 and 1 as the speed changes, "
        f"one full swing every {_f(fit['exit_cycle_dv_at_10'])} m/s near 10 m/s on the fitted set. That is the zig-zag of "
        "every undamped whole-crossing curve: a speed that lets the bus leave at rest looks comfortable, the next one "
        "does not. The envelope over exit phases of the vibration after the section, 2ρω²h Ω²/|ω² − Ω²| for the rear "
        "axle (ρ = b/c), and its phase average (2/π of it) are smooth and rise with speed up to the resonance at "
        f"{_f(fit['v_resonance'], 2)} m/s (fitted set; {_f(e['sets']['nominal']['v_resonance'], 2)} m/s on the nominal "
        "what-if). Above the resonance the forced response on the section can exceed it (the figure's right end). "
        "Conclusion 2 is judged on this envelope at the paper's speeds and on the damped halfcar, whose free vibration "
        "decays."
    )
    rows = [[name, f"{_f(d['omega'], 3)}", f"{_f(d['v_resonance'], 2)}", _f(d["section_length"], 1)]
            + [_f(x) for x in d["envelope_at_paper_speeds"].values()] for name, d in e["sets"].items()]
    doc.table(["set", "ω [rad/s]", "resonance [m/s]", "section [m]"]
              + [f"envelope at {float(v):g} m/s [m/s²]" for v in e["sets"]["fit"]["envelope_at_paper_speeds"]], rows,
              "Eq. 11's envelope of the rear peak after the section (audit.envelope)")
    if "envelope" in tables["figures"]:
        doc.figure(tables["figures"]["envelope"], "Undamped peak (jagged), its envelope and phase average, damped halfcar")


def _section_fragility(doc: Document, tables: dict) -> None:
    a = tables["audit"]
    c3 = _claim(tables, "c3")
    doc.heading(2, "Table 6 and Conclusion 3: why the verdicts are fragile")
    rows = []
    for case in a["cases"]["cases"]:
        if case["exit_cycles_table6"]:
            cyc = case["exit_cycles_table6"]
            rows.append([case["key"]] + [_f(cyc[g], 3) for g in ("low", "medium", "high")])
    doc.para(
        "In the paper's model the crossing's largest peak at 6 m/s is mostly the free vibration after the section, "
        "scaled by the exit-phase factor. Where ω·(section time)/2π is close to a whole number the bus leaves the "
        "section at rest and that group looks best for no physical reason:"
    )
    doc.table(["case", "low: ω Λ/(2π v)", "medium", "high"], rows, "Exit-phase cycles at the Table 6 speed (Eq. 11)")
    ref = c3["reference"]
    doc.para(
        f"In the damped halfcar on the fitted set the three groups lie {_pct(ref['numbers']['spread'])} apart against the "
        f"{_pct(tables['settings']['tolerance'], 0)} tolerance of 'no difference' (outcome '{ref['outcome']}'); the case "
        "table below repeats the comparison at speeds a quarter m/s either side and with the damping ratio equal in every "
        "group (fixed dampers make the softer groups more damped); the verdict map (fig_map_c3) over wavelengths, "
        f"section lengths, other damping ratios and pitch inertias, and both geometry readings. Conclusion 3 {_count_text(c3)}; the paper's other reading, the low ratio worst, "
        f"{_count_text(_claim(tables, 'c3_low'))}."
    )
    c3nom = next((r for r in c3["cases"] if r["case"] == "nominal | halfcar, damped"), None)
    if c3nom:
        J = c3nom["numbers"]["J"]
        best = min(J, key=J.get)
        doc.para(
            f"On the nominal what-if road the damped halfcar ranks the groups low / medium / high {_f(J['low'], 3)} / "
            f"{_f(J['medium'], 3)} / {_f(J['high'], 3)} m/s² at 6 m/s: the {best} ratio is best there "
            f"({_pct(c3nom['numbers']['spread'])} spread)" + (": the opposite of Conclusion 3." if best == "low" else ".")
        )
    geo = a["geometry"]
    for r in geo["nlp_sag_runs"]:
        if r["sag_active"] and abs(r["ratio_over_load_ratio"] - 1) <= 0.1:
            why = ("a sag bound is active and the two sags are nearly equal, which forces k_rear/k_front ≈ "
                   "F_rear/F_front: a static result of the sag bound, not a comfort result.")
        elif r["sag_active"]:
            why = "a sag bound is active, so statics set one spring; the ratio is not a comfort result alone."
        else:
            why = "no sag bound is active: within busopt's limits this ratio is a comfort result."
        doc.para(
            f"busopt's NLP under its limits returns k_rear/k_front = {_f(r['ratio'])} ({r['set']} set, {r['model']}; "
            f"static load ratio {_f(geo['load_ratio'])}, sags {_f(r['sag_front'], 3)} / {_f(r['sag_rear'], 3)} m): " + why
        )


def _section_critique(doc: Document, tables: dict) -> None:
    cr = tables["audit"]["critique"]
    doc.heading(2, "The central critique, shown")
    doc.para(
        "Eq. 11: k(b + c)(u_A − y_A) = −m (b² + c²)/(b + c) ü_A, i.e. ü_A + ω²(u_A − y_A) = 0. Eq. 16: u_A1 = h cos(2πx/s) "
        "+ h[1 − cos(2πx/s)] cos ωt. Substituted, the residual R = k(b + c)(u_A − y_A) + m (b² + c²)/(b + c) ü_A should "
        "vanish; it does not, because Eq. 16 takes the road y_A itself as the particular solution. The true particular "
        "solution is u_p = h ω²/(ω² − Ω²) cos Ωt, and from rest δ_A = h Ω²/(ω² − Ω²)(cos Ωt − cos ωt): a spring–mass "
        "follows the road at low speed, so δ is small, while the closed forms give δ ≈ 2h at every speed. Table 3's "
        "speed-independent front displacements are that fingerprint. Fitted set, condition I:"
    )
    rows = [[f"{r['v']:g}", _f(r["max_residual_kN"], 1), _f(r["max_spring_kN"], 1), _f(r["particular_gain"], 3),
             _f(r["closed_form_net_front_cm"]), _f(r["eq11_net_front_cm"]), _f(r["ode_net_front_cm"]),
             _f(r["printed_net_front_cm"])] for r in cr["rows"]]
    doc.table(["v [m/s]", "max |R| [kN]", "max spring force [kN]", "ω²/(ω² − Ω²)", "δ_A closed forms [cm]",
               "δ_A Eq. 11 exact [cm]", "δ_A CVODES [cm]", "δ_A printed [cm]"], rows,
              f"Eq. 16 in Eq. 11 (2h = {_f(cr['two_h_cm'], 1)} cm; audit.critique)")


def _section_derivation(doc: Document, tables: dict) -> None:
    d = tables["audit"]["derivation"]
    doc.heading(2, "Eq. 11 does not follow from the paper's own Eqs. 8–10 and 13")
    doc.para(
        "Eq. 10 gives δ_B = (b/c) δ_A, Eq. 13 u_B = δ_B + y_B, Eq. 8 u_G = (c u_A + b u_B)/(b + c). Put into Eq. 9, "
        "k δ_A + k δ_B = −m ü_G, with u_A = δ_A + y_A: m (b² + c²)/(b + c) δ̈_A + k (b + c) δ_A = −m c (c ÿ_A + b ÿ_B)/(b + c). "
        "The printed Eq. 11 is the same equation with the forcing −m (b² + c²)/(b + c) ÿ_A (it drops the road's "
        "acceleration from ü_G). The natural frequency ω, hence every resonance speed, is the same; the forcing is not. "
        f"In condition I (ÿ_B = 0) the printed forcing is (b² + c²)/c² = {_f(d['ratio_condition_I'])} times the consistent "
        "one, so every condition I net displacement and net acceleration of Eq. 11 is that factor too large; in the "
        "steady state of condition II the ratio is (b² + c²)/(c |c + b e^(−iκL)|), independent of speed: "
        + "; ".join(f"{_f(x['ratio_condition_II'])} on the {SET_NAMES[n]} (κL = {_f(x['kappa_L'], 3)} rad)"
                    for n, x in d["sets"].items())
        + ". busopt's `paper` model is the printed Eq. 11 solved properly, not the paper's physics solved properly; the "
        "next section simulates the consistent one beside it and reads off which outcomes change: ω and the "
        "rear/front net displacement ratio b/c do not, the amplitudes do, and with them the ranking of speeds and groups "
        "can."
    )


def _section_cases(doc: Document, tables: dict) -> None:
    a = tables["audit"]
    doc.heading(2, "Verdicts over the plausible range (the case table)")
    rows = [[k, r["label"], _f(r["s"]), _f(r["k_kN"], 0), str(r["periods"]), _pct(r["rms"]),
             "yes" if r["plausible"] else "no"] for k, r in a["cases"]["roads"].items()]
    doc.table(["road", "what", "s [m]", "k [kN/m]", "waves", "RMS against Tables 3–5", "plausible"], rows,
              f"Road variants; plausible = RMS at most {_f(tables['settings']['plausible_rms_factor'], 1)} times the fit's")
    ids = [c["id"] for c in a["claims"]["claims"]]
    by_case: dict = {}
    for c in a["claims"]["claims"]:
        for r in c["cases"]:
            by_case.setdefault(r["case"], {"plausible": r["plausible"]})[c["id"]] = r["outcome"]
    rows = [[k, "yes" if d["plausible"] else "no"] + [d.get(i, "–") for i in ids] for k, d in by_case.items()
            if not k.startswith("map |")]  # the map's cells: its figures below and tables.json audit.map
    doc.table(["case", "plausible"] + [CLAIM_TITLES[i].split(":")[0] + (" (" + i + ")") for i in ids], rows,
              "Outcome of every claim in every case but the verdict map's cells (– = the case cannot judge it; "
              "undamped raw peaks do not judge Conclusion 2)")


def _section_profile(doc: Document, tables: dict) -> None:
    pr = tables["audit"]["profile"]
    doc.heading(2, "The resonance claim over the wavelength the paper does not give")
    ps, pv = pr["plausible_s"], pr["plausible_v_resonance"]
    n8 = pr["nearest_8"]
    doc.para(
        "From the fit's own (s, k) grid: at each wavelength the best spring and its RMS against the printed tables. "
        + (f"Within {_f(tables['settings']['plausible_rms_factor'], 1)} times the fit's RMS, s runs over "
           f"{_f(ps[0], 1)}–{_f(ps[1], 1)} m, where Eq. 11 resonates at {_f(pv[0], 1)}–{_f(pv[1], 1)} m/s. " if ps else "")
        + f"The grid point resonating nearest 8 m/s is s = {_f(n8['s'], 2)} m, k = {_f(n8['k_kN'], 0)} kN/m "
        f"(resonance {_f(n8['v_resonance'], 2)} m/s) at RMS {_pct(n8['rms'])}: resonance at 8 m/s needs a road the "
        "printed tables do not support."
    )
    rows = [[_f(s, 2), _f(k, 0), _pct(r), _f(v, 1), "yes" if ok else "no"]
            for s, k, r, v, ok in zip(pr["s"], pr["k_best_kN"], pr["rms"], pr["v_resonance"], pr["plausible"])]
    doc.table(["s [m]", "best k [kN/m]", "RMS", "Eq. 11 resonance [m/s]", "plausible"], rows,
              "RMS profile over s (audit.profile, from the fit's grid)")


def _section_seats(doc: Document, tables: dict) -> None:
    s = tables["audit"]["seats"]
    doc.heading(2, "Comfort where passengers sit (ISO frequency-weighted metrics per seat row)")
    doc.para(
        "The conclusions above use unweighted peaks above the axles. Here busopt's seat selection (`busopt comfort`) "
        f"on the damped halfcar, fitted set, medium springs: {len(s['seats'])} seat rows {_f(s['pitch'])} m apart from "
        "the front to the rear end of the body, the whole crossing, frequency-weighted r.m.s. a_w, VDV and MTVV "
        "(`ISO 2631-1`, W_k). busopt's rule compares the rear third of the rows with the front third (worse by more "
        "than 5 % = holds): " + ", ".join(
            f"{k} {v} (rear/front " + " / ".join(_f(x) for x in s["rear_over_front"][k]) + " at "
            + " / ".join(f"{v_:g}" for v_ in s["speeds"]) + " m/s)" for k, v in s["rear_worse"].items()) + "."
    )
    speeds = s["speeds"]
    by = {(r["seat"], r["v"]): r for r in s["rows"]}
    rows = [[f"{x:g}"] + [_f(by[(n, v)][m], 3) for m in ("a_w", "vdv", "mtvv") for v in speeds]
            for n, x in zip(s["names"], s["seats"])]
    doc.table(["seat row [m behind the front axle]"] + [f"{m} at {v:g} m/s" for m in ("a_w [m/s²]", "VDV [m/s^1.75]", "MTVV [m/s²]")
                                                        for v in speeds], rows, "Per-seat-row `ISO 2631-1` metrics (audit.seats)")


def _section_consistent(doc: Document, tables: dict) -> None:
    c = tables["audit"]["consistent"]
    doc.heading(2, "The consistent Eq. 11 simulated beside the printed one")
    doc.para(
        "busopt's `paper` model with the forcing −m c (c ÿ_A + b ÿ_B)/(b + c) in place of the printed −m (b² + c²)/(b + c) ÿ_A "
        "(study model `paper_consistent`: the printed model's equations plus the forcing difference, one copy of the "
        "physics). Same ω, hence the same implied resonance speed ω s/(2π): "
        + "; ".join(f"{_f(d['omega'], 3)} rad/s on the {SET_NAMES[n]}" for n, d in c["sets"].items())
        + ". On a section of a few waves condition II is a transient, so the speed of its largest net displacement "
        "over the sweep can still move: " + "; ".join(
            f"{d['sweep']['paper']['argmax_II_net']:g} m/s printed, {d['sweep']['paper_consistent']['argmax_II_net']:g} m/s "
            f"consistent on the {SET_NAMES[n]}" for n, d in c["sets"].items())
        + ". The amplitudes differ: in condition I every net displacement and net acceleration of the printed model, "
        "and the rear's absolute acceleration (its wheel still on the flat road), is exactly the derived factor too "
        "large (the front's absolute acceleration adds the road's own and differs less); in conditions II and III the "
        "factor changes with speed. What changes for the conclusions is read "
        "off the case table in the last table below: the rear/front net displacement ratio stays b/c (Eq. 13), the "
        "ranking of the groups and the largest of the paper's four speeds can move. Outcomes that change: "
        + ("; ".join(f"{CLAIM_TITLES[r['claim']]} on road {r['road']} ({r['printed']} printed, {r['consistent']} consistent)"
                     for r in c["changes"] if r["changed"]) or "none") + "."
    )
    for name, d in c["sets"].items():
        rows = [[f"{r['v']:g}", r["condition"]] + [f"{_f(r['printed'][q])} / {_f(r['consistent'][q])} ({_f(r['ratio'][q])})"
                                                   for q in ("net_front_cm", "net_rear_cm", "absacc_front", "absacc_rear")]
                for r in d["rows"]]
        doc.table(["v [m/s]", "condition", "δ_A [cm]", "δ_B [cm]", "|a| front [m/s²]", "|a| rear [m/s²]"], rows,
                  f"printed / consistent (ratio), {SET_NAMES[name]} (audit.consistent)")
    rows = [[CLAIM_TITLES[r["claim"]], r["road"], r["printed"], r["consistent"] or "–", "yes" if r["changed"] else "no"]
            for r in c["changes"]]
    doc.table(["claim", "road", "printed Eq. 11", "consistent Eq. 11", "changed"], rows,
              "Which outcomes change with the consistent forcing (from the case table; Conclusion 2 is not judged on "
              "undamped raw peaks)")


def _section_map(doc: Document, tables: dict) -> None:
    a = tables["audit"]
    m, el = a["map"], a["elasticities"]
    doc.heading(2, "Verdict maps over the paper's unknowns, and elasticities")
    ps = m["plausible_s"]
    doc.para(
        f"The damped halfcar on {len(m['wavelengths'])} wavelengths from {_f(m['wavelengths'][0], 1)} to "
        f"{_f(m['wavelengths'][-1], 1)} m, each with the spring that fits the printed tables best on that road and section "
        "length (its RMS decides whether the road is plausible), times rows of 2–5 waves, the other damping ratios, "
        "pitch inertias and the reading \"front wheel 1/3 from the CG\" (whose closed forms give rear/front = 1/2, against "
        "the tables' 2: ruled out by the tables). "
        + (f"Plausible wavelengths on the map: {_f(ps[0], 1)}–{_f(ps[1], 1)} m. " if ps else "No wavelength of the map is plausible. ")
        + "Every cell is a case of the claims table. Odd wave counts are not the paper's 2n; they show whether the "
        "section length matters between its values."
    )
    for fid in ("map_c1", "map_c2", "map_resonance", "map_c3"):
        if fid in tables["figures"]:
            doc.figure(tables["figures"][fid], f"Verdict map ({fid.split('_', 1)[1]})")
    sp = el["spans"]
    doc.para(
        "Elasticities d ln(key number)/d ln(parameter) in the reference case (fitted road, damped halfcar), from busopt's "
        "forward sensitivities (`busopt.sensitivity.LocalModel`); 'to threshold' is the first-order relative change of the "
        "parameter that would bring the key number to its verdict's threshold, against the plausible span "
        + ", ".join(f"{PARAMETER_NAMES[p]} {_pct(v[0], 0)} to {_pct(v[1], 0)}" for p, v in sp.items() if v)
        + f". Check: {el['check']['what']} {_f(el['check']['forward_sensitivity'], 4)} by forward sensitivities, "
        f"{_f(el['check']['central_difference'], 4)} by a central difference of two crossings."
    )
    rows = []
    for cid, k in el["keys"].items():
        cells = []
        for p in ("s", "zeta", "pitch_inertia"):
            ch = k[p]["change_to_threshold"]
            cells.append(f"{_f(k[p]['elasticity'], 3)} / {_reach(ch)}")
        rows.append([CLAIM_TITLES[cid], k["what"], _f(k["value"], 3), _f(k["threshold"], 3)] + cells
                    + ["yes" if k["first_order_robust"] else "no"])
    doc.table(["claim", "key number", "value", "threshold"] + [f"{PARAMETER_NAMES[p]}: elasticity / to threshold"
                                                              for p in ("s", "zeta", "pitch_inertia")]
              + ["threshold outside every plausible span"], rows, "Elasticities of the key numbers (audit.elasticities)")


def _section_geometry(doc: Document, tables: dict) -> None:
    geo = tables["audit"]["geometry"]
    doc.heading(2, "Geometry plausibility")
    doc.bullets([
        f"Wheelbase {_f(geo['wheelbase'], 1)} m on a {_f(geo['body_length'], 1)} m body leaves {_f(geo['overhangs_total'], 1)} m "
        "for both overhangs together, 0.5 m a side in busopt's preset: front seats then sit over the front axle.",
        f"The Table 6 springs sag {_f(geo['sag_min'], 2)}–{_f(geo['sag_max'], 2)} m under the static axle loads, "
        f"against busopt's range for a real bus of {_f(geo['sag_bounds'][0], 2)}–{_f(geo['sag_bounds'][1], 2)} m.",
        "The paper also says the front wheel is \"1/3 from the center of gravity\": the case table runs that reading "
        "too (rows 'front wheel 1/3 from the CG'), where the paper's own model makes the front the bumpier end.",
    ])


def audit_details(doc: Document, tables: dict) -> None:
    """The audit's detail sections, after the method."""
    doc.heading(1, "Audit details")
    _section_envelope(doc, tables)
    _section_fragility(doc, tables)
    _section_critique(doc, tables)
    _section_derivation(doc, tables)
    _section_consistent(doc, tables)
    _section_cases(doc, tables)
    _section_map(doc, tables)
    _section_profile(doc, tables)
    _section_seats(doc, tables)
    _section_geometry(doc, tables)
