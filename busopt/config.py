"""TOML run configurations: parsed, checked key by key, turned into busopt objects.

Every key a section does not know is an error (a typo never falls back silently to a default).
Every command reads the same file: each section is checked whichever command runs (a typo in
``[optimize]`` stops ``busopt simulate`` too), and each command uses the sections it needs.
Without a file the paper's defaults apply: the Yutong bus on the paper's cosine section.
``--set section.key=value`` overrides (:func:`parse_override`) are merged into the file's tables
before any of this, so an error in one names its key like an error in the file.
"""

from __future__ import annotations

import copy
import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .bus import Bus, ParameterError
from .comfort import ComfortCriterion
from .hump_limits import HumpSettings
from .humps import catalogue_names, standard_hump
from .models import MODELS, check_dampers, check_tyre_fields
from .optimize.road_holding import check_road_holding
from .optimize.settings import OptimizeSettings
from .road import Bump, CosineSection, Hump, ParabolicHump, Profile, Route, Table
from .ride_monte_carlo import RideSettings
from .roughness import Iso8608Road, check_wheelbase
from .simulate import SolverOptions
from .validation import check_keys, check_on_body, number
from .validity import check_speed
from .speed_limit_settings import SpeedLimitSettings
from .sensitivity.settings import SensitivitySettings
from .sweep.spec import SweepSpec

__all__ = ["ConfigError", "RunConfig", "load_config", "parse_route", "parse_override", "apply_overrides",
           "DEFAULT_ROAD", "DEFAULT_COMPARISONS", "PAPER_REAR_SEAT_CLAIM",
           "SECTIONS"]


class ConfigError(ParameterError):
    """A configuration file cannot be used as written (the message says where and why)."""


#: The paper's section as busopt runs it by default. h = 0.03 m follows from the paper's tables
#: (front net displacement ~2h = 6 cm). s is never given: 10.6 m is the wavelength at which the
#: paper's Eq. 11 (k = 150 kN/m per axle, m = 12 t, b = 6 m, c = 3 m: omega = 4.74 rad/s) resonates
#: at 8 m/s, the speed at which the paper reports resonance (s = 2 pi v / omega). Two full waves
#: make the section (21.2 m) longer than the wheelbase, as the paper's condition II requires.
DEFAULT_ROAD = {"type": "cosine-section", "amplitude": 0.03, "wavelength": 10.6, "periods": 2}
DEFAULT_SPEEDS = (4.0, 6.0, 8.0, 10.0)
#: How ``busopt comfort`` names the advice its rear-seat verdict tests (the ``claim`` of
#: :func:`busopt.comfort.run_comfort`): the paper's, as the defaults are the paper's case.
PAPER_REAR_SEAT_CLAIM = "the paper's advice 'avoid the rear seats'"
#: The designs ``busopt optimize`` reports beside its optimum, (name, k_front, k_rear) [N/m]: the
#: paper's Table 6 stiffness groups, as the default bus and road are the paper's. The library
#: (:func:`busopt.optimize.run_optimize`) takes such a list and knows none itself.
DEFAULT_COMPARISONS = (
    ("paper low ratio 150/100 kN/m", 150_000.0, 100_000.0),
    ("paper medium ratio 150/150 kN/m", 150_000.0, 150_000.0),
    ("paper high ratio 100/150 kN/m", 100_000.0, 150_000.0),
)
#: Every top-level table a config may hold; every command accepts all of them.
SECTIONS = ("bus", "seats", "road", "roads", "run", "comfort", "speed_limit", "optimize", "humps",
            "sensitivity", "ride", "sweep")

_FEATURES = {
    "cosine-section": (CosineSection, {"amplitude", "wavelength", "periods"}),
    "bump": (Bump, {"height", "length"}),
    "hump": (Hump, {"height", "chord"}),
    "table": (Table, {"height", "ramp_length", "plateau_length"}),
    "parabolic-hump": (ParabolicHump, {"height", "length"}),
    "profile": (Profile, {"file"}),
    "iso8608": (Iso8608Road.from_table, {"length", "class", "gd", "waviness", "seed", "band"}),
}
#: Keys a feature type may leave out (its defaults); every other key of ``_FEATURES`` is required.
_OPTIONAL = {"cosine-section": {"periods"}, "iso8608": {"class", "gd", "waviness", "seed", "band"}}


@dataclass(frozen=True)
class RunConfig:
    """Everything a run needs, validated.

    Attributes
    ----------
    bus : Bus
    seats : tuple or None
        Seat positions as written [m behind the front axle]; None when the config has no
        ``[seats]`` (``simulate``, ``speed-limit`` and ``optimize`` then use
        :meth:`Bus.default_seats`, see :attr:`seat_positions`; ``comfort`` uses seat rows).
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
        The ``[speed_limit]``, ``[optimize]`` and ``[sensitivity]`` tables as written (those present).
    speed_limit : SpeedLimitSettings or None
        The ``[speed_limit]`` section, checked (defaults when absent); None only when a RunConfig is
        built by hand.
    optimize : OptimizeSettings or None
        The ``[optimize]`` section, checked, with ``speed_limit`` inside it (defaults when absent).
    sensitivity : SensitivitySettings or None
        The ``[sensitivity]`` section, checked (defaults when absent); parameter names and ranges
        are checked against the bus and roads when ``busopt sensitivity`` runs.
    humps : HumpSettings or None
        The ``[humps]`` section of ``busopt humps``, checked (defaults when absent).
    bus_name : str
        How reports name the bus: its preset, ``" (edited)"`` after it when ``[bus]`` changes fields.
    ride : RideSettings or None
        The ``[ride]`` section of ``busopt ride``, checked (defaults when absent).
    defaulted : tuple of str
        The sections the config did not have that a command's own defaults supplied
        (:func:`load_config`'s ``defaults``), for the command to say so.
    sweep : SweepSpec or None
        The ``[sweep]`` section of ``busopt sweep``, checked; None when absent.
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
    speed_limit: SpeedLimitSettings | None = None
    optimize: OptimizeSettings | None = None
    sensitivity: SensitivitySettings | None = None
    humps: HumpSettings | None = None
    bus_name: str = "yutong-zk6105"
    ride: RideSettings | None = None
    defaulted: tuple = ()
    sweep: SweepSpec | None = None

    @property
    def seat_positions(self) -> tuple:
        """The seats a run reports [m behind the front axle]: ``seats``, else the bus's default seats."""
        return tuple(self.seats) if self.seats is not None else self.bus.default_seats()


# The shared checks (busopt.validation), raising ConfigError: the error is the file's.
def _check_keys(section: str, table: dict, allowed: set) -> None:
    check_keys(section, table, allowed, error=ConfigError)


def _number(section: str, key: str, value, unit: str) -> float:
    return number(section, key, value, unit, error=ConfigError)


def _bus(table: dict) -> Bus:
    fields_ = {f.name: f for f in dataclasses.fields(Bus)}
    _check_keys("bus", table, set(fields_) | {"preset"})
    base = Bus.preset(table["preset"]) if "preset" in table else Bus.yutong_zk6105()
    changes = {k: v for k, v in table.items() if k != "preset"}
    return base.replace(**changes)


def _bus_name(table: dict) -> str:
    name = table.get("preset", "yutong-zk6105")
    return name + (" (edited)" if set(table) - {"preset"} else "")


def _feature(section: str, table: dict, base_dir: Path):
    kind = table.get("type")
    if kind == "standard":  # a catalogue entry, by name (busopt humps --list)
        _check_keys(section, table, {"type", "name", "position"})
        if "name" not in table:
            raise ConfigError(f"{section} of type 'standard' needs name (one of {', '.join(catalogue_names())})")
        return standard_hump(table["name"]).feature
    if kind not in _FEATURES:
        raise ConfigError(f"{section}.type = {kind!r}; allowed values are {', '.join(_FEATURES)}, standard")
    cls, keys = _FEATURES[kind]
    params = {k: v for k, v in table.items() if k not in ("type", "name", "position")}
    _check_keys(section, params, keys)
    missing = sorted(keys - set(params) - _OPTIONAL.get(kind, set()))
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


def parse_override(text: str) -> tuple[tuple, object]:
    """One ``--set`` argument ``section.key=value`` as (key path, value).

    The key path is a dotted TOML key of at least two parts (``run.speeds``,
    ``optimize.nlpsol_options."ipopt.print_level"``); the value is a TOML value (``14000``,
    ``[5, 6]``, ``"city-bus-12m"``, ``false``). A bare word that is not TOML (``city-bus-12m``, as
    the shell leaves ``"city-bus-12m"``) is taken as a string; a value that starts like an array,
    table or string but is not valid TOML is an error.

    Raises
    ------
    ConfigError
        One line quoting the argument.
    """
    key, sep, value = text.partition("=")
    key, value = key.strip(), value.strip()
    if not sep or not key or not value or "\n" in text:
        raise ConfigError(f"--set {text!r}: expected SECTION.KEY=VALUE, e.g. --set bus.mass=14000")
    try:
        tree = tomllib.loads(f"{key} = 0")
    except tomllib.TOMLDecodeError:
        raise ConfigError(f"--set {text!r}: {key!r} is not a dotted key such as run.speeds") from None
    path = []
    while isinstance(tree, dict):
        (name, tree), = tree.items()
        path.append(name)
    if len(path) < 2:
        raise ConfigError(f"--set {text!r}: give SECTION.KEY (e.g. run.{key}), not a whole section")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError as err:
        if value[0] in "[{\"'":
            raise ConfigError(f"--set {text!r}: {value!r} is not a TOML value ({err})") from None
        parsed = value
    return tuple(path), parsed


def apply_overrides(data: dict, overrides) -> dict:
    """``data`` (parsed TOML) with ``--set`` overrides merged in; ``data`` itself is not changed.

    Each override replaces one value (a whole array too: ``run.speeds=[5,6]``), creating the tables
    on its path. Without ``[road]`` and ``[[roads]]`` a ``road.KEY`` override edits the default road,
    unless it sets ``road.type`` or ``road.features`` (a new road). Arrays of tables (``[[roads]]``,
    ``[[optimize.load_cases]]``) can be replaced only as a whole.

    Parameters
    ----------
    data : dict
    overrides : iterable of str
        ``section.key=value`` strings (:func:`parse_override`).
    """
    parsed = [(parse_override(text), text) for text in overrides]
    merged = _copy_tables(data)
    if "road" not in merged and "roads" not in merged:
        road_keys = {path[1] for (path, _), _ in parsed if path[0] == "road"}
        if road_keys and not road_keys & {"type", "features"}:
            merged["road"] = dict(DEFAULT_ROAD)
    for (path, value), text in parsed:
        table = merged
        for depth, name in enumerate(path[:-1]):
            table = table.setdefault(name, {})
            if not isinstance(table, dict):
                where = ".".join(path[: depth + 1])
                raise ConfigError(f"--set {text!r}: {where} is not a table, it can only be replaced as a whole")
        table[path[-1]] = value
    return merged


def _copy_tables(data: dict) -> dict:
    """A copy of nested tables (the leaves are shared), so that overrides leave the input alone."""
    return {k: _copy_tables(v) if isinstance(v, dict) else v for k, v in data.items()}


def load_config(path=None, *, overrides=(), defaults=None) -> RunConfig:
    """Read a TOML run configuration (or the defaults when ``path`` is None).

    Every section of :data:`SECTIONS` is accepted and checked, whichever command reads the config.

    Parameters
    ----------
    path : str or Path, optional
    overrides : iterable of str
        ``section.key=value`` strings (the CLI's ``--set``), merged into the file's tables before
        they are checked (:func:`apply_overrides`).
    defaults : dict, optional
        A command's own tables for the sections the file does not have (``busopt ride``: a random
        road and a damped bus), each whole; ``road`` only when the file has no ``[[roads]]``. The
        overrides then edit them (``--set road.class=D``). :attr:`RunConfig.defaulted` names them.

    Raises
    ------
    ConfigError, ParameterError
        With a one-line message naming the key and the problem.
    """
    data, base_dir = ({}, Path.cwd()) if path is None else (_read(Path(path)), Path(path).parent)
    defaulted = tuple(name for name in (defaults or {}) if name not in data and not (name == "road" and "roads" in data))
    data = apply_overrides({**data, **{name: copy.deepcopy(defaults[name]) for name in defaulted}}, overrides)
    _check_keys("config", data, set(SECTIONS))
    for name in SECTIONS:
        if name in data and not isinstance(data[name], list if name == "roads" else dict):
            kind = "an array of tables [[roads]]" if name == "roads" else f"a table [{name}]"
            raise ConfigError(f"{name} must be {kind}, got {data[name]!r}")

    bus = _bus(data.get("bus", {}))
    seats = _seat_positions(data.get("seats", {}))
    routes = _routes(data, base_dir)
    model, speeds, tail, options = _run(dict(data.get("run", {})))
    check_on_body(seats or (), bus.body_range, "seats.positions", error=ConfigError)
    for route in routes:
        check_wheelbase(route, bus.wheelbase)
    try:
        check_dampers(MODELS[model], bus.c_front, bus.c_rear, "run.model")
        check_tyre_fields(MODELS[model], data.get("bus", {}), "run.model")
    except ParameterError as err:
        raise ConfigError(str(err)) from None
    criterion = ComfortCriterion.from_table(data.get("comfort", {}))
    speed_limit = SpeedLimitSettings.from_table(data.get("speed_limit"))
    optimize = OptimizeSettings.from_table(data.get("optimize"), speed_limit)
    try:  # [optimize] keys the model cannot honour stop every command, as a tyre field in [bus] does
        check_road_holding(MODELS[model], optimize)
    except ParameterError as err:
        raise ConfigError(str(err)) from None
    try:
        sensitivity = SensitivitySettings.from_table(data.get("sensitivity"))
    except ParameterError as err:
        raise ConfigError(str(err)) from None
    extra = {name: data[name] for name in ("speed_limit", "optimize", "sensitivity") if name in data}
    humps = HumpSettings.from_table(data.get("humps"))
    return RunConfig(bus, seats, routes[0], routes, model, speeds, tail, options, criterion, extra,
                     speed_limit, optimize, sensitivity, humps, _bus_name(data.get("bus", {})),
                     RideSettings.from_table(data.get("ride")), defaulted,
                     _sweep(data.get("sweep"), base_dir))


def _sweep(table, base_dir: Path):
    """``[sweep]`` (None without it); its errors are the file's."""
    try:
        return SweepSpec.from_table(table, base_dir)
    except ParameterError as err:
        raise ConfigError(str(err)) from None


def _read(path: Path) -> dict:
    """The TOML tables of the file at ``path`` (a ConfigError names the file when it cannot be used)."""
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"config file {str(path)!r} not found") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"config file {str(path)!r} is not valid TOML: {err}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"cannot read config file {str(path)!r}: {err}") from None


def _seat_positions(table: dict) -> tuple | None:
    """``[seats] positions`` as a tuple of numbers [m], or None without it (on the body: checked later)."""
    _check_keys("seats", table, {"positions"})
    seats = table.get("positions")
    if seats is None:
        return None
    if not isinstance(seats, list):
        raise ConfigError(f"seats.positions must be a list of positions in m, got {seats!r}")
    seats = tuple(seats)
    for pos in seats:
        _number("seats", "positions", pos, "m")
    return seats


def _routes(data: dict, base_dir: Path) -> tuple:
    """The config's roads: ``[[roads]]``, else ``[road]``, else :data:`DEFAULT_ROAD`."""
    if "road" in data and "roads" in data:
        raise ConfigError("give either [road] or [[roads]], not both")
    if "roads" not in data:
        return (parse_route(data.get("road", DEFAULT_ROAD), base_dir),)
    if not isinstance(data["roads"], list) or not data["roads"]:
        raise ConfigError("[[roads]] must be a non-empty array of road tables")
    for i, table in enumerate(data["roads"], start=1):
        if not isinstance(table, dict):
            raise ConfigError(f"roads[{i}] must be a road table ([[roads]]), got {table!r}")
    return tuple(parse_route(table, base_dir) for table in data["roads"])


def _run(run: dict) -> tuple:
    """The ``[run]`` table (a copy; its keys are consumed) as (model, speeds [m/s], tail [m], SolverOptions)."""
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
    return model, speeds, tail, SolverOptions(**run)
