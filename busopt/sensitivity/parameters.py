"""The parameters of a sensitivity analysis: their names, values and units, and how each one enters
the crossing function's inputs.

Names
-----
- every :class:`~busopt.bus.Bus` field the model reads (``mass``, ``k_front``, ...; the model's
  ``parameters``): an entry of the crossing function's ``bus`` vector. ``cg_to_front_axle`` and
  ``cg_to_rear_axle`` also move the phase boundaries where the rear wheel meets a road segment,
  so they enter the ``road`` vector too;
- ``speed`` [m/s]: the crossing function's ``v``;
- ``road.<field>`` (a route of one feature) or ``road.<i>.<field>`` (feature ``i``, from 1) for each
  real dimension of a feature (``amplitude``, ``wavelength``, ``height``, ``length``, ``chord``,
  ``ramp_length``, ``plateau_length``): these set the segments' parameters and the phase
  boundaries, i.e. entries of the ``road`` vector.

The road vector is a closed-form function of the wheelbase and the feature dimensions (sums,
products and quotients of them): :func:`road_vector_function` writes it as a CasADi expression, so
that its derivatives come exactly by the chain rule. A cosine section's ``periods`` is a whole
number and a measured profile has no dimension: neither is a parameter (:data:`EXCLUDED`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..bus import Bus, ParameterError
from ..footprint import Footprint, footprint_route
from ..models import contact_length, get_model
from ..models.common import parameter_names
from ..phases import crossing_inputs, plan_phases
from ..road import Route
from ..validity import MAX_SPEED

__all__ = ["Parameter", "EXCLUDED", "feature_fields", "available_parameters", "resolve_parameters",
           "perturbed", "road_vector_function"]

#: Feature fields that are not parameters, and why (stated in the report's notes).
EXCLUDED = {
    "periods": "a cosine section's periods is a whole number (no derivative)",
    "profile": "a measured profile has no dimension to vary",
}


@dataclass(frozen=True)
class Parameter:
    """One parameter: its name, nominal value [SI], unit and where it enters.

    Attributes
    ----------
    name : str
        ``mass``, ``speed``, ``road.amplitude``, ``road.2.height``, ...
    kind : {"bus", "speed", "road"}
    value : float
        Nominal value [SI unit].
    unit : str
    feature : int or None
        Index of the road feature (from 0) for ``road`` parameters.
    field : str
        The Bus field, ``speed`` or the feature's field.
    """

    name: str
    kind: str
    value: float
    unit: str
    feature: int | None = None
    field: str = ""

    def to_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "value": self.value, "unit": self.unit}


def feature_fields(feature) -> tuple:
    """The real dimensions of a road feature that are parameters (its float fields, in order)."""
    if not dataclasses.is_dataclass(feature):
        return ()
    if getattr(feature, "parameter_fields", None) is not None:  # the feature says which (a random road: none)
        return tuple(feature.parameter_fields)
    return tuple(f.name for f in dataclasses.fields(feature)
                 if f.init and f.name not in EXCLUDED and isinstance(getattr(feature, f.name), float))


def _road_name(route: Route, index: int, field: str) -> str:
    return f"road.{field}" if len(route.features) == 1 else f"road.{index + 1}.{field}"


def available_parameters(bus: Bus, route: Route, model: str, speed: float) -> tuple:
    """Every parameter of a scenario, as :class:`Parameter` records: the model's bus fields, ``speed``,
    then each feature's dimensions."""
    units = dict(get_model(model).parameters)
    out = [Parameter(name, "bus", float(getattr(bus, name)), units[name], field=name)
           for name in parameter_names(get_model(model))]
    out.append(Parameter("speed", "speed", float(speed), "m/s", field="speed"))
    for i, (_, feature) in enumerate(route.features):
        for field in feature_fields(feature):
            out.append(Parameter(_road_name(route, i, field), "road", float(getattr(feature, field)), "m", i, field))
    return tuple(out)


def resolve_parameters(names, bus: Bus, route: Route, model: str, speed: float, where: str = "sensitivity.parameters",
                       *, error=ParameterError) -> tuple:
    """The :class:`Parameter` records of ``names`` (None: all), in the order given.

    Raises
    ------
    ParameterError
        (or ``error``) one line naming an unknown parameter and the allowed names.
    """
    every = available_parameters(bus, route, model, speed)
    if names is None:
        return every
    by_name = {p.name: p for p in every}
    out = []
    for name in names:
        if name not in by_name:
            raise error(f"{where} contains {name!r}, not a parameter of this run; allowed names are "
                        f"{', '.join(by_name)}")
        if by_name[name] not in out:
            out.append(by_name[name])
    return tuple(out)


def perturbed(bus: Bus, route: Route, speed: float, parameter: Parameter, value: float) -> tuple:
    """``(bus, route, speed)`` with one parameter set to ``value`` (validated as the user's value
    would be), for re-simulation."""
    if parameter.kind == "bus":
        return bus.replace(**{parameter.field: value}), route, speed
    if parameter.kind == "speed":
        if not 0 < value <= MAX_SPEED:
            raise ParameterError(f"speed = {value!r} m/s is outside (0, {MAX_SPEED:g}]")
        return bus, route, float(value)
    items = list(route.features)
    position, feature = items[parameter.feature]
    items[parameter.feature] = (position, dataclasses.replace(feature, **{parameter.field: value}))
    return bus, Route(tuple(items), route.names), speed


def _symbolic_feature(feature, symbols: dict):
    """A copy of ``feature`` whose parameter fields are CasADi symbols (no validation: its
    ``segments`` only does arithmetic on them)."""
    copy = object.__new__(type(feature))
    for f in dataclasses.fields(feature):
        value = symbols.get(f.name, getattr(feature, f.name))
        object.__setattr__(copy, f.name, value)
    for name, value in vars(feature).items():  # cached non-field attributes (a profile's shape)
        if name not in symbols and not hasattr(copy, name):
            object.__setattr__(copy, name, value)
    return copy


def _symbolic_features(route: Route, road_params: list, q, contact_length: float) -> list:
    """``(position, feature)`` of the route with the road parameters as the symbols ``q``, as the
    tyres see them: with a footprint, the numeric feature decides the pieces and the symbols give
    their numbers (:class:`busopt.footprint.Footprint`)."""
    out = []
    for i, (position, feature) in enumerate(route.features):
        sym = _symbolic_feature(feature, {p.field: q[k] for k, p in enumerate(road_params) if p.feature == i})
        half = contact_length / 2
        out.append((position - half, Footprint(sym, contact_length, feature)) if contact_length else (position, sym))
    return out


def _cut_candidates(route: Route, segments: list, L, tail: float, end) -> list:
    """(numeric, symbolic) positions where a phase may begin or end."""
    candidates = [(route.start, ca.SX(route.start))]
    for num, sym in segments:
        for n_edge, s_edge in ((num.start, sym.start), (num.end, sym.start + sym.length)):
            candidates.append((n_edge, s_edge))
            candidates.append((n_edge + float(L[1]), s_edge + L[0]))
    candidates.append((route.end + float(L[1]) + tail, end))
    return candidates


def road_vector_function(bus: Bus, route: Route, model: str, tail: float, options) -> tuple:
    """The road vector of the crossing as a CasADi function of the bus and road parameters.

    Returns
    -------
    (casadi.Function, tuple of Parameter, list of str)
        ``f(bus vector, road parameters) -> road vector`` (the numbers :func:`busopt.phases.
        crossing_inputs` gives at the nominal values, checked), the road parameters in the order of
        its second input, and notes (phase boundaries that coincide: derivatives there are one-sided).
    """
    m = get_model(model)
    names = parameter_names(m)
    bus_sym = ca.SX.sym("bus", len(names))
    L_sym = bus_sym[names.index("cg_to_front_axle")] + bus_sym[names.index("cg_to_rear_axle")]
    road_params = [p for p in available_parameters(bus, route, model, 1.0) if p.kind == "road"]
    q = ca.SX.sym("q", len(road_params))
    length = contact_length(bus, m)
    seen = footprint_route(route, length)  # the road the tyres see (the route itself at l = 0)
    sym_features = _symbolic_features(route, road_params, q, length)
    numeric = seen.segments()
    symbolic = [seg for pos, feat in sym_features for seg in feat.segments(pos)]
    pos, last = sym_features[-1]
    end = pos + last.length + L_sym + tail
    candidates = _cut_candidates(seen, list(zip(numeric, symbolic)), (L_sym, bus.wheelbase), tail, end)
    phases = plan_phases(route, bus.wheelbase, tail, options, length)
    notes = []
    everything = ca.vertcat(bus_sym, q)
    at = np.concatenate([_bus_vector(bus, model), [p.value for p in road_params]])

    def gradient(expr):
        return ca.Function("g", [everything], [ca.jacobian(expr, everything)])(at)

    def cut(x: float):
        close = [s for n, s in candidates if abs(n - x) <= 1e-9 * max(1.0, abs(x))]
        # Candidates that move alike (the same gradient) are one boundary; others make a kink.
        gradients = {tuple(np.round(np.asarray(gradient(s)).ravel(), 12)) for s in close}
        if len(gradients) > 1:
            notes.append(f"phase boundaries coincide at x = {x:g} m: derivatives with respect to the "
                         "dimensions that move them are one-sided there")
        return close[0]

    def wheel(segment):
        if segment is None:
            return [ca.SX(0.0)]
        sym = symbolic[numeric.index(segment)]
        return [ca.SX(sym.start)] + [ca.SX(t) for t in sym.theta]

    parts = []
    for phase in phases:
        parts += [cut(phase.x_start), cut(phase.x_end)] + wheel(phase.front) + wheel(phase.rear)
    fn = ca.Function("road_vector", [bus_sym, q], [ca.vertcat(*parts)], ["bus", "q"], ["road"])
    _, road = crossing_inputs(phases)
    nominal = np.asarray(fn(np.asarray(_bus_vector(bus, model)), [p.value for p in road_params])).ravel()
    if not np.allclose(nominal, road, rtol=1e-12, atol=1e-12):
        raise RuntimeError("the symbolic road vector does not reproduce the crossing's (a busopt bug)")
    return fn, tuple(road_params), list(dict.fromkeys(notes))


def _bus_vector(bus: Bus, model: str) -> list:
    return [float(getattr(bus, name)) for name in parameter_names(get_model(model))]

