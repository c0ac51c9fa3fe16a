"""Vehicle models, each written once, symbolically, in CasADi (one module each).

A model is one module that follows the protocol of :mod:`busopt.models.common` plus one line in
:data:`MODELS`; simulate, comfort, the speed limits and the optimiser take everything
model-specific from it.
"""

from ..bus import TYRE_FIELDS, Bus, ParameterError
from . import halfcar, halfcar4, paper
from .common import check_model, pack

#: The registered models by name.
MODELS = {}


def register(model) -> None:
    """Add a model module to :data:`MODELS` (after checking it follows the protocol)."""
    check_model(model)
    MODELS[model.name] = model


for _module in (halfcar, halfcar4, paper):
    register(_module)


def get_model(name: str):
    """The model module called ``name``; :class:`ParameterError` (one line) for an unknown one."""
    try:
        return MODELS[name]
    except (KeyError, TypeError):
        raise ParameterError(f"unknown model {name!r}; allowed values are {', '.join(sorted(MODELS))}") from None


def check_dampers(model, c_front: float, c_rear: float, what: str = "model", free: bool = False) -> None:
    """Refuse dampers for a model that has none (one line naming the model and what to change).

    Parameters
    ----------
    model : module
        The model module.
    c_front, c_rear : float
        The bus's damping [N s/m]; non-zero is refused for a model without dampers.
    what : str
        Where the model was chosen (``model``; ``run.model`` in a config).
    free : bool
        Whether a design would free the damping (``optimize.free_damping``), refused likewise.
    """
    if model.accepts_dampers or not (c_front or c_rear or free):
        return
    damped = " or ".join(repr(name) for name, m in sorted(MODELS.items()) if m.accepts_dampers)
    fixed = ", keep optimize.free_damping = false" if free else ""
    raise ParameterError(f"{what} {model.name!r} has no dampers: set bus.c_front = bus.c_rear = 0{fixed} "
                         f"or use model {damped}")


def check_tyre_fields(model, given, what: str = "model") -> None:
    """Refuse tyre fields (:data:`busopt.bus.TYRE_FIELDS`) given for a model that does not read them.

    Parameters
    ----------
    model : module
        The model module.
    given : iterable of str
        The Bus fields the user set (the keys of a config's ``[bus]`` table).
    what : str
        Where the model was chosen (``run.model`` in a config).
    """
    read = {name for name, _ in model.parameters} | ({"tyre_contact_length"} if has_tyres(model) else set())
    for name in given:
        if name in TYRE_FIELDS and name not in read:
            tyred = " or ".join(repr(n) for n, m in sorted(MODELS.items()) if has_tyres(m))
            raise ParameterError(f"bus.{name} is a tyre field, but {what} {model.name!r} has no tyres: "
                                 f"remove it or use model {tyred}")


def has_tyres(model) -> bool:
    """Whether a model has tyres (it reads a tyre stiffness), hence a tyre footprint."""
    return "tyre_stiffness_front" in {name for name, _ in model.parameters}


def contact_length(bus: Bus, model) -> float:
    """The tyre contact length [m] the road is averaged over for ``model`` (:mod:`busopt.footprint`):
    ``bus.tyre_contact_length``, which a model without tyres refuses unless it is 0.

    Raises
    ------
    ParameterError
        A non-zero contact length for a model without tyres (one line).
    """
    model = get_model(model) if isinstance(model, str) else model
    if bus.tyre_contact_length and not has_tyres(model):
        check_tyre_fields(model, ("tyre_contact_length",))
    return bus.tyre_contact_length


def parameter_vector(bus: Bus, model: str = "halfcar") -> list[float]:
    """The bus as the numeric parameter vector of ``model`` (its parameters by name, SI units)."""
    return pack(get_model(model), bus)


__all__ = ["MODELS", "register", "get_model", "check_dampers", "check_tyre_fields", "has_tyres",
           "contact_length", "parameter_vector", "halfcar",
           "halfcar4", "paper"]
