"""Road holding in the design problem: which models may bound their tyres, the EU road-friendly
suspension limits in closed form, and the road-holding metrics of a reported design.

The road-friendly limits are those of Council Directive 96/53/EC, Annex II ("Conditions concerning
the equivalence of certain non-air suspensions to air suspension for the vehicle's driving
axle(s)"): point 2.3, the mean damping ratio is more than 20 % of critical damping with the
dampers fitted and working; point 2.5, the sprung mass above the axle vibrates freely at no more
than 2.0 Hz. Point 3 defines both on one degree of freedom: a sprung mass ``M`` [kg] above the
axle, ``K`` [N/m] the total vertical stiffness between the road surface and the sprung mass, ``C``
[N s/m] the total damping coefficient, ``M Z'' + C Z' + K Z = 0``; frequency
``F = sqrt(K/M - C^2/(4 M^2))`` [rad/s], critical damping ``C0 = 2 sqrt(K M)``, damping ratio
``C / C0``. busopt takes that definition literally per axle:

* ``M`` = the static share of the sprung mass on the axle, ``m c / L`` (front) and ``m b / L``
  (rear): the load the axle's springs carry, which is what a drop test of the axle measures (the
  directive's "sprung mass above the driving axle"), not the whole body;
* ``K``, ``C`` = the model's ``ride_rates``: the spring and damper themselves for ``halfcar``
  (rigid tyres); for ``halfcar4`` the suspension in series with the tyres, ``K = k k_t/(k + k_t)``,
  and the damper as it acts through them, ``C = c (k_t/(k + k_t))^2``
  (:func:`busopt.models.halfcar4.ride_rates`: within 0.5 % of the damping ratio and 1.2 % of
  the frequency of the city bus's quarter-car body mode; ``C = c`` would overstate the damping
  ratio by 30 %).

The directive measures on the driving axle at its maximum load; busopt imposes the limits at both
axles and in every load case (a design rule at least as strict: give the laden case alone to follow
the directive's test load). The directive's point 2.4 (damping with the dampers removed at most
half of ``D``) has no counterpart in a linear model. The frequency row is ``F^2 <= (2 pi 2.0)^2``,
smooth also where the axle is overdamped (``F^2 < 0``: no oscillation, the limit holds).
"""

from __future__ import annotations

import math

import numpy as np

from ..bus import ParameterError
from ..models.common import output_rows, unpack
from ..tyres import tyre_metrics, tyres_from_rows
from .settings import ROAD_FRIENDLY_DAMPING_MIN, ROAD_FRIENDLY_FREQUENCY_MAX, TYRE_CONSTRAINTS

__all__ = ["has_tyres", "check_road_holding", "road_friendly_values", "frequency_hz", "tyre_report"]


def has_tyres(model) -> bool:
    """Whether a model module supplies tyre rows (the contact demand of both axles)."""
    return {"contact_demand_front", "contact_demand_rear", "static_tyre_load_front"} <= set(output_rows(model))


def check_road_holding(model, settings) -> None:
    """Refuse road-holding settings that ``model`` or the objective cannot honour (one line).

    Raises
    ------
    ParameterError
        A tyre constraint on a model without tyres; ``road_friendly`` on a model without dampers
        or :func:`ride_rates`. ``objective = "max-speed-limit"`` takes all three
        (:mod:`busopt.optimize.limit_search`: the tyre rows at the limit, like travel).
    """
    given = [(key, getattr(settings, key)) for key in TYRE_CONSTRAINTS if getattr(settings, key) not in (None, False)]
    for key, value in given:
        if not has_tyres(model):
            raise ParameterError(f"optimize.{key} = {_toml(value)} needs a model with tyres, but run.model "
                                 f"{model.name!r} has none: remove it or use model 'halfcar4'")
    if settings.road_friendly:
        if not (model.accepts_dampers and hasattr(model, "ride_rates")):
            raise ParameterError(f"optimize.road_friendly = true needs a model with dampers, but run.model "
                                 f"{model.name!r} has none: remove it or use model 'halfcar' or 'halfcar4'")


def _toml(value) -> str:
    return "true" if value is True else f"{value!r}"


def road_friendly_values(model, vector) -> dict:
    """The directive's frequency and damping of each axle (front, rear) of a parameter vector.

    Parameters
    ----------
    model : module
        A model with ``ride_rates`` and dampers.
    vector : sequence of float or casadi.MX
        The model's parameter vector (:func:`busopt.models.common.pack`).

    Returns
    -------
    dict
        ``frequency_squared``: ``K/M - C^2/(4 M^2)`` [rad^2/s^2] per axle (the square of the
        directive's ``F``; negative when overdamped), ``damping``: ``C / (2 sqrt(K M))`` [1] per
        axle, ``mass``: ``M`` [kg] per axle. Floats in, floats out; symbols in, expressions out.
    """
    p = unpack(model, vector)
    b, c = p.cg_to_front_axle, p.cg_to_rear_axle
    masses = [p.mass * c / (b + c), p.mass * b / (b + c)]
    out = {"frequency_squared": [], "damping": [], "mass": masses}
    for M, (K, C) in zip(masses, model.ride_rates(p)):
        out["frequency_squared"].append(K / M - C**2 / (4 * M**2))
        out["damping"].append(C / (2 * (K * M) ** 0.5))
    return out


def frequency_hz(frequency_squared) -> np.ndarray:
    """The directive's frequency [Hz] from ``F^2`` [rad^2/s^2]: 0 where the axle is overdamped."""
    return np.sqrt(np.maximum(np.asarray(frequency_squared, dtype=float), 0.0)) / (2 * math.pi)


#: The bounds of the road-friendly rows: F^2 <= this [rad^2/s^2], damping ratio >= the other.
FREQUENCY_SQUARED_MAX = (2 * math.pi * ROAD_FRIENDLY_FREQUENCY_MAX) ** 2
DAMPING_MIN = ROAD_FRIENDLY_DAMPING_MIN


def tyre_report(problem, sims) -> dict | None:
    """Road holding of one simulated design over every scenario, per axle: the worst peak dynamic
    tyre load ``max |F - F0| / F0`` and the lowest contact force ``min F`` [N], each with its
    scenario, from the clipped contact force by :func:`busopt.tyres.tyre_metrics` (what ``busopt
    simulate`` reports, not the NLP's rows). None for a model without tyres.

    ``sims`` is :meth:`Problem.simulate_designs` of one design at the run's accuracy.
    """
    if not has_tyres(problem.model_module):
        return None
    worst = {}
    for r, (Y, V, _) in enumerate(sims):
        crossing = problem.crossings[r]
        for j in range(V.shape[1]):
            t = crossing.times(V[:, j])[0]
            for axle, tyre in tyres_from_rows(Y[:, 0, j, :], crossing.rows).items():
                metrics = tyre_metrics(t, tyre, crossing.runs)
                fraction = metrics["peak_dynamic_tyre_load"] / tyre.static_load
                label = problem.scenario_label(r, j)
                entry = worst.setdefault(axle, {"peak_dynamic_tyre_load_fraction": -math.inf, "min_tyre_load": math.inf})
                if fraction > entry["peak_dynamic_tyre_load_fraction"]:
                    entry.update(peak_dynamic_tyre_load_fraction=fraction,
                                 peak_dynamic_tyre_load=metrics["peak_dynamic_tyre_load"],
                                 static_tyre_load=tyre.static_load, peak_scenario=label)
                if metrics["min_tyre_load"] < entry["min_tyre_load"]:
                    entry.update(min_tyre_load=metrics["min_tyre_load"], min_scenario=label,
                                 airborne=bool(metrics["airborne"]))
    return worst
