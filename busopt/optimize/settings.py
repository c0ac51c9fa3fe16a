"""The ``[optimize]`` settings and load cases of :func:`busopt.optimize.optimize`."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import re
import sys
import tempfile
from dataclasses import dataclass, field

from ..bus import Bus, ParameterError
from ..roughness import CLASSES
from ..speed_limit_settings import SpeedLimitSettings
from ..validation import check_keys, number, pair, seat_list, whole
from ..validity import check_speed

OBJECTIVES = ("peak", "comfort", "max-speed-limit", "ride")
#: The EU "road-friendly suspension" limits (Council Directive 96/53/EC, Annex II, points 2.3 and
#: 2.5, defined in its point 3): the sprung mass above an axle vibrates freely at no more than
#: 2.0 Hz, and its mean damping ratio is more than 20 % of critical.
ROAD_FRIENDLY_FREQUENCY_MAX = 2.0  # Hz
ROAD_FRIENDLY_DAMPING_MIN = 0.20  # fraction of critical damping
#: The [optimize] keys that bound the tyres (a model with tyres only, busopt.optimize.problem).
TYRE_CONSTRAINTS = ("dynamic_tyre_load_max", "no_lift_off")
#: Allowed ranges [low, high] of the unitless tolerances of ``[optimize]``.
TOLERANCE_RANGES = {
    "tol": (1e-14, 1e-2),  # IPOPT's tol (scaled NLP error)
    "nlp_reltol": (1e-14, 1e-3),  # the range of run.reltol (busopt.simulate.SOLVER_RANGES)
    "constraint_tolerance": (0.0, 0.1),  # relative excess of a refined value over its bound
}
_LOAD_FIELDS = ("mass", "pitch_inertia", "cg_to_front_axle", "cg_to_rear_axle", "cg_height")


@dataclass(frozen=True)
class LoadCase:
    """A loading of the bus: changed mass properties (the wheelbase stays).

    Parameters
    ----------
    name : str
    changes : tuple of (field, value)
        Bus fields among ``mass`` [kg], ``pitch_inertia`` [kg m^2], ``cg_to_front_axle``,
        ``cg_to_rear_axle`` [m] (their sum must stay the wheelbase), ``cg_height`` [m].
    """

    name: str
    changes: tuple = ()

    def apply(self, bus: Bus) -> Bus:
        changed = bus.replace(**dict(self.changes))
        if abs(changed.wheelbase - bus.wheelbase) > 1e-9:
            raise ParameterError(
                f"optimize.load_cases {self.name!r}: the wheelbase must stay {bus.wheelbase:g} m "
                f"(got {changed.wheelbase:g} m); move the CG with cg_to_front_axle and cg_to_rear_axle together"
            )
        return changed


#: The options every busopt NLP sets (busopt.optimize.nlp), so that a check builds quietly.
_QUIET = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}


def check_nlpsol_options(options: dict) -> None:
    """Raise :class:`ParameterError` naming ``optimize.nlpsol_options.KEY`` for an option that
    ``casadi.nlpsol(..., "ipopt", ...)`` rejects (unknown key, wrong type, value IPOPT refuses).

    Each option is tried alone on a one-variable NLP (construction only, ~8 ms measured), so
    the run's NLPs, built later in worker threads, never meet a bad option. What IPOPT prints
    about a refused value goes into the message instead of stdout. It runs while a config is read,
    before any worker thread exists, so it needs no lock.
    """
    import casadi as ca

    x = ca.MX.sym("x")
    for key, value in options.items():
        with _captured_stdout() as printed:
            try:
                ca.nlpsol("busopt_option_check", "ipopt", {"x": x, "f": x * x}, {**_QUIET, key: value})
                continue
            except RuntimeError as err:
                reason = _casadi_reason(str(err))
            said = " ".join(line.strip() for line in printed().splitlines() if line.strip().startswith("Setting"))
        raise ParameterError(f"optimize.nlpsol_options.{key} = {value!r} is refused by casadi.nlpsol (ipopt): "
                             f"{said or reason}")


def _casadi_reason(message: str) -> str:
    """The informative part of a CasADi error: its lines without source locations and wrappers."""
    lines = [re.sub(r"^.*?\.cpp:\d+:\s*", "", line).strip() for line in message.splitlines()]
    noise = ("Error calling", "Did you mean", ">", "Use print_options", "Assertion")
    lines = [line for line in lines if line and not line.startswith(noise)]
    return " ".join(lines[:2]) or message.strip().splitlines()[0]


@contextlib.contextmanager
def _captured_stdout():
    """Capture what C code prints on file descriptor 1 (IPOPT's messages); yields a reader."""
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile(mode="w+") as sink:
        os.dup2(sink.fileno(), 1)
        try:
            yield lambda: (sink.seek(0), sink.read())[1]
        finally:
            os.dup2(saved, 1)
            os.close(saved)


@dataclass(frozen=True)
class OptimizeSettings:
    """The ``[optimize]`` section. Every key is optional; ``false`` switches a limit off.

    Parameters
    ----------
    objective : {"peak", "comfort", "max-speed-limit", "ride"}
        ``peak`` (default): minimise the peak ``|a|`` [m/s^2] at ``objective_seat`` over all
        scenarios. ``comfort``: minimise the comfort metric (``[comfort]``) at the worst comfort
        seat. ``max-speed-limit``: maximise the recommended speed limit [m/s] on the worst road,
        the criterion, speed range and tolerance being those of ``busopt speed-limit``. ``ride``:
        minimise the exact ensemble a_w [m/s^2] (ISO 2631-1 Wk, :mod:`busopt.spectral`) at
        ``objective_seat`` (default the worst comfort seat) on ISO 8608 roads (every road an
        ``iso8608`` feature) over the speeds and load cases; travel, tyre loads and the comfort
        constraint are bounds on ``ride_sigmas`` standard deviations
        (:mod:`busopt.optimize.ride_design`).
    objective_seat : float or None
        Seat of the ``peak`` objective [m behind the front axle]; default the rear-most listed seat
        (the config's ``[seats]``, else :meth:`Bus.default_seats` as ``simulate``).
    comfort_constraint : bool
        Impose the config's comfort criterion (``[comfort]`` metric and limit, default peak
        ``|a| <= 0.5 m/s^2``) at every comfort seat in every scenario (default false). Off by
        default because the ``peak`` objective already is the comfort measure, and with the paper's
        bus on its road at 4-10 m/s no realistic design gets below the 1.7 m/s^2 the road imposes:
        the 0.5 m/s^2 threshold is infeasible there and fails loudly, while the default run answers
        the paper's question (which ratio is most comfortable) with realistic sag and travel.
    comfort_seats : tuple of float or None
        Seats the comfort criterion applies to; default every listed seat. A rigid body's
        ``|a|`` is linear in the seat position, so only the front-most and rear-most of them can
        be binding: the NLP imposes those two (exact, not an approximation).
    speeds : tuple of float or None
        Scenario speeds [m/s]; default the config's ``run.speeds``.
    load_cases : tuple of LoadCase
        Extra loadings; default only the config's bus. TOML: ``[[optimize.load_cases]]`` tables
        with ``name`` and bus mass fields.
    include_config_load : bool
        Keep the config's bus as a load case besides ``load_cases`` (default true).
    k_front_bounds, k_rear_bounds : (float, float)
        Stiffness bounds [N/m] (default 50 000 to 2 000 000 for either axle).
    free_damping : bool
        Optimise ``c_front`` and ``c_rear`` too (default false: the bus's damping is kept).
    c_front_bounds, c_rear_bounds : (float, float)
        Damping bounds [N s/m] (default 0 to 100 000).
    sag_bounds : (float, float) or None
        Static deflection ``m_axle g / k`` [m] per axle and load case (default 0.05 to 0.25 m,
        i.e. axle frequencies ``sqrt(g/sag)/(2 pi)`` of 2.2 down to 1.0 Hz: 1.0-1.5 Hz is the
        range of bus air suspension, 1.5-2.2 Hz of steel springs; for air springs the sag is the
        equivalent static deflection of the spring rate, not a stroke). The paper's bus at 150 kN/m
        sags 0.26 m at the front and 0.52 m at the rear (0.97 and 0.69 Hz): softer than any bus;
        the city-bus preset sags 0.21 / 0.17 m.
    travel_max : float or None
        Largest suspension deflection ``|z - y|`` [m] at either axle (default 0.08 m, the bump
        travel of bus air suspension, 70-90 mm).
    frequency_bounds : (float, float) or None
        Both undamped body natural frequencies [Hz] (lower mode "bounce", upper "pitch"; the
        ``paper`` model has one); default none.
    dynamic_tyre_load_max : float or None
        Largest dynamic tyre load ``|F - F0| <= r F0`` at either axle, as a fraction ``r`` (> 0) of
        the axle's static tyre load ``F0`` [N], in every scenario (default none). A bound on the
        *peak* over the crossing (a path constraint at every sample, refined between samples), not on
        a standard deviation: TRL's measured dynamic load coefficients (s.d. / static, 0.1-0.3) are
        statistics of long random roads; a single hump is a transient, and its peak is the design
        quantity. Imposed on the unclipped contact demand ``F0 + k_t (y - z_u) + c_t (y' - z_u')``,
        which is the contact force while the wheel touches the road (always, for ``r < 1``) and is
        smooth where the clipped force has a kink; ``model = "halfcar4"`` only.
    no_lift_off : bool
        The wheels never leave the road: contact demand ``>= 0`` at every sample, i.e. the
        unloading ``(F0 - demand) / F0 <= 1`` (default false). The demand, not the clipped force
        ``max(0, demand)``: the constraint is then smooth in the design; ``halfcar4`` only.
    road_friendly : bool
        The EU road-friendly suspension limits (Directive 96/53/EC, Annex II) at both axles and for
        every load case (default false): frequency ``sqrt(K/M - C^2/(4 M^2)) / (2 pi) <= 2.0 Hz``
        and damping ratio ``C / (2 sqrt(K M)) >= 0.20``, with ``M`` the static share of the sprung
        mass on the axle [kg], ``K`` [N/m] and ``C`` [N s/m] the axle's spring and damper between
        road and body (``halfcar``: the suspension; ``halfcar4``: in series with the tyres,
        :func:`busopt.models.halfcar4.ride_rates`; :mod:`busopt.optimize.road_holding`). Not for
        the ``paper`` model (no dampers).
    scan_points : int
        Grid points per stiffness in the batch scan (default 13; the scan runs at reltol 1e-6).
    scan_points_damping : int
        Grid points per damping coefficient in the scan when damping is free (default 3).
    starts : int
        IPOPT starts from the best local minima of the scan (default 5). On the paper's bus at
        6 m/s the global optimum came from the 3rd or 4th best grid minimum (the landscape is
        rough: local minima 0.625, 0.630, 0.634 m/s^2 in different corners of the plane).
        ``max-speed-limit``: trust-region searches (:mod:`busopt.optimize.limit_search`) from the
        best designs of its scan.
    start_from_bus : bool
        Also start IPOPT from the config's bus, clipped into the scan box (the bounds and what the
        sag limits allow) (default false: the scan covers the box; the paper's bus clipped lands
        in the softest corner, where IPOPT needed 100+ iterations to end in a worse local minimum).
        The starting design is reported among the comparisons either way.
    tol : float
        IPOPT's ``tol`` (default 1e-6).
    nlp_reltol : float
        CVODES ``reltol`` of the crossings inside the NLP and its exchange rounds (``abstol`` 1e-2
        of it; the run's own tolerances if they are looser), default 1e-8. The reported objective
        and constraints always come from a fresh simulation at the run's tolerances. At 1e-8 the
        sensitivities are 1.4e-5 (relative) from those at 1e-10 and cost 0.7 of them; on the
        paper's bus at 6 m/s every start ended at the same design as at 1e-10 (objective equal to
        6 digits) in 20 % less time.
    max_iter : int
        IPOPT iterations per start at most, over all exchange rounds (default 100).
    constraint_tolerance : float
        Relative excess of a refined (between-sample) value over its bound still accepted
        (default 1e-3; the NLP imposes bounds at the samples).
    nlpsol_options : dict
        Raw ``casadi.nlpsol`` options (``{"ipopt.print_level": 5}``), merged last.
    speed_limit : SpeedLimitSettings
        The criterion and speed range of ``max-speed-limit`` (the ``[speed_limit]`` section).
    ride_classes : tuple of str or None
        ``ride``: the ISO 8608 classes the design must serve (default each road's own roughness);
        every mean square is proportional to Gd(n0), so the roughest class sets every row.
    ride_sigmas : float
        ``ride``: travel ``ride_sigmas sigma_deflection <= travel_max``, tyre loads ``ride_sigmas
        sigma_F <= dynamic_tyre_load_max F0`` (and ``<= F0`` with ``no_lift_off``), with the
        stationary standard deviations (default 3: 3 sigma, exceeded 0.27 % of the time by a
        Gaussian response; 1 bounds the r.m.s.).
    ride_frequencies : int
        ``ride``: Simpson points of the NLP's quadrature (odd; default 301: r.m.s. within 2.1e-6 of a
        40 001-point grid on the city bus, measured); the reported values use 601 (1.3e-7,
        :data:`busopt.spectral.DEFAULT_FREQUENCIES`). Where two seats are both worst the objective
        has a kink and the quadrature error moves the optimum to first order: city bus, dampers
        free, class C at 8/12/16 m/s, the optimum of 301 points reports 2.7e-6 above that of 601,
        of 201 points 2.6e-4 above (IPOPT 1.18 s, 0.74 s and 1.80 s; measured).
    """

    objective: str = "peak"
    objective_seat: float | None = None
    comfort_constraint: bool = False
    comfort_seats: tuple | None = None
    speeds: tuple | None = None
    load_cases: tuple = ()
    include_config_load: bool = True
    k_front_bounds: tuple = (50_000.0, 2_000_000.0)
    k_rear_bounds: tuple = (50_000.0, 2_000_000.0)
    free_damping: bool = False
    c_front_bounds: tuple = (0.0, 100_000.0)
    c_rear_bounds: tuple = (0.0, 100_000.0)
    sag_bounds: tuple | None = (0.05, 0.25)
    travel_max: float | None = 0.08
    frequency_bounds: tuple | None = None
    dynamic_tyre_load_max: float | None = None
    no_lift_off: bool = False
    road_friendly: bool = False
    scan_points: int = 13
    scan_points_damping: int = 3
    starts: int = 5
    start_from_bus: bool = False
    tol: float = 1e-6
    nlp_reltol: float = 1e-8
    max_iter: int = 100
    constraint_tolerance: float = 1e-3
    nlpsol_options: dict = field(default_factory=dict)
    speed_limit: SpeedLimitSettings = SpeedLimitSettings()
    ride_classes: tuple | None = None
    ride_sigmas: float = 3.0
    ride_frequencies: int = 301

    def __post_init__(self):
        s = "optimize"
        if self.objective not in OBJECTIVES:
            raise ParameterError(f"optimize.objective = {self.objective!r}; allowed values are {', '.join(OBJECTIVES)}")
        if self.objective_seat is not None:
            number(s, "objective_seat", self.objective_seat, "m")
        if self.comfort_seats is not None:
            object.__setattr__(self, "comfort_seats", seat_list(s, self.comfort_seats))
        if self.speeds is not None:
            if not isinstance(self.speeds, (list, tuple)) or not self.speeds:
                raise ParameterError(f"optimize.speeds must be a non-empty list of speeds in m/s, got {self.speeds!r}")
            object.__setattr__(self, "speeds", tuple(number(s, "speeds", v, "m/s", positive=True) for v in self.speeds))
            for v in self.speeds:
                check_speed(v, "optimize.speeds")
        object.__setattr__(self, "k_front_bounds", pair(s, "k_front_bounds", self.k_front_bounds, "N/m", positive=True))
        object.__setattr__(self, "k_rear_bounds", pair(s, "k_rear_bounds", self.k_rear_bounds, "N/m", positive=True))
        object.__setattr__(self, "c_front_bounds", pair(s, "c_front_bounds", self.c_front_bounds, "N s/m", nonnegative=True))
        object.__setattr__(self, "c_rear_bounds", pair(s, "c_rear_bounds", self.c_rear_bounds, "N s/m", nonnegative=True))
        if self.sag_bounds is not None:
            object.__setattr__(self, "sag_bounds", pair(s, "sag_bounds", self.sag_bounds, "m", positive=True))
        if self.travel_max is not None:
            number(s, "travel_max", self.travel_max, "m", positive=True)
        if self.frequency_bounds is not None:
            object.__setattr__(self, "frequency_bounds", pair(s, "frequency_bounds", self.frequency_bounds, "Hz", positive=True))
        if self.dynamic_tyre_load_max is not None:
            number(s, "dynamic_tyre_load_max", self.dynamic_tyre_load_max, "(fraction of the static tyre load)",
                   positive=True)
        for key in ("free_damping", "start_from_bus", "include_config_load", "comfort_constraint", "no_lift_off",
                    "road_friendly"):
            if not isinstance(getattr(self, key), bool):
                raise ParameterError(f"optimize.{key} = {getattr(self, key)!r} must be true or false")
        whole(s, "scan_points", self.scan_points, 2)
        whole(s, "scan_points_damping", self.scan_points_damping, 1)
        whole(s, "starts", self.starts, 0)
        whole(s, "max_iter", self.max_iter, 1)
        if self.starts == 0 and not self.start_from_bus:
            raise ParameterError("optimize.starts = 0 with start_from_bus = false leaves IPOPT no start")
        for key, (low, high) in TOLERANCE_RANGES.items():
            value = number(s, key, getattr(self, key), "")
            if not low <= value <= high:
                raise ParameterError(f"optimize.{key} = {value!r} is outside the allowed range [{low:g}, {high:g}]")
        if not isinstance(self.nlpsol_options, dict):
            raise ParameterError(f"optimize.nlpsol_options must be a table of casadi options, got {self.nlpsol_options!r}")
        check_nlpsol_options(self.nlpsol_options)
        self._check_ride()
        loads = []
        for case in self.load_cases:
            if not isinstance(case, LoadCase):
                raise ParameterError(f"optimize.load_cases entries must be LoadCase, got {case!r}")
            loads.append(case)
        if not loads and not self.include_config_load:
            raise ParameterError("optimize.include_config_load = false needs at least one optimize.load_cases entry")
        object.__setattr__(self, "load_cases", tuple(loads))

    def _check_ride(self) -> None:
        """The ``ride_*`` keys (one line naming the key)."""
        if self.ride_classes is not None:
            if not isinstance(self.ride_classes, (list, tuple)) or not self.ride_classes:
                raise ParameterError(f"optimize.ride_classes must be a non-empty list of ISO 8608 classes, "
                                     f"got {self.ride_classes!r}")
            for name in self.ride_classes:
                if name not in CLASSES:
                    raise ParameterError(f"optimize.ride_classes contains {name!r}; allowed values are "
                                         f"{', '.join(CLASSES)}")
            object.__setattr__(self, "ride_classes", tuple(self.ride_classes))
        number("optimize", "ride_sigmas", self.ride_sigmas, "(standard deviations)", positive=True)
        whole("optimize", "ride_frequencies", self.ride_frequencies, 3)
        if self.ride_frequencies % 2 == 0 or self.ride_frequencies > 200_001:
            raise ParameterError(f"optimize.ride_frequencies = {self.ride_frequencies!r} must be odd and at most 200001")

    @classmethod
    def from_table(cls, table: dict | None, speed_limit: SpeedLimitSettings | None = None) -> "OptimizeSettings":
        """Parse an ``[optimize]`` TOML table; unknown keys are an error.

        ``speed_limit`` (parsed from ``[speed_limit]``) supplies the speed range and tolerance of
        ``max-speed-limit``. A value ``false`` switches ``sag_bounds``, ``travel_max``,
        ``frequency_bounds`` and ``dynamic_tyre_load_max`` off.
        """
        table = dict(table or {})
        names = {f.name for f in dataclasses.fields(cls)} - {"speed_limit"}
        check_keys("optimize", table, names)
        for key in ("sag_bounds", "travel_max", "frequency_bounds", "objective_seat", "dynamic_tyre_load_max"):
            if table.get(key, None) is False:
                table[key] = None
        for key in ("speeds", "comfort_seats", "k_front_bounds", "k_rear_bounds", "c_front_bounds",
                    "c_rear_bounds", "sag_bounds", "frequency_bounds", "ride_classes"):
            if isinstance(table.get(key), list):
                table[key] = tuple(table[key])
        cases = table.get("load_cases", [])
        if not isinstance(cases, list):
            raise ParameterError("optimize.load_cases must be an array of tables ([[optimize.load_cases]])")
        parsed = []
        for i, case in enumerate(cases, start=1):
            where = f"optimize.load_cases[{i}]"
            if not isinstance(case, dict):
                raise ParameterError(f"{where} must be a table with name and bus mass fields")
            check_keys(where, case, {"name", *_LOAD_FIELDS})
            name = case.get("name", f"load {i}")
            changes = tuple((k, Bus.check_field(k, v, where)) for k, v in case.items() if k != "name")
            parsed.append(LoadCase(str(name), changes))
        table["load_cases"] = tuple(parsed)
        return cls(**table, speed_limit=speed_limit or SpeedLimitSettings())

