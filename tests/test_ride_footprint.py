"""The tyre footprint in the spectral ride: the box filter sinc(n l) against the numerically averaged
profile (its periodogram), adaptive quadrature with a numerically averaged gain, and the time-domain
engine crossing the averaged profile; the NLP's CasADi function with the footprint; bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from busopt.bus import Bus, ParameterError
from busopt.crossing import seat_integrals
from busopt.road import Route, Segment
from busopt.roughness import DEFAULT_BAND, Iso8608Road, _shape
from busopt.ride import ensemble_records
from busopt.simulate import simulate
from busopt.spectral import FrequencyGrid, comfort_function, linear_model, mean_squares
from busopt.models import get_model
from busopt.models.common import pack

from busopt_exe import run_busopt
from exact import iso_weighting_response
from test_ride import oracle_response

BUS = Bus.city_bus_12m()
NODES, GL_WEIGHTS = np.polynomial.legendre.leggauss(40)  # exact on the patch: <= 2.83 cycles over 1 m


def _flat(value) -> np.ndarray:
    """A CasADi DM as a flat numpy array (numpy functions on DMs are deprecated in CasADi 3.8)."""
    return np.asarray(value, dtype=float).ravel()


def averaged(road: Iso8608Road, x, length: float) -> np.ndarray:
    """(1/l) int y over [x - l/2, x + l/2] by 40-point Gauss-Legendre on the raw profile (periodic)."""
    s = np.mod(x[:, None] + 0.5 * length * NODES[None, :], road.length)
    return (road.height(s.ravel()).reshape(s.shape) @ GL_WEIGHTS) / 2


def averaged_lines(road: Iso8608Road, length: float) -> tuple:
    """Amplitudes and phases of the averaged profile at the road's lines, by the DFT over its period
    (sampled above twice its highest line: no aliasing)."""
    k = np.rint(road.lines * road.length).astype(int)
    N = 2 ** math.ceil(math.log2(3 * k[-1]))
    x = np.arange(N) * road.length / N
    c = np.fft.rfft(averaged(road, x, length)) * 2 / N
    assert np.max(np.abs(np.delete(c[1:], k - 1))) < 1e-13  # nothing off the lines
    return np.abs(c[k]), np.angle(c[k])


@pytest.mark.parametrize("length", [0.26, 0.8])
def test_the_periodogram_of_the_numerically_averaged_profile_is_gd_times_the_squared_sinc(length):
    road = Iso8608Road(length=40.0, road_class="D", seed=4)
    amplitudes, _ = averaged_lines(road, length)
    periodogram = amplitudes**2 / 2 / road.spacing
    gain = np.sinc(road.lines * length) ** 2
    # l = 0.8 puts zeros at 1.25 and 2.5 cycles/m inside the band: an absolute scale
    assert np.max(np.abs(periodogram / road.psd(road.lines) - gain)) < 1e-10
    assert np.min(gain) < 1e-2 if length == 0.8 else np.min(gain) > 0.05


@pytest.mark.parametrize("length", [0.26, 1.0])
def test_spectral_aw_with_a_footprint_matches_quadrature_of_the_oracle_with_a_numerical_patch_mean(length):
    gd, v, seats = 256e-6, 11.0, (-2.2, 2.95, 8.8)
    bus = BUS.replace(tyre_contact_length=length)
    grid = FrequencyGrid.over(DEFAULT_BAND)
    lin = linear_model(bus, "halfcar4")
    ms = mean_squares(lin, grid, gd * (grid.n / 0.1) ** -2.0, v, [s / lin.wheelbase for s in seats])

    def integrand(u, w):
        n = math.exp(u)
        gain = np.cos(math.pi * n * length * NODES) @ GL_WEIGHTS / 2  # mean of exp(i 2 pi n s) on the patch
        hf, hr = oracle_response(BUS, [n], v, True)[:2, 0]
        wk = abs(iso_weighting_response("Wk", n * v))
        return abs(wk * gain * ((1 - w) * hf + w * hr)) ** 2 * gd * (n / 0.1) ** -2.0 * n

    edges = np.linspace(math.log(DEFAULT_BAND[0]), math.log(DEFAULT_BAND[1]), 65)
    for i, seat in enumerate(seats):
        w = seat / lin.wheelbase
        expected = sum(quad(integrand, a, b, args=(w,), epsabs=0, epsrel=1e-12, limit=200)[0]
                       for a, b in zip(edges, edges[1:]))
        assert ms["aw2"][i] == pytest.approx(expected, rel=1e-6), seat


class Lines:
    """A closed-form sum of cosines with given amplitudes and phases (the averaged profile)."""

    def __init__(self, road: Iso8608Road, amplitudes, phases):
        self.length, self.lines = road.length, road.lines
        self.theta = tuple(np.concatenate([amplitudes, 2 * math.pi * road.lines, phases]))

    def segments(self, start: float) -> list:
        return [Segment(start, self.length, _shape(self.lines.size), self.theta)]


def _line_sum(road: Iso8608Road, amplitudes, v: float, x_seat: float) -> float:
    """a_w [m/s^2] of the oracle over a whole period: sum |Wk H(n_i)|^2 A_i^2 / 2 (any phases)."""
    H = oracle_response(BUS, road.lines, v, True)[:2]
    w = x_seat / BUS.wheelbase
    wk = np.abs(iso_weighting_response("Wk", road.lines * v))
    return math.sqrt(np.sum((wk * np.abs((1 - w) * H[0] + w * H[1]) * amplitudes) ** 2 / 2))


def test_the_time_domain_on_the_numerically_averaged_profile_has_the_spectral_footprint_value():
    # As the periodic test of tests/test_ride.py, with point contact on the averaged profile: over
    # the third of three periods (the start-up transient gone) the mean square is the line sum of
    # the averaged amplitudes whatever the phases (measured 1.8e-5, 1.0e-5, 1.0e-5), and on a
    # longer realisation that line sum is a Riemann sum of the spectral integral with the footprint
    # (100 m: measured 2.1e-6, 6.8e-6, 9.7e-6; 40 m is too coarse for the wheel hop: 1 %).
    ell, v, length, seats = 40.0, 12.0, 0.26, (0.0, 2.95, 5.9)
    road = Iso8608Road(length=ell, road_class="C", seed=2)
    amplitudes, phases = averaged_lines(road, length)
    feature = Lines(road, amplitudes, phases)
    result = simulate(BUS, Route(tuple((k * ell, feature) for k in range(3))), v, comfort=True, tail=0.0,
                      model="halfcar4")
    i0, i1 = np.searchsorted(result.x, [2 * ell, 3 * ell])
    i1 = min(i1, result.x.size - 1)
    assert result.x[i1] == pytest.approx(3 * ell)
    for x_seat in seats:
        g = seat_integrals(result.integrals, x_seat / BUS.wheelbase)
        aw_time = math.sqrt((g["aw2"][i1] - g["aw2"][i0]) / (ell / v))
        assert aw_time == pytest.approx(_line_sum(road, amplitudes, v, x_seat), rel=1e-4)
    long = Iso8608Road(length=100.0, road_class="C", seed=2)
    amplitudes, _ = averaged_lines(long, length)
    bus = BUS.replace(tyre_contact_length=length)
    spectral = {r["point"]: r["weighted_rms"] for r in ensemble_records(bus, long, [v], seats, model="halfcar4")}
    point = {r["point"]: r["weighted_rms"] for r in ensemble_records(BUS, long, [v], seats, model="halfcar4")}
    for x_seat in seats:
        assert _line_sum(long, amplitudes, v, x_seat) == pytest.approx(spectral[f"seat@{x_seat}"], rel=3e-5)
        assert spectral[f"seat@{x_seat}"] < 0.99 * point[f"seat@{x_seat}"]  # the filter matters at this size


def test_the_nlps_comfort_function_with_a_footprint_is_numpys_value():
    bus = BUS.replace(tyre_contact_length=0.5)
    w, v, gd = np.array([-0.3, 0.5, 1.2]), 13.0, 1024e-6
    fn = comfort_function("halfcar4", 3, DEFAULT_BAND, 301, 0.5)
    aw, rms, _, deflection, tyre = fn(pack(get_model("halfcar4"), bus), v, w, gd, 2.0)
    grid = FrequencyGrid.over(DEFAULT_BAND, 301)
    ms = mean_squares(linear_model(bus, "halfcar4"), grid, gd * (grid.n / 0.1) ** -2.0, v, w)
    np.testing.assert_allclose(_flat(aw) ** 2, ms["aw2"], rtol=1e-10)
    np.testing.assert_allclose(_flat(rms) ** 2, ms["a2"], rtol=1e-10)
    np.testing.assert_allclose(_flat(deflection) ** 2, ms["deflection2"], rtol=1e-10)
    np.testing.assert_allclose(_flat(tyre) ** 2, ms["tyre_load2"], rtol=1e-10)
    point = comfort_function("halfcar4", 3, DEFAULT_BAND, 301)(pack(get_model("halfcar4"), bus), v, w, gd, 2.0)
    assert np.all(_flat(aw) < _flat(point[0]))


def test_busopt_ride_takes_a_footprint_on_halfcar4_and_lowers_aw(tmp_path):
    with pytest.raises(ParameterError, match="no tyres"):  # the CLI's one line: tests/test_ride.py
        linear_model(BUS.replace(tyre_contact_length=0.26), "halfcar")
    text = ('[bus]\npreset = "city-bus-12m"\ntyre_contact_length = {}\n[road]\ntype = "iso8608"\nclass = "C"\n'
            'length = 100.0\n[run]\nspeeds = [12.0]\nmodel = "halfcar4"\n')
    aw = []
    for length in (0.0, 0.26):
        (tmp_path / "r.toml").write_text(text.format(length))
        proc = run_busopt("ride", "r.toml", "--out", tmp_path / str(length), "--json", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        result = json.loads((tmp_path / str(length) / "ride.json").read_text())
        assert ("tyre footprint l = 0.26 m: Gd(n) sinc(n l)^2" in result["method"]) == (length > 0)
        aw.append([r["weighted_rms"] for r in result["records"] if r["point"].startswith("seat")])
    assert all(0.9 * a < b < a for a, b in zip(*aw))
