"""The paper study (``busopt study paper``): its building blocks against independent oracles, and its
fast run end to end (report numbers from tables.json, fitted parameters reproduce what they claim).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import shutil
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from busopt.bus import Bus
from busopt.plotting import MIN_DPI, MIN_WIDTH_PX
from busopt_studies.paper.closed_form import paper_closed_form, paper_closed_form_condition
from busopt.simulate import SolverOptions, crossing_inputs, plan_phases, simulate
from busopt_studies.paper import run_paper_study
from busopt_studies.paper.fit import FitSpec, SAMPLE_ROWS, fit, sample_function, symbolic_road_vector, verify
from busopt_studies.paper.models import RoadParameters, model_peaks, net_acceleration_series
from busopt_studies.paper.values import PAPER_VALUES_PATH, paper_values, table_entries
from tests.report_files import png_info, rendered_image_sizes

BUS = Bus.yutong_zk6105()
H = 0.03
PI = math.pi
# Exact trigonometry (see tests/test_paper_closed_form.py): omega = pi, kappa = pi/2, v = 3 m/s.
HAND = dict(s=4.0, k=20000.0 * PI**2 / 3.0, v=3.0, periods=4)


# -- the study's CasADi closed forms -------------------------------------------------------------------


def test_symbolic_closed_form_eq16_hand_values_at_quarter_wave():
    # n = 10 samples on [0, L = 9] puts sample 1 at x = 1 m = s/4: t = 1/3 s, omega t = pi/3,
    # kappa x = pi/2.  Eq. 16: delta_A = h [1 - cos(pi/2)] cos(pi/3) = h/2 = 1.5 cm,
    # delta_B = (b/c) delta_A = 3 cm; d2(delta_A)/dt2 = h [0 - 2 (3pi/2) pi (sqrt3/2) - pi^2/2]
    # = -h pi^2 (3 sqrt3 + 1)/2; the road's d2y_A/dt2 = -h (3pi/2)^2 cos(pi/2) = 0, so the absolute
    # front acceleration is the same; the rear wheel is on the flat, so its absolute acceleration is
    # (b/c) times the net one.
    fn = sample_function("closed_form", BUS, H, HAND["periods"], 10)
    Q = np.asarray(fn([HAND["s"], HAND["k"]], HAND["v"]))
    col = 1
    net_acc = -H * PI**2 * (3 * math.sqrt(3) + 1) / 2
    expected = {
        "net_front_cm": 1.5, "net_rear_cm": 3.0,
        "netacc_front": net_acc, "netacc_rear": 2 * net_acc,
        "absacc_front": net_acc, "absacc_rear": 2 * net_acc,
    }
    for name, value in expected.items():
        assert Q[SAMPLE_ROWS.index(name), col] == pytest.approx(value, rel=1e-12, abs=1e-15), name
    assert net_acc == pytest.approx(-0.917304, abs=1e-6)


@pytest.mark.parametrize("clock", ["absolute", "phase"])
def test_symbolic_closed_forms_equal_the_printed_evaluator(clock):
    s, k, v, P, n = 7.3, 183_000.0, 7.5, 4, 37
    Q = np.asarray(sample_function("closed_form", BUS, H, P, n, clock)([s, k], v))
    L, lam = BUS.wheelbase, P * s
    spans = {"I": (0.0, L), "II": (L, lam), "III": (lam, lam + L)}
    for j, (cond, (x0, x1)) in enumerate(spans.items()):
        r = paper_closed_form_condition(cond, np.linspace(x0, x1, n), h=H, s=s, k=k, mass=BUS.mass, b=6.0, c=3.0, v=v,
                                        section_length=lam, condition_iii_clock=clock)
        ref = np.vstack([100 * r.net_front, 100 * r.net_rear, r.net_acc_front, r.net_acc_rear, r.acc_front, r.acc_rear])
        np.testing.assert_allclose(Q[:, j * n : (j + 1) * n], ref, rtol=1e-11, atol=1e-12)


@pytest.mark.parametrize("s, periods", [(10.6, 2), (5.0, 4), (23.0, 2)])
def test_symbolic_road_vector_is_busopts_layout(s, periods):
    options = SolverOptions(sample_spacing=1e9, min_samples=11)
    _, road = crossing_inputs(plan_phases(RoadParameters(H, s, 1.0, periods).route(), BUS.wheelbase, 0.0, options))
    sym = np.asarray(ca.evalf(symbolic_road_vector(ca.DM(s), H, periods, BUS.wheelbase))).ravel()
    np.testing.assert_array_equal(sym, road)


# -- the ODE samples and their derivatives ---------------------------------------------------------------


def test_ode_samples_agree_with_simulate():
    s, k, v, n = 10.6, 150_000.0, 8.0, 201
    Q = np.asarray(sample_function("paper", BUS, H, 2, n)([s, k], v))
    road = RoadParameters(H, s, k, 2)
    peaks = model_peaks("paper", BUS, road, v)
    for j, cond in enumerate(("I", "II", "III")):
        for name in SAMPLE_ROWS:
            sampled = np.abs(Q[SAMPLE_ROWS.index(name), j * n : (j + 1) * n]).max()
            # The sampled maximum lies below the refined one by O(dx^2).
            assert sampled == pytest.approx(peaks[cond][name], rel=2e-3), (cond, name)
            assert sampled <= peaks[cond][name] * (1 + 1e-7)


def test_net_acceleration_is_second_derivative_of_deflection():
    road = RoadParameters(H, 10.6, 150_000.0, 2)
    res = simulate(BUS, road.route(), 6.0, model="halfcar", tail=0.0, options=SolverOptions(sample_spacing=0.01))
    net = net_acceleration_series(res, road, "rear_axle")
    for label in ("I", "II", "III"):
        m = res.phase == label
        t, d = res.t[m], res.points["rear_axle"].deflection_rate[m]
        fd = np.gradient(d, t)
        inner = slice(2, -2)
        np.testing.assert_allclose(net.acceleration[m][inner], fd[inner], atol=2e-3 * np.abs(fd).max())


def test_ode_sample_jacobian_against_central_differences():
    # casadi#4383: check the CVODES derivative path w.r.t. (s, k), which moves the phase boundaries.
    n = 21
    fn = sample_function("paper", BUS, H, 2, n)
    theta = ca.MX.sym("theta", 2)
    J = ca.Function("J", [theta], [ca.jacobian(ca.vec(fn(theta, 7.0)), theta)])
    x0 = np.array([11.0, 170_000.0])
    jac = np.asarray(J(x0))
    for i, step in enumerate((1e-4, 1.0)):
        dx = np.zeros(2)
        dx[i] = step
        fd = (np.asarray(fn(x0 + dx, 7.0)) - np.asarray(fn(x0 - dx, 7.0))).ravel(order="F") / (2 * step)
        np.testing.assert_allclose(jac[:, i], fd, rtol=1e-4, atol=1e-6 * np.abs(fd).max())


def test_fit_recovers_parameters_of_synthetic_tables():
    # Tables made by the printed closed forms themselves at known (s, k), fitted the way the study
    # fits the printed ones (coarse grid, local grids, IPOPT): the fit must find (s, k) again.
    from busopt_studies.paper.compute import fit_cells
    from busopt_studies.paper.fit import grid_scan
    from busopt_studies.paper.settings import StudySettings

    settings = StudySettings.for_run(False)
    s_true, k_true = 13.0, 240_000.0
    spec = FitSpec("closed_form", "net", 2)
    cells = [e for e in table_entries() if e.condition != "II"]
    model = verify(spec, BUS, H, s_true, k_true, cells)
    synthetic = [type(e)(e.table, e.condition, e.row, e.v, e.quantity, model[e.key]) for e in cells]
    bounds = {"s": (4.6, 40.0), "k": (2e4, 2e6)}
    n = 201
    scan = grid_scan("closed_form", BUS, H, 2, np.geomspace(*bounds["s"], 40), np.geomspace(*bounds["k"], 40),
                     [4.0, 6.0, 8.0, 10.0], n=n)
    result, _, _ = fit_cells(spec, BUS, dataclasses.replace(settings, seeds=3, local_grid=13),
                          synthetic, scan, bounds, n)
    assert result.s == pytest.approx(s_true, rel=2e-3)
    assert result.k == pytest.approx(k_true, rel=5e-3)
    assert result.rms < 1e-3


# -- the data file ------------------------------------------------------------------------------------


def test_paper_values_match_the_preset_bus():
    pv = paper_values()
    assert PAPER_VALUES_PATH.name == "paper_values.json"
    assert pv["bus"]["mass"] == BUS.mass
    assert pv["bus"]["wheelbase"] == BUS.wheelbase
    assert BUS.static_axle_masses()[1] / BUS.mass == pytest.approx(pv["bus"]["rear_axle_weight_share"])
    assert len(table_entries()) == 48
    medium = next(g for g in pv["table6"]["groups"] if g["group"] == "medium")
    assert (medium["k_front"], medium["k_rear"]) == (BUS.k_front, BUS.k_rear)


# -- the fast study end to end ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def fast_study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("paper_fast")
    messages = []
    tables = run_paper_study(folder, fast=True, progress=messages.append)
    return folder, tables, messages


def _numbers(obj, out):
    if isinstance(obj, bool) or obj is None:
        return out
    if isinstance(obj, (int, float)):
        out.append(float(obj))
    elif isinstance(obj, dict):
        for v in obj.values():
            _numbers(v, out)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            _numbers(v, out)
    return out


# References to the paper's own numbering are not numbers of the study.
_REFERENCES = re.compile(
    r"(Eqs?\.\s*\d+(?:\s*(?:,|–|-|and)\s*\d+)*"
    r"|Tables?\s*\d+(?:\s*(?:,|–|-|and)\s*\d+)*"
    r"|Figs?\.\s*\d+(?:\s*(?:,|–|-|and)\s*\d+)*"
    r"|§\s*\d+(?:\s*(?:–|-)\s*§?\s*\d+)*"
    r"|Conclusions?\s*\d+)"
)
_NUMBER = re.compile(r"(?<![\w.])(-?\d+(?:\.\d+)?)(?!\w)(?!\.\d)(\s*%)?")


def _report_numbers(text: str):
    text = re.sub(r"\]\([^)]*\)", "]", text)  # link targets (file names)
    text = re.sub(r"`[^`]*`", "", text)  # code spans: names, not numbers
    text = text.replace("−", "-")
    text = _REFERENCES.sub(" ", text)
    for match in _NUMBER.finditer(text):
        yield match.group(1), bool(match.group(2))


def test_every_report_number_comes_from_tables_json(fast_study):
    folder, tables, _ = fast_study
    values = _numbers(json.loads((folder / "tables.json").read_text()), [])
    formatted = {d: set() for d in range(5)}
    percent = {d: set() for d in range(5)}

    def fmt(x, d):
        text = f"{x:.{d}f}"
        return f"{0.0:.{d}f}" if float(text) == 0 else text

    for v in values:
        for d in range(5):
            formatted[d].add(fmt(v, d))
            percent[d].add(fmt(100 * v, d))
        formatted[0].add(f"{v:g}")
        formatted[min(4, len(f"{v:g}".partition(".")[2]))].add(f"{v:g}")
    text = (folder / "report.md").read_text()
    missing = []
    count = 0
    for token, is_percent in _report_numbers(text):
        count += 1
        d = len(token.split(".")[1]) if "." in token else 0
        pool = percent[d] if is_percent else formatted[d]
        if token not in pool:
            missing.append(token + ("%" if is_percent else ""))
    assert count > 500  # the check really reads the report
    assert not missing, f"numbers in report.md not found in tables.json: {sorted(set(missing))[:20]}"


def test_report_number_check_catches_a_typed_number(fast_study):
    folder, _, _ = fast_study
    values = set(_numbers(json.loads((folder / "tables.json").read_text()), []))
    assert 123.456 not in values
    tokens = [t for t, _ in _report_numbers("s = 123.456 m (Table 3, Eq. 16, Figs. 14–16, §2)")]
    assert tokens == ["123.456"]


def test_outputs_are_complete(fast_study):
    folder, tables, messages = fast_study
    assert tables == json.loads((folder / "tables.json").read_text())
    for name in tables["files"]:
        assert (folder / name).is_file(), name
    assert {"report.md", "report.html", "tables.json", "axle_loads.csv", "fit_specs.csv"} <= set(tables["files"])
    assert sum(name.endswith(".png") for name in tables["files"]) >= 10
    assert sum(name.endswith(".csv") for name in tables["files"]) >= 12
    html = (folder / "report.html").read_text()
    # report.html embeds its figures (tests/test_figures.py renders it in a browser).
    sources = re.findall(r'<img src="([^"]+)"', html)
    assert len(sources) >= 10 and all(src.startswith("data:image/png;base64,") for src in sources)
    assert html.startswith("<!DOCTYPE html>") and "http" not in re.sub(r'src="data:[^"]*"', "", html)
    md = (folder / "report.md").read_text()
    for heading in ("Answers first", "§2", "Tables 3–5", "resonance claim", "Table 6", "Conclusions audit", "NLP layer",
                    "Brute-force", "Audit details"):
        assert heading in md, heading
    assert messages and messages[-1].startswith("paper study done")


def test_paper_values_are_carried_unchanged(fast_study):
    _, tables, _ = fast_study
    assert tables["paper"]["tables_3_5"] == paper_values()["tables_3_5"]


def test_fitted_parameters_reproduce_the_cells_they_claim(fast_study):
    _, tables, _ = fast_study
    printed = {e.key: e.value for e in table_entries()}
    head = next(d for d in tables["fits"]["specs"] if d["spec"]["key"] == tables["fits"]["headline"])
    fitted = head["fit_reachable"]
    spec = head["spec"]
    assert spec["model"] == "closed_form"
    L = BUS.wheelbase
    lam = spec["periods"] * fitted["s"]
    spans = {"I": (0.0, L), "II": (L, lam), "III": (lam, lam + L)}
    acc = "net_acc" if spec["reading"] == "net" else "acc"
    residuals = []
    for key in fitted["cells"]:
        e = next(x for x in table_entries() if x.key == key)
        # Independent evaluation: the printed formulas on a much finer grid than the study's.
        r = paper_closed_form_condition(e.condition, np.linspace(*spans[e.condition], 40001), h=H, s=fitted["s"],
                                        k=fitted["k"], mass=BUS.mass, b=6.0, c=3.0, v=e.v, section_length=lam,
                                        condition_iii_clock=spec["clock"])
        side = "front" if "front" in e.quantity else "rear"
        series = 100 * getattr(r, f"net_{side}") if e.quantity.startswith("net") else getattr(r, f"{acc}_{side}")
        value = float(np.abs(series).max())
        rel = (value - printed[key]) / printed[key]
        assert rel == pytest.approx(fitted["residuals"][key], abs=1e-4), key
        residuals.append(rel)
    residuals = np.array(residuals)
    assert np.abs(residuals).max() <= fitted["max_abs"] + 1e-4
    assert np.sqrt(np.mean(residuals**2)) == pytest.approx(fitted["rms"], abs=1e-4)
    # Every cell left out is in a row with a cell no parameter choice reaches.
    bad_rows = {(c["table"], c["v"]) for c in head["cells"] if c["key"] in set(head["unreachable"])}
    assert all((c["table"], c["v"]) in bad_rows for c in head["cells"] if c["key"] in set(head["excluded"]))


def test_ode_fit_residuals_are_verified_by_simulation(fast_study):
    _, tables, _ = fast_study
    ode = next(d for d in tables["fits"]["specs"] if d["spec"]["key"] == tables["fits"]["best_ode"])
    fitted = ode["fit_reachable"]
    road = RoadParameters(H, fitted["s"], fitted["k"], ode["spec"]["periods"])
    bus = BUS.replace(k_front=fitted["k"], k_rear=fitted["k"])
    printed = {e.key: e for e in table_entries()}
    tight = SolverOptions(reltol=1e-12, abstol=1e-14, sample_spacing=0.01)
    by_speed = {}
    for key in fitted["cells"]:
        e = printed[key]
        if e.v not in by_speed:
            from busopt_studies.paper.models import simulated_peaks
            res = simulate(bus, road.route(), e.v, model="paper", tail=0.0, options=tight)
            by_speed[e.v] = simulated_peaks(res, road)
        col = {"net_front_cm": "net_front_cm", "net_rear_cm": "net_rear_cm"}.get(e.quantity) or (
            ("netacc_" if ode["spec"]["reading"] == "net" else "absacc_") + e.quantity.split("_")[1])
        value = by_speed[e.v][e.condition][col]
        assert (value - e.value) / e.value == pytest.approx(fitted["residuals"][key], abs=1e-5), key


def test_closed_form_condition_ii_cannot_make_table_4(fast_study):
    # The fitted closed forms give the same condition-II peaks at every speed (the printed Eq. 21
    # reduces to a constant amplitude), which is why Table 4 is out of their reach.
    _, tables, _ = fast_study
    rows = [r for r in tables["comparison"]["fit"]["rows"] if r["condition"] == "II"]
    values = [r["closed_form"]["net_front_cm"] for r in rows]
    assert max(values) == pytest.approx(min(values), rel=1e-9)


def test_nlp_optimum_is_no_worse_than_the_grid(fast_study):
    # The NLP layer solves the brute-force grid's own problem in the "box" variant.
    _, tables, _ = fast_study
    runs = [r for r in tables["nlp"]["runs"] if r["variant"] == "box" and r["success"]]
    assert runs
    for r in runs:
        assert r["nlp_over_grid"] <= 1 + tables["nlp"]["grid_check_tolerance"], r


def test_halfcar_modes_are_eigenfrequencies():
    from busopt_studies.paper.compute import modal_frequencies, paper_model_frequency

    w = modal_frequencies(BUS)
    b, c, k, m, I = 6.0, 3.0, 150_000.0, BUS.mass, BUS.pitch_inertia
    K = np.array([[2 * k, k * (b - c)], [k * (b - c), k * (b * b + c * c)]])
    for omega in w:
        assert np.linalg.det(K - omega**2 * np.diag([m, I])) == pytest.approx(0.0, abs=1e-6 * np.linalg.det(K))
    from busopt_studies.paper.closed_form import paper_omega

    assert paper_model_frequency(BUS) == pytest.approx(paper_omega(k, m, b, c), rel=1e-12)


@pytest.mark.slow
def test_full_study(tmp_path):
    tables = run_paper_study(tmp_path, fast=False)
    head = next(d for d in tables["fits"]["specs"] if d["spec"]["key"] == tables["fits"]["headline"])
    assert head["spec"]["model"] == "closed_form"
    assert head["fit_reachable"]["rms"] < 0.1
    assert all((tmp_path / name).is_file() for name in tables["files"])


# -- the audit: claims, verdict rules, Eq. 11 in closed form ---------------------------------------------


def _case(outcome, plausible=True, reference=False):
    return {"outcome": outcome, "plausible": plausible, "reference": reference}


def test_claim_verdict_rules():
    from busopt_studies.paper.audit import claim_verdict

    assert claim_verdict([_case("holds", reference=True), _case("holds")]) == "robust holds"
    # An implausible case does not count, either way.
    assert claim_verdict([_case("holds", reference=True), _case("holds"), _case("fails", plausible=False)]) == "robust holds"
    # One case cannot make a verdict robust.
    assert claim_verdict([_case("holds", reference=True)]) == "holds"
    # The reference holds and most cases do: holds; a minority: depends.
    assert claim_verdict([_case("holds", reference=True), _case("holds"), _case("tie")]) == "holds"
    assert claim_verdict([_case("holds", reference=True), _case("tie"), _case("fails")]) == "depends"
    # A tie is not a hold; nothing holding or depending is a failure.
    assert claim_verdict([_case("tie", reference=True), _case("tie")]) == "fails"
    assert claim_verdict([_case("fails", reference=True), _case("holds")]) == "depends"
    assert claim_verdict([_case("fails"), _case("fails")]) == "fails"
    assert claim_verdict([_case(None), _case("holds", plausible=False)]) == "untestable"


@pytest.mark.parametrize("v", [5.0, 7.0, 9.5])
def test_eq11_tail_is_envelope_times_exit_factor(v):
    # Independent of the study's crossings: Eq. 11 from rest solved by hand (delta = A (cos Wt - cos wt))
    # against CVODES; after the section the rear peak is rho w^2 2|A| |sin(w Lambda / 2v)|.
    from busopt_studies.paper.audit import eq11_exit_factor, eq11_tail_envelope
    from busopt_studies.paper.closed_form import paper_omega
    from busopt_studies.paper.models import simulated_peaks

    road = RoadParameters(H, 17.9, 290_000.0, 4)
    bus = BUS.replace(k_front=road.k, k_rear=road.k)
    res = simulate(bus, road.route(), v, model="paper", tail=40.0, options=SolverOptions(reltol=1e-11, abstol=1e-13))
    tail = simulated_peaks(res, road, windows=("tail",))["tail"]["absacc_rear"]
    w = paper_omega(road.k, BUS.mass, 6.0, 3.0)
    expected = eq11_tail_envelope(w, H, road.s, 2.0, v) * eq11_exit_factor(w, road.section_length, v)
    assert tail == pytest.approx(expected, rel=1e-5)


def test_claims_table_follows_the_robustness_rules(fast_study):
    from busopt_studies.paper.audit import CLAIM_VERDICTS, OUTCOMES, claim_verdict

    folder, tables, _ = fast_study
    claims = tables["audit"]["claims"]["claims"]
    assert [c["id"] for c in claims] == list(paper_values()["claims"])
    for c in claims:
        assert c["verdict"] in CLAIM_VERDICTS
        assert c["verdict"] == claim_verdict(c["cases"]), c["id"]
        plausible = [r for r in c["cases"] if r["plausible"]]
        assert all(r["outcome"] in OUTCOMES for r in c["cases"])
        assert c["n_plausible"] == len(plausible) == sum(c["counts"].values())
        if c["verdict"] == "robust holds":
            assert len(plausible) >= 2 and all(r["outcome"] == "holds" for r in plausible), c["id"]
        if c["verdict"] == "holds":
            assert c["reference"]["outcome"] == "holds"
    # Conclusion 3 is judged across section lengths, speeds near 6 m/s and equal damping ratios.
    c3 = next(c for c in claims if c["id"] == "c3")
    keys = " ".join(r["case"] for r in c3["cases"])
    assert "equal ζ" in keys and "5.75 m/s" in keys and "P=" in keys and "1/3 from the CG" in keys
    md = (folder / "report.md").read_text()
    answers = md.index("# Answers first")
    assert answers < md.index("# Findings") and answers < md.index("# §2")
    table = md[answers:md.index("# Findings")]
    for c in claims:
        assert f"**{c['verdict']}**" in table and c["quote"] in table


def test_eq16_does_not_solve_eq11(fast_study):
    # The residual of Eq. 16 in Eq. 11 is of the order of the spring force, and the true solution of
    # Eq. 11 (closed form, written in the study) equals CVODES: delta_A follows the road at low speed.
    _, tables, _ = fast_study
    rows = tables["audit"]["critique"]["rows"]
    for r in rows:
        assert r["max_residual_kN"] > 0.1 * r["max_spring_kN"]
        assert r["eq11_net_front_cm"] == pytest.approx(r["ode_net_front_cm"], rel=1e-4)
        assert r["closed_form_net_front_cm"] == pytest.approx(tables["audit"]["critique"]["two_h_cm"], rel=0.1)
    assert rows[0]["eq11_net_front_cm"] < 0.2 * rows[0]["closed_form_net_front_cm"]


# -- the consistent Eq. 11, verdict maps, elasticities, seat rows -------------------------------------------


@pytest.mark.parametrize("v", [4.0, 8.0])
def test_consistent_eq11_against_its_hand_solution(v):
    # Independent of the study: in condition I (rear wheel flat) the consistent forcing is c^2/(b^2 + c^2)
    # = 1/5 of the printed one, so every condition I net displacement and net acceleration, and the rear's
    # absolute acceleration (its wheel on the flat road), is exactly 5x smaller; in condition II the
    # rear wheel adds the same road delayed by L/v, so delta_A = a A (cos Wt - cos wt) + b' A (cos W(t - t0)
    # - cos w(t - t0)), a = c^2/(b^2 + c^2), b' = bc/(b^2 + c^2), A = h W^2/(w^2 - W^2).
    from busopt.models import MODELS
    from busopt_studies.paper.closed_form import paper_omega
    from busopt_studies.paper.models import simulate_model, simulated_peaks

    road = RoadParameters(H, 17.5, 290_000.0, 2)
    bus = BUS.replace(k_front=road.k, k_rear=road.k)
    options = SolverOptions(reltol=1e-11, abstol=1e-13, sample_spacing=0.01)
    printed = simulated_peaks(simulate_model("paper", bus, road, v, options=options), road)
    consistent = simulated_peaks(simulate_model("paper_consistent", bus, road, v, options=options), road)
    assert "paper_consistent" not in MODELS  # registered only while it runs: busopt's model list is unchanged
    for q in ("net_front_cm", "net_rear_cm", "netacc_front", "netacc_rear", "absacc_rear"):
        assert printed["I"][q] / consistent["I"][q] == pytest.approx(5.0, rel=1e-6), q
    # The front's absolute acceleration adds the road's own: not 5x.
    assert printed["I"]["absacc_front"] / consistent["I"]["absacc_front"] < 4.0
    w, Om = paper_omega(road.k, BUS.mass, 6.0, 3.0), 2 * PI * v / road.s
    A, t0 = H * Om**2 / (w**2 - Om**2), BUS.wheelbase / v
    t = np.linspace(t0, road.section_length / v, 200001)
    delta = (9 / 45) * A * (np.cos(Om * t) - np.cos(w * t)) + (18 / 45) * A * (np.cos(Om * (t - t0)) - np.cos(w * (t - t0)))
    assert consistent["II"]["net_front_cm"] == pytest.approx(100 * np.abs(delta).max(), rel=1e-6)


def test_plausible_span_interpolates_the_rms_profile():
    from busopt_studies.paper.robustness import plausible_span

    s = [10.0, 20.0, 40.0]
    # ln-linear between the points: the limit 0.06 is crossed halfway (in ln s) on either side.
    span = plausible_span(s, [0.09, 0.03, 0.09], 0.06)
    assert span == pytest.approx([10 * math.sqrt(2), 20 * math.sqrt(2)], rel=1e-12)
    assert plausible_span(s, [0.09, 0.08, 0.07], 0.06) is None
    assert plausible_span(s, [0.05, 0.03, 0.09], 0.06)[0] == 10.0  # open at the map's edge


def test_verdict_map_cells_are_claims_cases(fast_study):
    from busopt_studies.paper.audit import OUTCOMES

    _, tables, _ = fast_study
    m = tables["audit"]["map"]
    st = tables["settings"]
    assert len(m["cells"]) == len(m["rows"]) * len(m["wavelengths"])
    rows = set(m["rows"])
    assert {f"P={P} waves" for P in st["map_periods"]} <= rows and "front wheel 1/3 from the CG" in rows
    by_key = {}
    for c in tables["audit"]["claims"]["claims"]:
        for r in c["cases"]:
            by_key.setdefault(r["case"], {})[c["id"]] = r
    for cell in m["cells"]:
        # Plausible exactly when the printed tables' RMS on that road is within the limit.
        assert cell["plausible"] == (cell["rms"] <= m["rms_limit"])
        for cid, outcome in cell["outcomes"].items():
            assert outcome in OUTCOMES
            assert by_key[cell["key"]][cid]["outcome"] == outcome and by_key[cell["key"]][cid]["plausible"] == cell["plausible"]
    # The other geometry reading makes rear/front = c/b = 1/2 in the closed forms: the printed tables rule it out.
    assert not any(c["plausible"] for c in m["cells"] if c["row"] == "front wheel 1/3 from the CG")
    # The map's figures exist, one per conclusion.
    assert {"map_c1", "map_c2", "map_resonance", "map_c3"} <= set(tables["figures"])


def test_elasticities_are_backed(fast_study):
    _, tables, _ = fast_study
    el = tables["audit"]["elasticities"]
    chk = el["check"]
    # busopt's forward sensitivities against a central difference of two re-simulated crossings.
    assert chk["forward_sensitivity"] == pytest.approx(chk["central_difference"], rel=1e-3)
    for cid, k in el["keys"].items():
        for p, span in el["spans"].items():
            ch = k[p]["change_to_threshold"]
            if ch is not None and 1 + ch > 1e-3:  # (a change of -100 % is out of reach: p^e with p -> 0)
                # First order: the key number moves to its threshold under that change of the parameter.
                assert k["value"] * (1 + ch) ** k[p]["elasticity"] == pytest.approx(k["threshold"], rel=1e-9), (cid, p)
            assert k[p]["within_span"] == bool(span and ch is not None and span[0] <= ch <= span[1])
        assert k["first_order_robust"] == (not any(k[p]["within_span"] for p in el["spans"]))
    assert el["keys"]["resonance"]["s"]["elasticity"] == 1.0


def test_consistent_model_beside_the_printed_one(fast_study):
    _, tables, _ = fast_study
    a = tables["audit"]
    ratio_I = a["derivation"]["ratio_condition_I"]
    assert ratio_I == pytest.approx((6.0**2 + 3.0**2) / 3.0**2)
    for d in a["consistent"]["sets"].values():
        for r in d["rows"]:
            if r["condition"] == "I":
                for q in ("net_front_cm", "net_rear_cm", "absacc_rear"):  # the front's |a| adds the road's own
                    assert r["ratio"][q] == pytest.approx(ratio_I, rel=1e-4), q
    # The change table is read off the case table: printed and consistent Eq. 11 on the same road.
    claims = {c["id"]: {r["case"]: r["outcome"] for r in c["cases"]} for c in a["claims"]["claims"]}
    assert a["consistent"]["changes"]
    for ch in a["consistent"]["changes"]:
        assert ch["printed"] == claims[ch["claim"]][f"{ch['road']} | paper ODE (Eq. 11)"]
        assert ch["consistent"] == claims[ch["claim"]].get(f"{ch['road']} | Eq. 11, consistent forcing")


def test_seat_rows_follow_busopts_rule(fast_study):
    from busopt.comfort import VERDICT_MARGIN

    _, tables, _ = fast_study
    s = tables["audit"]["seats"]
    assert len(s["seats"]) >= 10 and s["seats"][0] < 0 < BUS.wheelbase < s["seats"][-1]
    assert len(s["rows"]) == len(s["seats"]) * len(s["speeds"])
    for key in ("a_w", "vdv", "mtvv"):
        field = {"a_w": "a_w", "vdv": "vdv", "mtvv": "mtvv"}[key]
        flags = []
        for v in s["speeds"]:
            val = {r["seat"]: r[field] for r in s["rows"] if r["v"] == v}
            ratio = np.mean([val[n] for n in s["rear_rows"]]) / np.mean([val[n] for n in s["front_rows"]])
            flags.append(ratio >= 1 + VERDICT_MARGIN)
        assert s["rear_worse"][key] == ("holds" if all(flags) else "fails" if not any(flags) else "depends")


# -- report.html stands alone in a real browser; every figure at the floor -------------------------------


def test_every_study_figure_is_at_least_the_floor(fast_study):
    """The study's PNGs at their saved size: >= MIN_WIDTH_PX wide, >= MIN_DPI, tagged by busopt."""
    folder, tables, _ = fast_study
    pngs = sorted(folder.glob("*.png"))
    assert len(pngs) >= 12 and {p.name for p in pngs} >= set(tables["figures"].values())
    for png in pngs:
        info = png_info(png)
        assert info["width"] >= MIN_WIDTH_PX and info["dpi"] >= MIN_DPI - 0.01, (png.name, info)
        assert info["text"].get("Software") == "busopt", png.name


def test_report_html_has_no_links_to_files(fast_study):
    folder, _, _ = fast_study
    html = (folder / "report.html").read_text()
    sources = re.findall(r'\bsrc="([^"]*)"', html)
    assert len(sources) >= 10
    assert all(src.startswith("data:image/png;base64,") for src in sources)
    assert not re.findall(r'\bhref="(?!#)([^"]*)"', html)


def test_report_html_moved_alone_renders_every_image(fast_study, tmp_path):
    folder, _, _ = fast_study
    alone = tmp_path / "elsewhere"
    alone.mkdir()
    shutil.copy(folder / "report.html", alone / "report.html")
    sizes = rendered_image_sizes(alone / "report.html", tmp_path / "profile")
    figures = json.loads((folder / "tables.json").read_text())["figures"]
    assert len(sizes) >= len(figures) >= 10
    assert all(w > 0 and h > 0 for w, h in sizes), sizes
    # Each embedded image is one of the study's PNGs at its full size.
    pngs = {(i["width"], i["height"]) for i in (png_info(folder / n) for n in figures.values())}
    assert set(sizes) <= pngs
