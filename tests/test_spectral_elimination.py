"""The NLP's per-frequency solve (complex Gaussian elimination without pivoting on the positions,
``busopt.spectral._complex_solve``) against numpy's pivoted ``linalg.solve`` of the full state
space, on every preset and on stiff, soft, lightly and heavily damped extremes of each."""

from __future__ import annotations

import math

import numpy as np
import pytest

from busopt.bus import PRESETS, Bus
from busopt.models import get_model
from busopt.models.common import pack
from busopt.roughness import DEFAULT_BAND
from busopt.spectral import FrequencyGrid, _frequency_terms, linear_function

EXTREMES = {  # factors on the preset's values (the box of a design scan and beyond)
    "as given": {},
    "stiff, heavily damped": {"k_front": 10.0, "k_rear": 10.0, "c_front": 10.0, "c_rear": 10.0},
    "soft, lightly damped": {"k_front": 0.1, "k_rear": 0.1, "c_front": 0.02, "c_rear": 0.02},
    "soft, heavily damped": {"k_front": 0.1, "k_rear": 0.1, "c_front": 20.0, "c_rear": 20.0},
    "stiff tyres, light wheels": {"tyre_stiffness_front": 5.0, "tyre_stiffness_rear": 5.0,
                                  "unsprung_mass_front": 0.3, "unsprung_mass_rear": 0.3},
    "soft tyres, damped tyres": {"tyre_stiffness_front": 0.2, "tyre_stiffness_rear": 0.2,
                                 "tyre_damping_front": 1e3, "tyre_damping_rear": 1e3},
}


def _bus(name: str, factors: dict) -> Bus:
    bus = Bus.preset(name)
    if bus.c_front == 0 or bus.c_rear == 0:  # an undamped preset (the paper's): damp it as the city bus
        bus = bus.replace(c_front=Bus.city_bus_12m().c_front, c_rear=Bus.city_bus_12m().c_rear)
    # tyre_damping factors are absolute (the presets' tyre damping may be 0)
    return bus.replace(**{k: (f if k.startswith("tyre_damping") else getattr(bus, k) * f) for k, f in factors.items()})


def _numpy_terms(A, B, C, D, n, v, L):
    """The same 7 terms by numpy's pivoted solve of (i w I - A) x = B u."""
    w = 2 * math.pi * n * v
    e = np.exp(-2j * math.pi * n * L)
    u = np.array([1, 1j * w, -w * w, e, 1j * w * e, -w * w * e])
    q = C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B @ u) + D @ u
    return np.r_[abs(q[0]) ** 2, (q[0] * q[1].conjugate()).real, abs(q[1]) ** 2, abs(q[2:]) ** 2]


@pytest.mark.parametrize("model", ["halfcar", "halfcar4"])
@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_elimination_without_pivoting_matches_numpys_pivoted_solve(model, preset):
    module = get_model(model)
    terms = _frequency_terms(model)
    n = FrequencyGrid.over(DEFAULT_BAND, 41).n
    for label, factors in EXTREMES.items():
        bus = _bus(preset, factors)
        A, B, C, D = (np.asarray(m, float) for m in linear_function(model)(pack(module, bus)))
        for v in (1.0, 12.0, 30.0):
            got = np.asarray(terms.map(n.size)(A, B, C, D, n[None, :], v, bus.wheelbase))
            want = np.array([_numpy_terms(A, B, C, D, k, v, bus.wheelbase) for k in n]).T
            scale = np.max(np.abs(want), axis=1, keepdims=True) + 1e-300
            # relative to each term's largest value over the band (a cross term crosses zero);
            # measured on 201 points: 2.4e-12 at worst (pointwise 3.8e-10, where a deflection at
            # 1 m/s nearly vanishes and both solves cancel digits)
            assert np.max(np.abs(got - want) / scale) < 1e-10, (label, v)
