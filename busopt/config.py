"""TOML run configurations: parsed, checked key by key, turned into busopt objects.

Every key a section does not know is an error (a typo never falls back silently to a default).
Without a file the paper's defaults apply: the Yutong bus on the paper's cosine section.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .bus import Bus, ParameterError
from .comfort import ComfortCriterion
from .models import MODELS
from .road import Bump, CosineSection, Hump, Profile, Route, Table
from .simulate import SolverOptions
from .validity import check_speed

__all__ = ["ConfigError", "RunConfig", "load_config", "parse_route", "DEFAULT_ROAD"]


class ConfigError(ParameterError):
    """A configuration file cannot be used as written (the message says where and why)."""


#: The paper's section as busopt runs it by default. h = 0.03 m follows from the paper's tables
#: (front net displacement ~2h = 6 cm). s is never given: 10.6 m is the wavelength at which the
#: paper's Eq. 11 (k = 150 kN/m per axle, m = 12 t, b = 6 m, c = 3 m: omega = 4.74 rad/s) resonates
#: at 8 m/s, the speed at which the paper reports resonance (s = 2 pi v / omega). Two full waves
#: make the section (21.2 m) longer than the wheelbase, as the paper's condition II requires.
DEFAULT_ROAD = {"type": "cosine-section", "amplitude": 0.03, "wavelength": 10.6, "periods": 2}
DEFAULT_SPEEDS = (4.0, 6.0, 8.0, 10.0)
DEFAULT_SEATS = (0.0, 4.5, 9.0)

_FEATURES = {
    "cosine-section": (CosineSection, {"amplitude", "wavelength", "periods"}),
    "bump": (Bump, {"height", "length"}),
    "hump": (Hump, {"height", "chord"}),
    "table": (Table, {"height", "ramp_length", "plateau_length"}),
    "profile": (Profile, {"file"}),
}


@dataclass(frozen=True)
class RunConfig:
    """Everything a run needs, validated.

    Attributes
    ----------
    bus : Bus
    seats : tuple or None
        Seat positions as written [m behind the front axle]; None when the config has no
        ``[seats]`` (``simulate`` then uses 0, 4.5, 9 m; ``comfort`` uses seat rows).
    route : Route
        The road (the first of ``routes``).
    routes : tuple of Route
        Every road of the config: ``[road]`` gives one, ``[[roads]]`` several (each with a ``name``).
    model : str
    speeds : tuple of float
        [m/s]
    tail : float
        Flat road after the last feature [m].
    options : SolverOptions
    criterion : ComfortCriterion
        The ``[comfort]`` section: metric and limit (default peak |a| <= 0.5 m/s^2).
    extra : dict
        Sections other commands read (``comfort``, ``optimize``, ...), passed through unchecked here.
    """

    bus: Bus = field(default_factory=Bus.yutong_zk6105)
    seats: tuple | None = None
    route: Route = None
    routes: tuple = ()
    model: str = "halfcar"
    speeds: tuple = DEFAULT_SPEEDS
    tail: float = 20.0
    options: SolverOptions = SolverOptions()
    criterion: ComfortCriterion = ComfortCriterion()
    extra: dict = field(default_factory=dict)


def _check_keys(section: str, table: dict, allowed: set) -> None:
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ConfigError(
            f"unknown key {section}.{unknown[0]}; allowed keys are {', '.join(sorted(allowed))}"
        )


def _number(section: str, key: str, value, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{section}.{key} must be a number in {unit}, got {value!r}")
    return float(value)


def _bus(table: dict) -> Bus:
    fields_ = {f.name: f for f in dataclasses.fields(Bus)}
    _check_keys("bus", table, set(fields_) | {"preset"})
    base = Bus.preset(table["preset"]) if "preset" in table else Bus.yutong_zk6105()
    changes = {k: v for k, v in table.items() if k != "preset"}
    return base.replace(**changes)


def _feature(section: str, table: dict, base_dir: Path):
    kind = table.get("type")
    if kind not in _FEATURES:
        raise ConfigError(f"{section}.type = {kind!r}; allowed values are {', '.join(_FEATURES)}")
    cls, keys = _FEATURES[kind]
    params = {k: v for k, v in table.items() if k not in ("type", "name", "position")}
    _check_keys(section, params, keys)
    missing = sorted(keys - set(params) - ({"periods"} if kind == "cosine-section" else set()))
    if missing:
        raise ConfigError(f"{section} of type {kind!r} needs {missing[0]}")
    if kind == "profile":
        path = Path(params["file"])
        return Profile.from_csv(path if path.is_absolute() else base_dir / path)
    return cls(**params)


def parse_route(table: dict, base_dir: Path = Path(".")) -> Route:
    """A ``[road]`` table (one feature, or ``features = [...]``) as a :class:`Route`."""
    if "features" in table:
        _check_keys("road", table, {"features", "name"})
        items, names = [], []
        for i, feat in enumerate(table["features"], start=1):
            section = f"road.features[{i}]"
            position = _number(section, "position", feat.get("position", 0.0), "m")
            items.append((position, _feature(section, feat, base_dir)))
            names.append(feat.get("name", f"{feat.get('type')}@{position:g}"))
        return Route(tuple(items), tuple(names))
    _check_keys("road", table, {"type", "name"} | set().union(*(keys for _, keys in _FEATURES.values())))
    return Route.single(_feature("road", table, base_dir), table.get("name", table.get("type")))


def load_config(path=None, *, extra_sections: tuple = ()) -> RunConfig:
    """Read a TOML run configuration (or the defaults when ``path`` is None).

    Parameters
    ----------
    path : str or Path, optional
    extra_sections : tuple of str
        Section names the calling command reads itself; any other unknown section is an error.

    Raises
    ------
    ConfigError, ParameterError
        With a one-line message naming the key and the problem.
    """
    data, base_dir = {}, Path.cwd()
    if path is not None:
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except FileNotFoundError:
            raise ConfigError(f"config file {str(path)!r} not found") from None
        except tomllib.TOMLDecodeError as err:
            raise ConfigError(f"config file {str(path)!r} is not valid TOML: {err}") from None
        except (OSError, UnicodeDecodeError) as err:
            raise ConfigError(f"cannot read config file {str(path)!r}: {err}") from None
        base_dir = path.parent
    _check_keys("config", data, {"bus", "seats", "road", "roads", "run", "comfort", *extra_sections})

    bus = _bus(data.get("bus", {}))

    seats_table = data.get("seats", {})
    _check_keys("seats", seats_table, {"positions"})
    seats = seats_table.get("positions")
    if seats is not None:
        if not isinstance(seats, list):
            raise ConfigError(f"seats.positions must be a list of positions in m, got {seats!r}")
        seats = tuple(seats)
        for pos in seats:
            _number("seats", "positions", pos, "m")

    if "road" in data and "roads" in data:
        raise ConfigError("give either [road] or [[roads]], not both")
    if "roads" in data:
        if not isinstance(data["roads"], list) or not data["roads"]:
            raise ConfigError("[[roads]] must be a non-empty array of road tables")
        routes = tuple(parse_route(table, base_dir) for table in data["roads"])
    else:
        routes = (parse_route(data.get("road", DEFAULT_ROAD), base_dir),)

    run = dict(data.get("run", {}))
    option_keys = {f.name for f in dataclasses.fields(SolverOptions)}
    _check_keys("run", run, {"model", "speeds", "tail"} | option_keys)
    model = run.pop("model", "halfcar")
    if model not in MODELS:
        raise ConfigError(f"run.model = {model!r}; allowed values are {', '.join(sorted(MODELS))}")
    speeds = run.pop("speeds", DEFAULT_SPEEDS)
    if not isinstance(speeds, list | tuple) or not speeds:
        raise ConfigError(f"run.speeds must be a non-empty list of speeds in m/s, got {speeds!r}")
    speeds = tuple(_number("run", "speeds", v, "m/s") for v in speeds)
    for v in speeds:
        if v <= 0:
            raise ConfigError(f"run.speeds contains {v:g} m/s; every speed must be > 0")
        check_speed(v, "run.speeds")
    tail = _number("run", "tail", run.pop("tail", 20.0), "m")
    if tail < 0:
        raise ConfigError(f"run.tail = {tail:g} m must be >= 0")
    options = SolverOptions(**run)

    first, last = bus.body_range
    for pos in seats or ():
        if not first <= pos <= last:
            raise ConfigError(
                f"seats.positions contains {pos!r} m, off the body; allowed range is "
                f"[{first:g}, {last:g}] m behind the front axle"
            )
    if model == "paper" and (bus.c_front or bus.c_rear):
        raise ConfigError("run.model = 'paper' has no dampers: set bus.c_front = bus.c_rear = 0 or use 'halfcar'")
    criterion = ComfortCriterion.from_table(data.get("comfort", {}))
    extra = {name: data[name] for name in extra_sections if name in data}
    return RunConfig(bus, seats, routes[0], routes, model, speeds, tail, options, criterion, extra)
