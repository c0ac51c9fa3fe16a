"""Ride comfort: metrics against closed forms, the in-model filter against its transfer function,
the criterion, labels, seat rows, the seat map and its outputs, and bad input.

Oracles: the ISO 8041-1 frequency response (``weighting_response``, itself checked against the ISO
tables in test_weighting.py), closed forms for sinusoids and bursts, and the unweighted crossing.
"""

import json
import math
import pickle

import numpy as np
import pytest

from busopt.bus import Bus, ParameterError
from busopt.comfort import (
    COMFORT_BANDS,
    ComfortCriterion,
    comfort_label,
    comfort_metrics,
    weighting_response,
)
from busopt.commands.comfort import write_comfort_outputs
from busopt.peaks import hermite_interpolate
from busopt.road import CosineSection, Hump, Route
from busopt.seats import comfort_report, default_seat_rows
from busopt.simulate import INTEGRAL_NAMES, PointSeries, SimulationResult, SolverOptions, simulate
from busopt.weighting import weighting_response as original_response

PAPER_BUS = Bus.yutong_zk6105()
CITY_BUS = Bus.city_bus_12m()
SECTION = Route.single(CosineSection(0.03, 10.6, 2), "cosine-section")


def test_weighting_response_is_re_exported():
    assert weighting_response is original_response


# -- steady-state sinusoids: the in-model filter has the ISO gain -----------------------------------


@pytest.mark.parametrize("f_hz", [0.7, 2.0, 5.0, 12.0])
def test_weighted_rms_of_a_steady_sinusoid_is_gain_times_rms(f_hz):
    """Long cosine road, damped bus: in phase II each axle accelerates as a pure sinusoid of
    frequency v/s; over whole periods a_w / a_rms = |Wk(f)| and int a_w^4 / T = (3/2) a_w^4."""
    v = 10.0
    s = v / f_hz
    periods = int(math.ceil(28.0 * f_hz))  # ~28 s of road
    route = Route.single(CosineSection(0.01, s, periods))
    # 60 samples a period: the Hermite interpolation of int a_w^4 (80 samples of its 4f content) to
    # the window ends is then good to ~1e-8
    res = simulate(CITY_BUS, route, v, tail=0.0, comfort=True, options=SolverOptions(sample_spacing=s / 60))
    t_end = (periods * s) / v  # the front wheel leaves the section
    t2 = t_end - 0.5
    n = math.floor((t2 - 15.0) * f_hz)  # whole periods after 15 s of transient (decay e^-25)
    t1 = t2 - n / f_hz
    gain = abs(weighting_response("Wk", f_hz))
    for name in ("front_axle", "rear_axle"):
        p = res.points[name]
        a, aw = p.acceleration, p.weighted_acceleration

        def mean(integral, integrand):
            lo, hi = (hermite_interpolate(res.t, integral, integrand, np.array([t])) for t in (t1, t2))
            return float((hi - lo)[0]) / (t2 - t1)

        a_ms = mean(p.a2_integral, a * a)
        aw_ms = mean(p.aw2_integral, aw * aw)
        aw4 = mean(p.aw4_integral, aw**4)
        # the README states 3e-8 for steady sinusoids: held to ten times that
        assert math.sqrt(aw_ms / a_ms) == pytest.approx(gain, rel=3e-7), name
        # VDV closed form: int (A sin)^4 = (3/8) A^4 T with A^2 = 2 a_w^2.
        assert aw4 == pytest.approx(1.5 * aw_ms**2, rel=3e-7), name


# -- metrics of a known signal (synthetic result, exact integrals) -----------------------------------


def _synthetic(t, aw, daw, integrals):
    """A one-phase SimulationResult whose front axle carries the given weighted signal."""
    zero = np.zeros_like(t)
    series = PointSeries(
        x_seat=0.0, displacement=zero, velocity=zero, acceleration=aw, jerk=daw,
        weighted_acceleration=aw, weighted_jerk=daw, sickness_acceleration=zero,
        a2_integral=integrals["aw2"], aw2_integral=integrals["aw2"], aw4_integral=integrals["aw4"],
        awf2_integral=zero,
    )
    return SimulationResult(
        model="synthetic", speed=1.0, wheelbase=1.0, x=t, t=t, phase=np.full(t.size, "all-of-it"),
        phase_index=np.zeros(t.size, int), road_front=zero, road_rear=zero, pitch=zero, pitch_rate=zero,
        points={"front_axle": series}, integrals={name: zero for name in INTEGRAL_NAMES},
    )


def _burst(t, amplitude, f_hz, start, length):
    """A sin(2 pi f (t - start)) for start <= t <= start + length, else 0, with exact integrals."""
    inside = (t >= start) & (t <= start + length)
    w = 2 * math.pi * f_hz
    u = np.clip(t - start, 0.0, length)
    aw = np.where(inside, amplitude * np.sin(w * u), 0.0)
    daw = np.where(inside, amplitude * w * np.cos(w * u), 0.0)
    # int_0^u sin^2 = u/2 - sin(2wu)/(4w); int_0^u sin^4 = 3u/8 - sin(2wu)/(4w) + sin(4wu)/(32w)
    i2 = amplitude**2 * (u / 2 - np.sin(2 * w * u) / (4 * w))
    i4 = amplitude**4 * (3 * u / 8 - np.sin(2 * w * u) / (4 * w) + np.sin(4 * w * u) / (32 * w))
    return aw, daw, {"aw2": i2, "aw4": i4}


def test_metrics_of_a_one_second_burst_match_closed_forms():
    """A 1 s burst of 6 Hz, amplitude 1.3 m/s^2 in 10 s: MTVV = A/sqrt(2) (the 1 s window that
    holds the whole burst), VDV^4 = 3/8 A^4, a_w = A/sqrt(2)/sqrt(10), crest = sqrt(20)."""
    A, f, T = 1.3, 6.0, 10.0
    t = np.linspace(0.0, T, 2503)  # 4 ms, not a divisor of the burst: the window falls between samples
    aw, daw, integrals = _burst(t, A, f, start=3.3, length=1.0)
    res = _synthetic(t, aw, daw, integrals)
    m = comfort_metrics(res, "front_axle")
    assert m["mtvv"] == pytest.approx(A / math.sqrt(2), rel=1e-6)
    assert m["vdv"] == pytest.approx((3 / 8 * A**4) ** 0.25, rel=1e-12)
    assert m["weighted_rms"] == pytest.approx(A / math.sqrt(2) / math.sqrt(T), rel=1e-12)
    assert m["peak_weighted_acceleration"] == pytest.approx(A, rel=1e-6)
    assert m["crest_factor"] == pytest.approx(math.sqrt(2 * T), rel=1e-6)
    assert any("MTVV/a_w" in note for note in m["iso_notes"])  # 3.16 > 1.5
    assert not any("crest factor" in note for note in m["iso_notes"])  # 4.47 < 9


def test_crest_factor_above_9_is_flagged():
    t = np.linspace(0.0, 100.0, 20001)
    aw, daw, integrals = _burst(t, 2.0, 5.0, start=50.0, length=0.2)
    m = comfort_metrics(_synthetic(t, aw, daw, integrals), "front_axle")
    assert m["crest_factor"] > 9
    assert any("crest factor" in note and "6.2.1" in note for note in m["iso_notes"])


def test_mtvv_of_a_steady_sinusoid_is_its_rms_and_starts_from_rest():
    """Sinusoid from t = 0 (rest before): the running r.m.s. needs 1 s to fill; afterwards it is
    A/sqrt(2) up to the partial period; MTVV over 1 s that begins at rest is smaller."""
    A, f = 0.8, 4.0
    t = np.linspace(0.0, 5.0, 1601)
    aw, daw, integrals = _burst(t, A, f, start=0.0, length=5.0)
    m = comfort_metrics(_synthetic(t, aw, daw, integrals), "front_axle")
    assert m["mtvv"] == pytest.approx(A / math.sqrt(2), rel=1e-6)


# -- the in-model filter on a real crossing against a digital filter of the same transfer function -----


def _wk_zpk():
    """Wk from the ISO 8041-1 formulas, written out here as zeros and poles (rad/s)."""
    w = lambda f: 2 * math.pi * f  # noqa: E731

    def pair(f, q):
        return list(np.roots([1.0, w(f) / q, w(f) ** 2]))

    zeros = [0.0, 0.0, -w(12.5)] + pair(2.37, 0.91)
    poles = pair(0.4, 1 / math.sqrt(2)) + pair(100.0, 1 / math.sqrt(2)) + pair(12.5, 0.63) + pair(3.35, 0.91)
    gain = w(100.0) ** 2 * w(12.5)  # low-pass omega_2^2, transition omega_4^2/omega_3; the step has gain 1
    return np.array(zeros), np.array(poles), gain


def test_independent_zpk_is_the_iso_weighting():
    z, p, k = _wk_zpk()
    f = np.array([0.1, 1.0, 5.0, 50.0])
    s = 2j * np.pi * f
    h = k * np.prod([s - zz for zz in z], axis=0) / np.prod([s - pp for pp in p], axis=0)
    np.testing.assert_allclose(h, weighting_response("Wk", f), rtol=1e-12)


@pytest.mark.parametrize("bus, speed", [(CITY_BUS, 8.0), (PAPER_BUS, 6.0)], ids=["city-8", "paper-6"])
def test_in_model_filter_matches_digital_filter_on_a_crossing(bus, speed):
    """Digital reference: the unweighted acceleration of a fine crossing, resampled on a uniform
    25 us grid, filtered by the bilinear transform of the ISO zeros and poles (scipy)."""
    signal = pytest.importorskip("scipy.signal")
    res = simulate(bus, SECTION, speed, seats=[bus.body_range[1]], comfort=True)
    fine = simulate(bus, SECTION, speed, seats=[bus.body_range[1]], options=SolverOptions(sample_spacing=0.002))
    dt = 2.5e-5
    z, p, k = _wk_zpk()
    sos = signal.zpk2sos(*signal.bilinear_zpk(z, p, k, 1 / dt))
    tu = np.arange(0.0, fine.t[-1], dt)
    for name in res.points:
        src = fine.points[name]
        aw_digital = signal.sosfilt(sos, hermite_interpolate(fine.t, src.acceleration, src.jerk, tu))
        aw_model = res.points[name].weighted_acceleration
        inside = res.t <= tu[-1]
        reference = np.interp(res.t[inside], tu, aw_digital)
        scale = np.abs(reference).max()
        assert np.abs(aw_model[inside] - reference).max() < 1e-6 * scale, name
        # and the weighted r.m.s. of the crossing (over its exposure, until the rear wheel leaves
        # the section) from the in-model integral
        exposure = (SECTION.end - SECTION.start + bus.wheelbase) / speed
        on = tu <= exposure
        rms_digital = math.sqrt(np.trapezoid(aw_digital[on] ** 2, tu[on]) / exposure)
        assert comfort_metrics(res, name)["weighted_rms"] == pytest.approx(rms_digital, rel=2e-6), name


def test_seat_integrals_are_the_integrals_of_the_seat_signal():
    """The binomial combination of the axle integrals equals integrating the seat's own a_w^2, a_w^4
    (composite Simpson on a fine grid, per phase)."""
    res = simulate(CITY_BUS, SECTION, 7.0, seats=[-2.7, 4.0, 9.3], comfort=True,
                   options=SolverOptions(sample_spacing=0.01))
    for name in ("seat@-2.7", "seat@4.0", "seat@9.3"):
        p = res.points[name]
        for integral, integrand in ((p.aw2_integral, p.weighted_acceleration**2),
                                    (p.aw4_integral, p.weighted_acceleration**4),
                                    (p.a2_integral, p.acceleration**2)):
            total = 0.0
            for run in res.window_runs("all"):
                total += np.trapezoid(integrand[run], res.t[run])
            assert integral[-1] == pytest.approx(total, rel=1e-5), name


def test_filter_states_are_continuous_across_phases():
    res = simulate(PAPER_BUS, Route.single(Hump(0.1, 3.7)), 5.0, tail=5.0, comfort=True)
    boundary = np.flatnonzero(res.phase_index[1:] != res.phase_index[:-1])
    assert boundary.size >= 3
    for name in ("front_axle", "rear_axle"):
        p = res.points[name]
        for series in (p.weighted_acceleration, p.sickness_acceleration, p.aw2_integral, p.aw4_integral):
            np.testing.assert_allclose(series[boundary], series[boundary + 1], rtol=0, atol=1e-13)
        # the weighted signal starts at rest and the integrals from zero
        assert p.weighted_acceleration[0] == 0.0 and p.aw2_integral[0] == 0.0


@pytest.mark.parametrize("bus, model", [(PAPER_BUS, "halfcar"), (CITY_BUS, "halfcar"), (PAPER_BUS, "paper")],
                         ids=["undamped", "damped", "paper"])
def test_weighted_crossing_moves_the_bus_as_the_plain_one(bus, model):
    plain = simulate(bus, SECTION, 8.0, seats=[4.5], model=model)
    weighted = simulate(bus, SECTION, 8.0, seats=[4.5], model=model, comfort=True)
    for name in plain.points:
        a0, a1 = plain.points[name].acceleration, weighted.points[name].acceleration
        np.testing.assert_allclose(a1, a0, rtol=0, atol=1e-6 * np.abs(a0).max())
        assert weighted.peak(name, "acceleration") == pytest.approx(plain.peak(name, "acceleration"), rel=1e-6)


# -- summary keys -----------------------------------------------------------------------------------

SUMMARY_KEYS = {"rms_acceleration", "weighted_rms", "vdv", "mtvv", "crest_factor", "msdv", "comfort_label",
                "meets_limit"}


def test_summary_gains_the_comfort_keys_for_every_point_and_window():
    res = simulate(PAPER_BUS, SECTION, 8.0, seats=[0.0, 9.0], comfort=True)
    summary = res.summary()
    for name, entry in summary.items():
        for window in res.windows:
            keys = set(entry[window])
            assert SUMMARY_KEYS <= keys and {"peak_acceleration", "peak_displacement"} <= keys
            m = entry[window]
            assert m["meets_limit"] == (m["peak_acceleration"] <= 0.5)
            assert m["comfort_label"] == _iso_annex_c_label(m["weighted_rms"])
    json.dumps(summary)  # JSON-ready
    strict = res.summary(ComfortCriterion("weighted_rms", 2.0))
    assert strict["seat@9.0"]["all"]["meets_limit"] == (strict["seat@9.0"]["all"]["weighted_rms"] <= 2.0)


def test_plain_crossing_summary_is_unchanged_and_result_picklable():
    plain = simulate(PAPER_BUS, SECTION, 8.0, seats=[9.0])
    assert not plain.has_comfort
    assert set(plain.summary()["seat@9.0"]["all"]) == {"peak_acceleration", "peak_displacement"}
    weighted = simulate(PAPER_BUS, SECTION, 8.0, seats=[9.0], comfort=True)
    again = pickle.loads(pickle.dumps(weighted))
    np.testing.assert_array_equal(again.points["seat@9.0"].aw4_integral, weighted.points["seat@9.0"].aw4_integral)
    # comfort_metrics of a plain crossing: only the peak criterion can be judged
    m = comfort_metrics(plain, "seat@9.0")
    assert m["weighted_rms"] is None and m["meets_limit"] is False


# -- labels, criterion, seat rows ------------------------------------------------------------------


def _iso_annex_c_label(a_w):
    """ISO 2631-1:1997 Annex C.2.3 reactions typed in again: the worse label from its lower limit on."""
    for lower, label in ((2.0, "extremely uncomfortable"), (1.25, "very uncomfortable"), (0.8, "uncomfortable"),
                         (0.5, "fairly uncomfortable"), (0.315, "a little uncomfortable")):
        if a_w >= lower:
            return label
    return "not uncomfortable"


@pytest.mark.parametrize(
    "a_w, label",
    [
        (0.0, "not uncomfortable"),
        (0.3149, "not uncomfortable"),
        (0.315, "a little uncomfortable"),
        (0.4999, "a little uncomfortable"),
        (0.5, "fairly uncomfortable"),  # 0.5-0.63 overlap: the worse band
        (0.63, "fairly uncomfortable"),
        (0.8, "uncomfortable"),  # 0.8-1 overlap
        (1.25, "very uncomfortable"),  # 1.25-1.6 overlap
        (2.0, "extremely uncomfortable"),  # 2-2.5 overlap
        (7.0, "extremely uncomfortable"),
    ],
)
def test_comfort_label_uses_the_worse_band_in_an_overlap(a_w, label):
    assert comfort_label(a_w) == label


def test_comfort_bands_are_iso_2631_annex_c():
    assert [b[:2] for b in COMFORT_BANDS] == [(0.0, 0.315), (0.315, 0.63), (0.5, 1.0), (0.8, 1.6), (1.25, 2.5),
                                              (2.0, math.inf)]


def test_criterion_defaults_and_table():
    assert ComfortCriterion() == ComfortCriterion("peak", 0.5)
    c = ComfortCriterion.from_table({"metric": "vdv", "limit": 1.2})
    assert (c.metric, c.limit, c.unit, c.field) == ("vdv", 1.2, "m/s^1.75", "vdv")
    assert ComfortCriterion.from_table({}) == ComfortCriterion()


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: ComfortCriterion("foo"), "comfort.metric = 'foo'; allowed values are peak, peak_weighted, mtvv, vdv, weighted_rms"),
        (lambda: ComfortCriterion(limit=-1), "comfort.limit = -1 must be > 0"),
        (lambda: ComfortCriterion(limit=0.0), "comfort.limit = 0.0 must be > 0"),
        (lambda: ComfortCriterion(limit="high"), "comfort.limit = 'high' is not a limit of metric = 'peak'; give a number or 'N g'"),
        (lambda: ComfortCriterion.from_table({"xyz": 1}), "unknown key comfort.xyz; allowed keys are limit, metric"),
        (lambda: default_seat_rows(PAPER_BUS, pitch=0.0), "seat pitch = 0.0 m must be a positive number"),
        (lambda: comfort_report(PAPER_BUS, SECTION, [6.0], seats=[11.0]), "seat position 11.0 m is off the body"),
        (lambda: comfort_report(PAPER_BUS, SECTION, [6.0, -1.0]), "speed = -1.0 m/s must be a positive number"),
        (lambda: comfort_report(PAPER_BUS, SECTION, []), "comfort needs at least one speed"),
    ],
)
def test_bad_comfort_input_is_one_clear_line(call, message):
    with pytest.raises(ParameterError) as info:
        call()
    text = str(info.value)
    assert message in text and "\n" not in text


@pytest.mark.parametrize("bus", [PAPER_BUS, CITY_BUS], ids=["yutong", "city"])
def test_default_seat_rows_span_the_body_at_the_pitch(bus):
    rows = default_seat_rows(bus)
    first, last = bus.body_range
    assert rows[0] == first and rows[-1] == last
    spacing = np.diff(rows)
    assert np.all(spacing > 0) and abs(spacing.mean() - 0.8) <= 0.8 / (len(rows) - 1)
    assert len(rows) == round((last - first) / 0.8) + 1


# -- the seat map -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def report():
    lines = []
    rep = comfort_report(CITY_BUS, SECTION, [5.0, 9.0], tail=10.0, criterion=ComfortCriterion("weighted_rms", 0.315),
                         progress=lines.append).to_dict()
    rep["_progress"] = lines
    return rep


def test_comfort_report_covers_every_row_speed_and_window(report):
    assert len(report.pop("_progress", ["x", "y"])) == 2
    rows = report["seat_rows"]["positions"]
    assert rows == list(default_seat_rows(CITY_BUS))
    for run in report["runs"]:
        assert set(run["seats"]) == set(report["seat_rows"]["names"])
        for entry in run["seats"].values():
            for window in run["windows"]:
                assert SUMMARY_KEYS <= set(entry[window])
        values = [r["value"] for r in run["ranking"]]
        assert values == sorted(values)
        assert all(r["margin"] == pytest.approx(0.315 - r["value"]) for r in run["ranking"])
    worst = [r["worst_value"] for r in report["ranking"]]
    assert worst == sorted(worst)
    json.dumps(report)


def test_seat_map_curve_passes_through_the_rows(report):
    xs = np.array(report["seat_map"]["x_seat"])
    for run, curve in zip(report["runs"], report["seat_map"]["by_speed"]):
        for entry in run["seats"].values():
            for key in ("weighted_rms", "vdv", "mtvv", "peak_acceleration"):
                # the curve is a smooth function of x; linear interpolation between 0.1 m nodes
                assert np.interp(entry["x_seat"], xs, curve[key]) == pytest.approx(entry["all"][key], rel=2e-2), key


def test_rear_seat_verdict_is_stated_per_speed(report):
    verdict = report["rear_seats"]
    # a_w over the exposure (until the rear wheel leaves the section), rear third / front third:
    # 1.025 at 5 m/s (within the 5 % that makes a difference), 1.19 at 9 m/s (measured)
    assert (verdict["holds_at"], verdict["unclear_at"], verdict["fails_at"]) == ([9.0], [5.0], [])
    # the library names no source for the advice; the CLI names the paper's (tests/test_layout.py)
    assert verdict["statement"].startswith("city-bus-12m on cosine-section: the advice 'avoid the rear seats'")
    for entry in verdict["per_speed"]:
        m = entry["weighted_rms"]
        assert entry["holds"] == (m["rear"] >= 1.05 * m["front"]) and m["ratio"] == pytest.approx(m["rear"] / m["front"])
        # the rear third of the city bus (3.4 m rear overhang) is rougher by every metric at 9 m/s
        if entry["speed"] == 9.0:
            assert all(entry[k]["verdict"] == "holds" for k in ("weighted_rms", "peak", "mtvv", "vdv"))


def test_write_comfort_outputs_stays_in_the_folder(report, tmp_path):
    folder = tmp_path / "staging"
    folder.mkdir()
    written = write_comfort_outputs(report, folder)
    assert {p.name for p in written} == {"comfort.json", "comfort.csv", "comfort.md", "seat_map.png",
                                         "seat_metrics.png"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["staging"]
    assert all(p.parent == folder for p in written)
    assert json.loads((folder / "comfort.json").read_text())["rear_seats"] == report["rear_seats"]
    rows = (folder / "comfort.csv").read_text().splitlines()
    n_windows = len(report["runs"][0]["windows"])
    assert len(rows) == 1 + 2 * len(report["seat_rows"]["positions"]) * n_windows
    md = (folder / "comfort.md").read_text()
    assert report["rear_seats"]["statement"] in md and "| rank | seat |" in md
    for name in ("seat_map.png", "seat_metrics.png"):
        assert (folder / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
