"""The design problem: scenarios, design variables, bounds, the rows an NLP can bound, and their
numeric evaluation for batches of designs (no NLP here)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..batch import SCAN_RELTOL, Crossing, scan_options
from ..bus import ParameterError
from ..models import check_dampers, contact_length, get_model
from ..models.common import pack, parameter_names, unpack
from ..peaks import hermite_max
from ..simulate import hermite_peak, seat_name
from ..speed_limit import road_names
from ..validation import check_on_body
from .road_holding import check_road_holding, frequency_hz, road_friendly_values  # noqa: F401
from .settings import ROAD_FRIENDLY_DAMPING_MIN, ROAD_FRIENDLY_FREQUENCY_MAX, OptimizeSettings

#: The design variables a run may free, in the order of a design 4-vector.
DESIGN = ("k_front", "k_rear", "c_front", "c_rear")
UNIT = {"k_front": "N/m", "k_rear": "N/m", "c_front": "N s/m", "c_rear": "N s/m", "speed_limit": "m/s"}
#: Entry kinds of sampled series (their values are refined peaks) and of closed-form rows.
SERIES_KINDS = ("comfort", "travel", "tyre-load", "lift-off")
STATIC_KINDS = ("sag", "frequency", "rf-frequency", "rf-damping")


def frequencies(model: str, bus_vector) -> list:
    """Undamped body natural frequencies [Hz], lower then upper, of a parameter vector of ``model``
    (floats or CasADi symbols): the model's own :func:`natural_frequencies`."""
    module = get_model(model)
    return module.natural_frequencies(unpack(module, bus_vector))


def sags(bus_vector, model: str = "halfcar") -> list:
    """Static deflection [m] of the front and the rear axle of a parameter vector of ``model``:
    the model's own :func:`static_sags`."""
    module = get_model(model)
    return module.static_sags(unpack(module, bus_vector))


@dataclass
class Series:
    """One sampled output of one scenario that the NLP bounds: a seat acceleration, a deflection,
    a tyre load (``|value| <= bound``) or a tyre's unloading (``value <= bound``, :attr:`one_sided`)."""

    kind: str  # "objective", "comfort", "travel", "tyre-load" or "lift-off"
    route: int
    scenario: int  # index into the route's scenarios
    quantity: tuple  # ("seat", x_seat), ("deflection" | "tyre_load" | "unloading", "front"/"rear")
    bound: float | None  # comfort limit, travel_max, dynamic_tyre_load_max, 1; None for the objective
    value: float | None = 0.0  # the scenario's speed (None: the variable speed limit)
    load: int = 0

    @property
    def one_sided(self) -> bool:
        """Bounded above only (the unloading ``(F0 - demand) / F0 <= 1``), not in absolute value."""
        return self.quantity[0] == "unloading"

    @property
    def key(self) -> tuple:
        """Identity that survives a rebuild of the series list (max-speed-limit adds speeds)."""
        return (self.kind, self.route, None if self.value is None else round(self.value, 9), self.load, self.quantity)


@dataclass
class Entry:
    """A reported constraint: name, sense, bound and unit; rows of the NLP belong to it."""

    name: str
    kind: str
    sense: str
    bound: float
    unit: str
    series: tuple | None = None  # key of the series (comfort, travel)
    load: int | None = None
    index: int | None = None  # axle / mode / variable index


#: The comfort metrics the optimiser can bound (differentiable through the crossing).
_OPTIMIZER_METRICS = ("peak", "weighted_rms", "vdv")


class Problem:
    """Everything that does not change during a run: scenarios, variables, bounds, constraints."""

    def __init__(self, cfg, settings: OptimizeSettings):
        self.cfg, self.settings = cfg, settings
        self.model = cfg.model
        bus = cfg.bus
        self.L = bus.wheelbase
        self.max_speed = settings.objective == "max-speed-limit"
        sl = settings.speed_limit
        self.criterion = sl.criterion(cfg.criterion) if self.max_speed else cfg.criterion
        self.metric = self.criterion.metric
        if self.metric not in _OPTIMIZER_METRICS or self.criterion.passes != 1:
            # Shock metrics are maxima over time of the weighted samples: no smooth NLP constraint.
            raise ParameterError(
                f"busopt optimize bounds comfort.metric in {', '.join(_OPTIMIZER_METRICS)} (one pass), "
                f"not {self.criterion.describe()!r}; speed-limit and humps take it")
        # The objective's own metric: the peak at one seat, or the criterion's at the worst seat.
        self.objective_metric = self.metric if settings.objective == "comfort" else "peak"
        self._choose_seats(cfg.seat_positions, bus.body_range)
        self.model_module = get_model(self.model)
        check_dampers(self.model_module, bus.c_front, bus.c_rear, "run.model", free=settings.free_damping)
        check_road_holding(self.model_module, settings)
        self.contact_length = contact_length(bus, self.model_module)  # not a design variable
        # Load cases and their parameter vectors.
        loads = ([("config", bus)] if settings.include_config_load else []) + [
            (case.name, case.apply(bus)) for case in settings.load_cases
        ]
        self.load_names = [name for name, _ in loads]
        self.load_vectors = [np.asarray(pack(self.model_module, b), float) for _, b in loads]
        self.set_variables(bus, [b for _, b in loads])
        # Crossings (one per road) and scenarios per road: (speed or fraction, load index).
        self.road_names = road_names(cfg.routes)
        self.crossings_at = self._crossings_at_each_accuracy()
        self.crossings = self.crossings_at["run"]
        # max-speed-limit: one scenario per road and load case, at the limit (speed None).
        self.speeds = (None,) if self.max_speed else tuple(settings.speeds or cfg.speeds)
        self.v_range = (sl.v_min, sl.v_max)
        self.comfort_limit = self.criterion.limit if (self.max_speed or settings.comfort_constraint) else None
        self._build_series()

    def _choose_seats(self, seats, body_range) -> None:
        """The comfort seats (checked on the body), the two that can bind and the objective's
        seats [m behind the front axle]."""
        settings = self.settings
        if self.max_speed:
            comfort_seats = settings.speed_limit.seats or seats
        else:
            comfort_seats = settings.comfort_seats or seats
        if not comfort_seats:
            raise ParameterError("optimize needs at least one seat: set [seats] positions")
        for key, group in (("comfort_seats", comfort_seats), ("objective_seat", (settings.objective_seat,))):
            check_on_body(group, body_range, f"optimize.{key}", range_unit="m")
        self.comfort_seats = tuple(comfort_seats)
        # |a| is linear in the seat position: only the extreme seats can bind.
        self.binding_seats = tuple(sorted({min(comfort_seats), max(comfort_seats)}))
        if settings.objective == "peak":
            self.objective_seats = (settings.objective_seat if settings.objective_seat is not None else max(seats),)
        elif settings.objective == "comfort":
            self.objective_seats = self.binding_seats
        else:
            self.objective_seats = ()

    def set_variables(self, bus, load_buses: list) -> None:
        """The free design variables, their bounds, the start design and the box the scan covers
        (the bounds intersected with what the sag limits allow for every load case's bus)."""
        settings = self.settings
        self.design_names = ["k_front", "k_rear"] + (["c_front", "c_rear"] if settings.free_damping else [])
        bounds = {
            "k_front": settings.k_front_bounds,
            "k_rear": settings.k_rear_bounds,
            "c_front": settings.c_front_bounds,
            "c_rear": settings.c_rear_bounds,
        }
        self.bounds = {name: bounds[name] for name in self.design_names}
        self.start_design = np.array([getattr(bus, name) for name in DESIGN], float)
        self.box = dict(self.bounds)
        if settings.sag_bounds is not None:
            lo_sag, hi_sag = settings.sag_bounds
            for axle, name in enumerate(("k_front", "k_rear")):
                loads_axle = [sags(pack(self.model_module, b, k_front=1.0, k_rear=1.0), self.model)[axle]
                              for b in load_buses]  # m_axle g per load
                k_lo = max(w / hi_sag for w in loads_axle)
                k_hi = min(w / lo_sag for w in loads_axle)
                lo, hi = self.bounds[name]
                if max(lo, k_lo) > min(hi, k_hi):
                    raise ParameterError(
                        f"optimize.sag_bounds [{lo_sag:g}, {hi_sag:g}] m need {name} in [{k_lo:.4g}, {k_hi:.4g}] N/m "
                        f"for every load case, outside optimize.{name}_bounds [{lo:g}, {hi:g}]"
                    )
                self.box[name] = (max(lo, k_lo), min(hi, k_hi))

    def _crossings_at_each_accuracy(self) -> dict:
        """The roads' crossings at each accuracy (``run``, ``nlp``, ``scan``), shared where two
        accuracies have the same options.

        The seeding scan only ranks designs (looser tolerances, and the speed scan's coarser output
        grid: its refined peaks need no run-grid samples) and the NLP only has to find the optimum
        (the run's grid: its rows are samples of it); what is reported is simulated at the run's own.
        """
        cfg = self.cfg
        crossings_at = {}
        accuracies = {"run": cfg.options, "nlp": cfg.options.loosened(self.settings.nlp_reltol),
                      "scan": scan_options(cfg.options, SCAN_RELTOL)}
        for accuracy, options in accuracies.items():
            same = next((c for c in crossings_at.values() if c[0].options == options), None)
            crossings_at[accuracy] = same or [
                Crossing(route, self.L, cfg.tail, self.model, options, name, self.contact_length)
                for name, route in zip(self.road_names, cfg.routes)
            ]
        return crossings_at

    # -- structure ------------------------------------------------------------------------------
    def scenarios(self, r: int) -> list[tuple[float | None, int]]:
        """(speed, load) of every scenario of route ``r``; speed None is the variable limit."""
        return [(v, load) for v in self.speeds for load in range(len(self.load_vectors))]

    def objective_text(self) -> str:
        """The objective in words, for messages and reports."""
        if self.max_speed:
            return "speed limit"
        if self.settings.objective == "peak":
            return f"peak |a| at {seat_name(self.objective_seats[0])}"
        return f"{self.criterion.describe().split(' <=')[0]} at the worst seat"

    def objective_unit(self) -> str:
        if self.max_speed:
            return "m/s"
        return "m/s^2" if self.objective_metric == "peak" else self.criterion.unit

    def scenario_label(self, r: int, j: int, v_lim: float | None = None) -> str:
        value, load = self.scenarios(r)[j]
        if value is None:
            text = f"{self.road_names[r]} at the limit" + (f" {v_lim:.4g} m/s" if v_lim is not None else "")
        else:
            text = f"{self.road_names[r]} at {value:.4g} m/s"
        return text + (f" ({self.load_names[load]})" if len(self.load_vectors) > 1 else "")

    def _build_series(self):
        s = self.settings
        self.series: list[Series] = []
        self.entries: list[Entry] = []
        same = self.objective_metric == self.metric
        comfort_rows = [x for x in self.binding_seats if not (same and x in self.objective_seats)]
        comfort_q = "seat" if self.metric == "peak" else "metric"
        objective_q = "seat" if self.objective_metric == "peak" else "metric"
        for r in range(len(self.crossings)):
            for j, (value, load) in enumerate(self.scenarios(r)):
                for x in self.objective_seats:
                    self.series.append(Series("objective", r, j, (objective_q, x), None, value, load))
                if self.comfort_limit is not None:
                    for x in comfort_rows:
                        self.series.append(Series("comfort", r, j, (comfort_q, x), self.comfort_limit, value, load))
                for axle in ("front", "rear"):
                    if s.travel_max is not None:
                        self.series.append(Series("travel", r, j, ("deflection", axle), s.travel_max, value, load))
                    if s.dynamic_tyre_load_max is not None:
                        self.series.append(Series("tyre-load", r, j, ("tyre_load", axle), s.dynamic_tyre_load_max,
                                                  value, load))
                    if s.no_lift_off:
                        self.series.append(Series("lift-off", r, j, ("unloading", axle), 1.0, value, load))
        self.series_index = {ser.key: k for k, ser in enumerate(self.series)}
        # Reported entries (for max-speed-limit they are labelled at the optimum's speeds later).
        label = self.criterion.describe().split(" <=")[0]
        if self.comfort_limit is not None and same and set(self.objective_seats) & set(self.binding_seats):
            self.entries.append(Entry(
                f"comfort: {label} at {', '.join(seat_name(x) for x in self.objective_seats)}, "
                "every scenario", "comfort-objective", "<=", self.comfort_limit, self.criterion.unit))
        for k, ser in enumerate(self.series):
            if ser.kind == "comfort":
                name = f"comfort: {label} at {seat_name(ser.quantity[1])}"
            elif ser.kind == "travel":
                name = f"travel: |deflection| at the {ser.quantity[1]} axle"
            elif ser.kind == "tyre-load":
                name = f"dynamic tyre load: |F - F0| / F0 at the {ser.quantity[1]} axle"
            elif ser.kind == "lift-off":
                name = f"no lift-off: unloading (F0 - F) / F0 at the {ser.quantity[1]} axle"
            else:
                continue
            unit = {"comfort": self.criterion.unit, "travel": "m"}.get(ser.kind, "1")
            self.entries.append(Entry(name, ser.kind, "<=", ser.bound, unit, ser.key))
        self.add_design_entries()

    def add_design_entries(self) -> None:
        """The closed-form entries per load case (sag, natural frequencies, road-friendly limits)
        and the variable bounds."""
        s = self.settings
        multi = len(self.load_vectors) > 1
        for load, lname in enumerate(self.load_names):
            suffix = f" ({lname})" if multi else ""
            if s.sag_bounds is not None:
                for axle, side in enumerate(("front", "rear")):
                    self.entries.append(Entry(f"sag {side} axle{suffix}", "sag", ">=", s.sag_bounds[0], "m", load=load, index=axle))
                    self.entries.append(Entry(f"sag {side} axle{suffix}", "sag", "<=", s.sag_bounds[1], "m", load=load, index=axle))
            if s.frequency_bounds is not None:
                for mode, mname in enumerate(("bounce (lower mode)", "pitch (upper mode)")):
                    self.entries.append(Entry(f"natural frequency {mname}{suffix}", "frequency", ">=", s.frequency_bounds[0], "Hz", load=load, index=mode))
                    self.entries.append(Entry(f"natural frequency {mname}{suffix}", "frequency", "<=", s.frequency_bounds[1], "Hz", load=load, index=mode))
            if s.road_friendly:  # EU Directive 96/53/EC, Annex II (busopt.optimize.road_holding)
                for axle, side in enumerate(("front", "rear")):
                    self.entries.append(Entry(f"road-friendly: sprung-mass frequency {side} axle{suffix}", "rf-frequency",
                                              "<=", ROAD_FRIENDLY_FREQUENCY_MAX, "Hz", load=load, index=axle))
                    self.entries.append(Entry(f"road-friendly: damping ratio (of critical) {side} axle{suffix}",
                                              "rf-damping", ">=", ROAD_FRIENDLY_DAMPING_MIN, "1", load=load, index=axle))
        for i, name in enumerate(self.design_names):
            lo, hi = self.bounds[name]
            self.entries.append(Entry(f"bound {name}", "bound", ">=", lo, UNIT[name], index=i))
            self.entries.append(Entry(f"bound {name}", "bound", "<=", hi, UNIT[name], index=i))
        if self.max_speed:
            self.entries.append(Entry("bound speed_limit", "bound-v", ">=", self.v_range[0], "m/s"))
            self.entries.append(Entry("bound speed_limit", "bound-v", "<=", self.v_range[1], "m/s"))

    # -- designs ---------------------------------------------------------------------------------
    def full_design(self, values) -> np.ndarray:
        """The 4-vector (k_front, k_rear, c_front, c_rear) [SI] of free-variable values."""
        design = self.start_design.copy()
        for name, value in zip(self.design_names, values):
            design[DESIGN.index(name)] = value
        return design

    def bus_vector(self, design, load: int):
        """Parameter vector of a design (numbers or CasADi symbols) under a load case."""
        base = self.load_vectors[load]
        values = {name: design[i] for i, name in enumerate(DESIGN)}
        parts = [values.get(name, base[i]) for i, name in enumerate(parameter_names(self.model_module))]
        if any(isinstance(p, ca.MX) for p in parts):
            return ca.vertcat(*parts)
        return np.asarray(parts, float)

    def scenario_speed(self, r: int, j: int, v_lim=None):
        value, _ = self.scenarios(r)[j]
        return v_lim if value is None else value

    # -- numeric evaluation ----------------------------------------------------------------------
    def simulate_designs(self, designs, v_lims=None, accuracy: str = "run") -> list:
        """Every scenario of every route for a batch of designs: per route ``Y[row, design, scenario, sample]``.

        ``accuracy``: ``run`` (the config's tolerances), ``nlp`` (``settings.nlp_reltol``) or ``scan``
        (:data:`busopt.speed_limit.SCAN_RELTOL`).
        """
        designs = np.atleast_2d(np.asarray(designs, float))
        n = designs.shape[0]
        out = []
        for r, crossing in enumerate(self.crossings_at[accuracy]):
            scen = self.scenarios(r)
            B = np.stack([self.bus_vector(d, load) for d in designs for (_, load) in scen], axis=1)
            V = np.array([
                self.scenario_speed(r, j, None if v_lims is None else v_lims[i])
                for i in range(n) for j in range(len(scen))
            ])
            Y = crossing.evaluate(B, V)
            M = None
            if self.metric_seats:
                M = crossing.comfort(B, V, self.metric_seats, self.metric).reshape(len(self.metric_seats), n, len(scen))
            out.append((Y.reshape(Y.shape[0], n, len(scen), crossing.n_samples), V.reshape(n, len(scen)), M))
        return out

    @property
    def metric_seats(self) -> tuple:
        """Seats whose ISO metric (``weighted_rms``/``vdv``) some series needs, in a fixed order."""
        return tuple(sorted({ser.quantity[1] for ser in self.series if ser.quantity[0] == "metric"}))

    def series_values(self, sims, k: int, refined: bool, accuracy: str = "run") -> tuple[np.ndarray, np.ndarray]:
        """Sampled values ``(design, sample)`` of series ``k`` and its refined peak per design, from
        ``sims`` simulated at ``accuracy`` (the scan has its own output grid; "run" and "nlp" share
        the run's)."""
        ser = self.series[k]
        Y, V, M = sims[ser.route]
        if ser.quantity[0] == "metric":  # a whole-crossing metric: one value per crossing
            f = M[self.metric_seats.index(ser.quantity[1]), :, ser.scenario][:, None]
            return f, f[:, 0].copy()
        crossing = self.crossings_at[accuracy][ser.route]
        Yj = Y[:, :, ser.scenario, :]
        if ser.quantity[0] == "seat":
            f, df = crossing.seat_motion(Yj, ser.quantity[1])
        elif ser.quantity[0] == "deflection":
            f, df = crossing.deflection(Yj, ser.quantity[1])
        else:
            f, df = crossing.tyre_load(Yj, ser.quantity[1])
            f, df = (-f, -df) if ser.one_sided else (f, df)  # unloading = -(demand - F0) / F0
        if not refined:
            return f, np.max(f if ser.one_sided else np.abs(f), axis=-1)
        t = crossing.times(V[:, ser.scenario])
        return f, (hermite_max if ser.one_sided else hermite_peak)(t, f, df, crossing.runs)

    def static_values(self, designs) -> dict:
        """Sag [m], natural frequencies [Hz] and (``road_friendly``) the directive's frequency [Hz]
        and damping ratio per design, load case and axle/mode."""
        designs = np.atleast_2d(designs)
        loads = range(len(self.load_vectors))
        sag = np.array([[sags(self.bus_vector(d, load), self.model) for load in loads] for d in designs])
        freq = np.array([[frequencies(self.model, self.bus_vector(d, load)) for load in loads] for d in designs])
        out = {"sag": sag, "frequency": freq}
        if self.settings.road_friendly:
            rf = [[road_friendly_values(self.model_module, self.bus_vector(d, load)) for load in loads] for d in designs]
            out["rf-frequency"] = frequency_hz([[v["frequency_squared"] for v in row] for row in rf])
            out["rf-damping"] = np.array([[v["damping"] for v in row] for row in rf], float)
        return out

    def assess(self, designs, v_lims=None, sims=None, accuracy: str = "run") -> dict:
        """Refined objective and every constraint's value for a batch of designs (no NLP); ``sims``,
        if given, simulated at ``accuracy``."""
        designs = np.atleast_2d(np.asarray(designs, float))
        sims = sims if sims is not None else self.simulate_designs(designs, v_lims, accuracy)
        peaks = np.stack([self.series_values(sims, k, True, accuracy)[1] for k in range(len(self.series))], axis=1) \
            if self.series else np.zeros((designs.shape[0], 0))
        values = np.zeros((designs.shape[0], len(self.entries)))
        self._static_entries(designs, values)
        objective_series = [k for k, s in enumerate(self.series) if s.kind == "objective"]
        for e, entry in enumerate(self.entries):
            if entry.kind == "comfort-objective":
                values[:, e] = peaks[:, objective_series].max(axis=1)
            elif entry.kind in SERIES_KINDS:
                values[:, e] = peaks[:, self.series_index[entry.series]]
            elif entry.kind == "bound-v":
                values[:, e] = v_lims if v_lims is not None else np.nan
        objective = peaks[:, objective_series].max(axis=1) if objective_series else np.full(designs.shape[0], np.nan)
        return {"objective": objective, "values": values, "violation": self.violation(values), "peaks": peaks}

    def static_violation(self, designs) -> np.ndarray:
        """Relative violation of the sag, frequency and bound entries only (no simulation)."""
        designs = np.atleast_2d(np.asarray(designs, float))
        values = np.zeros((designs.shape[0], len(self.entries)))
        keep = self._static_entries(designs, values)
        return self.violation(values)[:, keep]

    def _static_entries(self, designs, values) -> list[int]:
        """Write the sag, frequency and bound entries of ``designs`` into ``values`` (design,
        entry); return their entry indices."""
        static = self.static_values(designs)
        filled = []
        for e, entry in enumerate(self.entries):
            if entry.kind in STATIC_KINDS:
                values[:, e] = static[entry.kind][:, entry.load, entry.index]
            elif entry.kind == "bound":
                values[:, e] = designs[:, DESIGN.index(self.design_names[entry.index])]
            else:
                continue
            filled.append(e)
        return filled

    def violation(self, values) -> np.ndarray:
        """Relative violation of every entry (positive = violated), ``(design, entry)``."""
        out = np.zeros_like(values)
        for e, entry in enumerate(self.entries):
            scale = max(abs(entry.bound), 1e-12)
            if entry.sense == "<=":
                out[:, e] = (values[:, e] - entry.bound) / scale
            else:
                out[:, e] = (entry.bound - values[:, e]) / scale
        return out

