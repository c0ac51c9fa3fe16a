"""The hand-written derivatives of the spectral mean squares (resolvent identity) against central
differences of numpy's mean squares and against CasADi's automatic differentiation of the
symbolic comfort function; the NLP's callback rows against that function."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from busopt.bus import Bus
from busopt.models import get_model
from busopt.models.common import pack, parameter_index
from busopt.roughness import DEFAULT_BAND
from busopt.spectral import FrequencyGrid, comfort_function, linear_model, mean_squares
from busopt.spectral_derivatives import SpectralRows, mean_square_derivatives

BUS = Bus.city_bus_12m()
DESIGN = ("k_front", "k_rear", "c_front", "c_rear")
GRID = FrequencyGrid.over(DEFAULT_BAND, 301)
PSD = 1024e-6 * (GRID.n / 0.1) ** -2.0
SEATS = np.array([-0.3, 0.5, 1.4])


@pytest.mark.parametrize("model, footprint", [("halfcar", 0.0), ("halfcar4", 0.0), ("halfcar4", 0.4)])
def test_mean_square_derivatives_match_central_differences_of_numpy(model, footprint):
    module = get_model(model)
    bus = BUS.replace(tyre_contact_length=footprint)
    names = DESIGN + (("tyre_stiffness_rear", "unsprung_mass_front") if model == "halfcar4" else ("mass",))
    columns = [parameter_index(module, name) for name in names]
    ms, dms, usable = mean_square_derivatives(model, pack(module, bus), columns, GRID, PSD, 14.0, SEATS,
                                              bus.wheelbase, footprint)
    assert usable
    keys = ("a2", "aw2", "awf2", "deflection2") + (("tyre_load2",) if model == "halfcar4" else ())
    for i, name in enumerate(names):
        step = 1e-4 * getattr(bus, name)
        up, down = (mean_squares(linear_model(bus.replace(**{name: getattr(bus, name) + s}), model), GRID, PSD, 14.0,
                                 SEATS) for s in (step, -step))
        for key in keys:
            central = (up[key] - down[key]) / (2 * step)
            # measured: step 1e-4 leaves a truncation ~ 6e-8 of the largest derivative over the
            # seats; 1e-5 is rounding-bound on the small Wf mean squares (1e-5 of a wheel mass's)
            np.testing.assert_allclose(dms[key][i], central, rtol=1e-6, atol=1e-6 * np.max(np.abs(central)),
                                       err_msg=name)
    one = mean_squares(linear_model(bus, model), GRID, PSD, 14.0, SEATS)
    for key in keys:
        np.testing.assert_allclose(ms[key][0], one[key], rtol=1e-13)


@pytest.mark.parametrize("model", ["halfcar", "halfcar4"])
def test_the_callback_rows_and_jacobian_equal_casadis_ad_of_the_comfort_function(model):
    module = get_model(model)
    vector = np.array(pack(module, BUS), float)
    columns = [parameter_index(module, name) for name in DESIGN]
    rows = SpectralRows("rows", model, vector, columns, GRID, PSD, 11.0, SEATS, BUS.wheelbase, 0.0, model == "halfcar4")
    x = ca.MX.sym("x", 4)
    out = ca.vertcat(*rows(x))
    p = ca.vertcat(*[x[columns.index(i)] if i in columns else vector[i] for i in range(vector.size)])
    aw, _, _, deflection, tyre = comfort_function(model, SEATS.size, DEFAULT_BAND, 301)(p, 11.0, SEATS, 1024e-6, 2.0)
    reference = ca.vertcat(aw, deflection, tyre)
    got, want = (ca.Function("f", [x], [e, ca.jacobian(e, x)])(vector[columns]) for e in (out, reference))
    np.testing.assert_allclose(np.asarray(got[0]), np.asarray(want[0]), rtol=1e-10, atol=0)
    np.testing.assert_allclose(np.asarray(got[1]), np.asarray(want[1]), rtol=1e-9, atol=0)


def test_an_undamped_design_gives_nan_rows_for_ipopt_to_step_back_from():
    module = get_model("halfcar")
    vector = np.array(pack(module, BUS), float)
    columns = [parameter_index(module, name) for name in DESIGN]
    rows = SpectralRows("rows", "halfcar", vector, columns, GRID, PSD, 11.0, SEATS, BUS.wheelbase, 0.0, False)
    values = rows([2e5, 3e5, 0.0, 0.0])
    assert all(np.all(np.isnan(np.asarray(v))) for v in values)
