"""The model protocol: what every model module declares and supplies, and the helpers that use it.

A model is one module (registered in :data:`busopt.models.MODELS`) with

``name`` : str
    The key users give as ``run.model``.
``parameters`` : tuple of (str, str)
    The :class:`~busopt.bus.Bus` fields the model reads, *by name*, with their SI units. They
    must include ``cg_to_front_axle`` and ``cg_to_rear_axle``: the engine needs the wheelbase to
    place the rear wheel. The parameter vector of the model's CasADi functions holds them in this
    order (:func:`pack`, :func:`unpack`); nothing outside the module relies on the order.
``states`` : tuple of (str, str)
    State names and units, in the order of the state vector (starting at rest, zero).
``accepts_dampers`` : bool
    Whether ``c_front``/``c_rear`` may be non-zero (:func:`check_dampers`).
``equations(X, road, p)``
    ``(dX/dt, BodyMotion)``: the state derivative and the absolute motion of the body above each
    axle, from the state ``X``, the :class:`RoadInput` under each wheel and the parameters ``p``
    (a namespace: ``p.mass``, ``p.k_front``, ...). CasADi symbols in, CasADi expressions out.
``natural_frequencies(p)``
    Undamped body natural frequencies [Hz], lower then upper, on floats or CasADi symbols.
``static_sags(p)``
    Static suspension deflection [m] of the front and rear axle under the body's weight, on floats
    or CasADi symbols.

Optional (a model without them has neither):

``output_rows`` : tuple of (str, str)
    Names and SI units of extra per-sample outputs the model supplies (wheel motion, tyre force,
    ...). ``equations`` then returns ``(dX/dt, BodyMotion, rows)`` with ``rows`` a dict of one
    CasADi expression per name; the engine adds the rows, and the time derivative of each as
    ``NAME_rate`` (:func:`rate_name`), after its own rows. Rows ``deflection_front`` and
    ``deflection_rear`` replace the suspension deflection ``z - y`` of the axle points.
``ride_rates(p)``
    The equivalent spring [N/m] and damper [N s/m] between the road and the body at the front and
    the rear axle, ``[(K_front, C_front), (K_rear, C_rear)]`` (floats or symbols), for the EU
    road-friendly limits of the optimiser (``optimize.road_friendly``); a model without it
    (``paper``) cannot have them.
``nonsmooth`` : bool
    The right-hand side has kinks inside a phase (a unilateral tyre contact): the engine bounds
    every CVODES step by one output interval, so no kink can fall unseen inside one step.
``contact_rows`` : tuple of str, with ``equations_in_contact(X, road, p)`` and ``static_tyre_loads(p)``
    A nonsmooth model that is affine while its contacts hold (``halfcar4``): the rows whose
    positivity makes ``equations_in_contact`` exact, those equations, and the loads [N] the rows
    start from. The stacked engine integrates in contact and re-runs through ``equations`` only
    the crossings whose rows fall to 1 % of those loads (:class:`busopt.stack.ContactStackedBatch`).

The body is rigid: any point ``x_seat`` behind the front axle moves as :func:`seat_mix` of the two
axle points, and the suspension deflection is :func:`deflection` of an axle point over its road.
"""

from __future__ import annotations

from dataclasses import astuple, dataclass
from types import SimpleNamespace

import casadi as ca

from ..bus import Bus, ParameterError

#: What a model module must define (see the module docstring).
PROTOCOL = ("name", "parameters", "states", "accepts_dampers", "equations", "natural_frequencies", "static_sags")
#: Parameters every model must read: the engine places the rear wheel ``b + c`` behind the front one.
REQUIRED_PARAMETERS = ("cg_to_front_axle", "cg_to_rear_axle")


def check_model(model) -> None:
    """Raise ``TypeError`` when a module does not follow the model protocol (a programming error)."""
    missing = [attr for attr in PROTOCOL if not hasattr(model, attr)]
    if missing:
        raise TypeError(f"model module {model.__name__} lacks {', '.join(missing)}")
    names = parameter_names(model)
    absent = [name for name in REQUIRED_PARAMETERS if name not in names]
    if absent:
        raise TypeError(f"model {model.name!r} must read {', '.join(absent)} (the engine needs the wheelbase)")
    if len(set(names)) != len(names):
        raise TypeError(f"model {model.name!r} lists a parameter twice")
    rows = output_rows(model)
    if len(set(rows)) != len(rows):
        raise TypeError(f"model {model.name!r} lists an output row twice")


def output_rows(model) -> tuple[str, ...]:
    """Names of the extra rows a model supplies (``output_rows``), in order; empty for most models."""
    return tuple(name for name, _ in getattr(model, "output_rows", ()))


def rate_name(row: str) -> str:
    """The name of the time derivative of a model row (``tyre_force_front`` -> ``..._rate``)."""
    return f"{row}_rate"


def model_equations(model, X, road, p) -> tuple:
    """``(dX/dt, BodyMotion, rows)`` of any model, ``rows`` the dict of its :func:`output_rows`
    (empty for a model that declares none)."""
    result = model.equations(X, road, p)
    if not output_rows(model):
        return result[0], result[1], {}
    dXdt, motion, rows = result
    missing = [name for name in output_rows(model) if name not in rows]
    if missing:
        raise TypeError(f"model {model.name!r} declares but does not supply rows {', '.join(missing)}")
    return dXdt, motion, rows


def parameter_names(model) -> tuple[str, ...]:
    """The Bus fields a model reads, in the order of its parameter vector."""
    return tuple(name for name, _ in model.parameters)


def state_names(model) -> tuple[str, ...]:
    """The model's state names, in the order of its state vector."""
    return tuple(name for name, _ in model.states)


def pack(model, bus: Bus, **values):
    """The model's parameter vector of ``bus``, by name, with ``values`` replacing some fields.

    Parameters
    ----------
    model : module
        A model module (the protocol above).
    bus : Bus
    **values : float or casadi.MX/SX
        Fields to take from here instead of ``bus`` (design variables, for instance); a field the
        model does not read is ignored (the paper model has no dampers to set).

    Returns
    -------
    list of float, or casadi.MX/SX column
        A list of floats [SI units] when every entry is a number, else a CasADi column.
    """
    parts = [values[name] if name in values else getattr(bus, name) for name in parameter_names(model)]
    if any(isinstance(part, (ca.MX, ca.SX)) for part in parts):
        return ca.vertcat(*parts)
    return [float(part) for part in parts]


def unpack(model, vector) -> SimpleNamespace:
    """The entries of a parameter vector (numbers or symbols) as a namespace by field name."""
    return SimpleNamespace(**{name: vector[i] for i, name in enumerate(parameter_names(model))})


def parameter_index(model, name: str) -> int:
    """Position of Bus field ``name`` in the model's parameter vector."""
    try:
        return parameter_names(model).index(name)
    except ValueError:
        raise ParameterError(f"model {model.name!r} has no parameter {name!r}; "
                             f"it reads {', '.join(parameter_names(model))}") from None


def wheelbase(p):
    """L = b + c [m] of unpacked parameters (floats or symbols)."""
    return p.cg_to_front_axle + p.cg_to_rear_axle


def seat_mix(front, rear, w):
    """A rigid body's point ``w = x_seat / L`` of the way from the front to the rear axle point:
    ``(1 - w) front + w rear`` (numbers, arrays or CasADi expressions; None stays None)."""
    if front is None:
        return None
    return (1 - w) * front + w * rear


def deflection(z, y):
    """Suspension deflection ``z - y`` [m] (or its rate) of an axle point over its road."""
    return z - y


@dataclass(frozen=True)
class RoadInput:
    """Road height [m] and its first and second time derivatives [m/s, m/s^2] under each wheel."""

    y_front: object
    dy_front: object
    ddy_front: object
    y_rear: object
    dy_rear: object
    ddy_rear: object


@dataclass(frozen=True)
class BodyMotion:
    """Absolute vertical displacement, velocity and acceleration of the body above each axle."""

    z_front: object
    z_rear: object
    dz_front: object
    dz_rear: object
    ddz_front: object
    ddz_rear: object

    def vertcat(self):
        return ca.vertcat(*astuple(self))
