"""The ``[sweep]`` section: which parameters vary (a grid or samples), which outputs each row gets.

A sweep is a table of rows, one crossing per row and road: each row sets some :class:`Bus` fields
and the speed, the other fields keep the config's bus; ``road.<field>`` columns set a field of the
config's single road feature; a grid may also name roads (catalogue humps or profile files:
``road``) and load cases (``load_case``), a row holding the index of its name. With the outputs
of :data:`LIMIT_OUTPUTS` (:data:`OPTIMUM_OUTPUTS`) each row is a speed-limit search (an
optimisation) instead (no speed column). The rows come from a grid (the Cartesian
product of each parameter's values, the last parameter varying fastest) or from samples (uniform
random with a seed, the unscrambled Sobol sequence (SALib's points), or a CSV file of rows). Without
``speed`` among the parameters, every row is crossed with ``run.speeds`` (speed varies fastest).

.. code-block:: toml

    [sweep]
    outputs = ["peak_acceleration@9.0", "weighted_rms@9.0", "peak_deflection@front_axle"]
    chunk = 256                                  # rows per task

    [sweep.grid]                                 # or [sweep.samples]
    k_front = { linspace = [1.0e5, 2.0e5, 5] }   # N/m
    k_rear = { geomspace = [1.0e5, 4.0e5, 3] }
    speed = [4.0, 8.0]                           # m/s, a plain list of values
    # "road.height" = [0.05, 0.075]              # m, a field of the [road] feature (not with road names)
    road = ["uk-round-top-75", "bump.csv"]       # names: catalogue humps, profile files
    load_case = ["empty", "full"]                # names: the preset's load cases

    # [sweep.samples]
    # method = "sobol"                           # random | sobol | csv
    # n = 1024
    # seed = 0                                   # random only
    # ranges = { k_front = [1.0e5, 2.0e5], speed = [4.0, 12.0] }
    # file = "rows.csv"                          # csv only: a header of parameter names
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..bus import Bus, ParameterError
from ..sensitivity.samples import Criterion
from ..validation import check_keys, choice, number, pair, whole
from ..validity import check_speed

__all__ = ["SweepSpec", "CHOICES", "LIMIT_OUTPUTS", "OPTIMUM_OUTPUTS", "ROAD_PREFIX", "parse_output", "sweep_rows", "Rows", "ArrayRows",
           "SpecRows", "DEFAULT_CHUNK"]

#: Rows per task. Measured (benchmarks/bench_sweep.py, 10^4 crossings, busopt's LocalCluster on the
#: 2-core machine): a worker waits ~5-45 ms between two tasks (Dask's round trip), which at 64 rows
#: (~70 ms a task) left each of 2 workers idle ~20 % of the time (2 workers 1.58x one); at 256
#: 1.78x (idle), and every engine ~10-20 % less CPU a crossing (stacks of 50 instead of 32).
DEFAULT_CHUNK = 256
_METHODS = ("random", "sobol", "csv")
#: Largest number of rows a sweep may hold (10^8 rows x 8 columns: 6.4 GB of float64 in memory).
MAX_ROWS = 100_000_000
#: Parameters that take names, not numbers (grid only); a row holds the index of its name.
CHOICES = {"road": "catalogue humps of `busopt humps --list`, or profile CSV files",
           "load_case": "load cases of the bus preset, e.g. empty, seated, full"}
#: Outputs of a speed-limit sweep (one search of :func:`busopt.speed_limit.speed_limits` per row
#: and road, under the ``[speed_limit]`` criterion): the recommended limit [m/s] (NaN when ``v_min``
#: is already uncomfortable: the row is then ``failed`` with the search's message) and the
#: criterion at ``v_min`` (the criterion's unit).
LIMIT_OUTPUTS = ("recommended_limit", "criterion_at_v_min")
#: Outputs of an optimisation sweep (one :func:`busopt.optimize.optimize` per row, under
#: ``[optimize]``): the objective (its unit) and the design found [N/m, N s/m].
OPTIMUM_OUTPUTS = ("optimum.objective", "optimum.k_front", "optimum.k_rear", "optimum.c_front", "optimum.c_rear")
#: The outputs that make each row a search (no speed column, not crossed with speeds), by kind.
SEARCH_OUTPUTS = {"limit": LIMIT_OUTPUTS, "optimum": OPTIMUM_OUTPUTS}
#: A road feature field as a parameter: ``road.<field>`` of the config's single road feature, the
#: name of :mod:`busopt.sensitivity.parameters` (checked against the road when the sweep is set up).
ROAD_PREFIX = "road."
#: Rows hashed at a time by :meth:`Rows.sha256` (3 MB of a 6-column sweep).
HASH_BLOCK = 65_536


@dataclass(frozen=True)
class SweepSpec:
    """The ``[sweep]`` section, checked.

    Attributes
    ----------
    parameters : tuple of str
        Varied columns: Bus field names, ``speed``, ``road.<field>`` (SI units), ``road`` and
        ``load_case`` (names, grid only).
    grid : tuple of tuple of float or None
        The values of each parameter (a grid sweep), else None.
    method : str or None
        ``random``, ``sobol`` or ``csv`` (a sampled sweep), else None.
    n : int
        Samples (``random``, ``sobol``).
    seed : int
        Seed of ``random``.
    ranges : tuple of (float, float)
        [lower, upper] of each parameter (``random``, ``sobol``), in its SI unit.
    csv_rows : tuple of tuple of float
        The rows of ``file`` (``csv``).
    outputs : tuple of Criterion, tuple of str, or None
        Criteria of a crossing; names of :data:`LIMIT_OUTPUTS` (a speed-limit sweep); None: the
        config's default criteria (:func:`busopt.sensitivity.samples.default_criteria`).
    chunk : int
        Rows per task.
    """

    parameters: tuple = ()
    grid: tuple | None = None
    method: str | None = None
    n: int = 0
    seed: int = 0
    ranges: tuple = ()
    csv_rows: tuple = ()
    outputs: tuple | None = None
    chunk: int = DEFAULT_CHUNK

    @property
    def search(self) -> str | None:
        """``limit`` or ``optimum`` when each row is a search (no speed column, not crossed with
        speeds: :data:`SEARCH_OUTPUTS`), else None (a crossing per row)."""
        if not self.outputs or not isinstance(self.outputs[0], str):
            return None
        return next(kind for kind, names in SEARCH_OUTPUTS.items() if self.outputs[0] in names)

    @property
    def road_fields(self) -> tuple:
        """The ``road.<field>`` parameters."""
        return tuple(n for n in self.parameters if n.startswith(ROAD_PREFIX))

    def labels(self) -> dict:
        """``{parameter: names}`` of the grid's name parameters (``road``, ``load_case``)."""
        if self.grid is None:
            return {}
        return {n: axis for n, axis in zip(self.parameters, self.grid) if n in CHOICES}

    @classmethod
    def from_table(cls, table: dict | None, base_dir: Path = Path(".")) -> "SweepSpec | None":
        """The section as written (None without it); one-line :class:`ParameterError` otherwise."""
        if table is None:
            return None
        check_keys("sweep", table, {"grid", "samples", "outputs", "chunk"})
        if ("grid" in table) == ("samples" in table):
            raise ParameterError("sweep needs exactly one of [sweep.grid] and [sweep.samples]")
        chunk = whole("sweep", "chunk", table.get("chunk", DEFAULT_CHUNK), 1)
        outputs = table.get("outputs")
        if outputs is not None:
            if not isinstance(outputs, list) or not outputs:
                raise ParameterError(f"sweep.outputs must be a non-empty list such as "
                                     f"[\"peak_acceleration@9.0\"], got {outputs!r}")
            outputs = _outputs(outputs)
        if "grid" in table:
            names, grid = _grid(table["grid"], base_dir)
            spec = cls(names, grid=grid, outputs=outputs, chunk=chunk)
        else:
            spec = dataclasses.replace(_samples(table["samples"], base_dir), outputs=outputs, chunk=chunk)
        if spec.search and "speed" in spec.parameters:
            raise ParameterError(f"sweep: the outputs {', '.join(spec.outputs)} are a search per row over its own "
                                 "speeds ([speed_limit], [optimize]), so speed cannot be a parameter of their sweep")
        return spec


def _outputs(texts: list) -> tuple:
    """The outputs: all criteria of a crossing, or all outputs of one search kind (distinct)."""
    for kind, names in SEARCH_OUTPUTS.items():
        found = [t for t in texts if t in names]
        if found and len(found) != len(texts):
            raise ParameterError(f"sweep.outputs mixes {kind} outputs ({', '.join(names)}) with others: a row is one "
                                 "crossing, one limit search or one optimisation; make two sweeps")
        if found:
            if len(set(found)) != len(found):
                raise ParameterError(f"sweep.outputs names an output twice: {', '.join(found)}")
            return tuple(found)
    return tuple(parse_output(text) for text in texts)


def parse_output(text) -> Criterion:
    """``QUANTITY@POINT`` (``peak_acceleration@9.0``, ``peak_deflection@front_axle``) as a Criterion."""
    if not isinstance(text, str) or text.count("@") != 1:
        raise ParameterError(f"sweep.outputs: {text!r} is not QUANTITY@POINT (e.g. peak_acceleration@9.0) "
                             f"nor one of {', '.join(LIMIT_OUTPUTS + OPTIMUM_OUTPUTS)}")
    quantity, point = text.split("@")
    if quantity != "peak_deflection":
        try:
            point = float(point)
        except ValueError:
            raise ParameterError(f"sweep.outputs: {text!r}: {quantity} is at a seat in m, not {point!r}") from None
    return Criterion(quantity, point)


def _check_value(name: str, value, where: str) -> float:
    """One parameter value, checked as its Bus field (or as a speed)."""
    if name == "speed":
        return check_speed(value, f"{where}.speed")
    if name.startswith(ROAD_PREFIX):  # a number here; checked as the feature's field with the road
        return number(where, name, value, "m")
    return Bus.check_field(name, value, where)


def _check_name(name: str, where: str) -> None:
    fields = {f.name for f in dataclasses.fields(Bus)}
    if name in CHOICES and not where.startswith("sweep.grid"):
        raise ParameterError(f"{where}.{name}: {name} takes names, so it is a [sweep.grid] parameter only")
    road_field = name.startswith(ROAD_PREFIX) and len(name) > len(ROAD_PREFIX)
    if name != "speed" and name not in fields and name not in CHOICES and not road_field:
        raise ParameterError(f"{where}.{name} is not a sweep parameter; allowed: speed, {', '.join(CHOICES)}, "
                             f"road.FIELD (a field of the road feature), {', '.join(sorted(fields))}")


def _choices(name: str, value, base_dir: Path) -> tuple:
    """A ``road`` or ``load_case`` axis: a non-empty list of distinct names (checked against the
    catalogue or the bus when the sweep is set up); a road file (``*.csv``) relative to the config."""
    where = f"sweep.grid.{name}"
    if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
        raise ParameterError(f"{where} must be a non-empty list of names ({CHOICES[name]}), got {value!r}")
    if len(set(value)) != len(value):
        raise ParameterError(f"{where} names a value twice: {', '.join(value)}")
    if name == "road":
        value = [str(base_dir / v) if v.endswith(".csv") and not Path(v).is_absolute() else v for v in value]
    return tuple(value)


def _axis(name: str, value) -> tuple:
    """One grid axis: a list of values, or ``{values | linspace | geomspace = ...}``."""
    where = f"sweep.grid.{name}"
    if isinstance(value, dict):
        check_keys(where, value, {"values", "linspace", "geomspace"})
        if len(value) != 1:
            raise ParameterError(f"{where} takes one of values, linspace, geomspace, got {sorted(value)}")
        (kind, spec), = value.items()
        if kind == "values":
            return _axis(name, spec)
        if not isinstance(spec, list) or len(spec) != 3:
            raise ParameterError(f"{where}.{kind} must be [first, last, count], got {spec!r}")
        first, last = (number(where, kind, v, "SI") for v in spec[:2])
        count = whole(where, f"{kind}[3]", spec[2], 1)
        if kind == "geomspace" and not (first > 0 and last > 0):
            raise ParameterError(f"{where}.geomspace needs first and last > 0, got {first:g}, {last:g}")
        values = (np.linspace if kind == "linspace" else np.geomspace)(first, last, count)
        return tuple(_check_value(name, float(v), "sweep.grid") for v in values)
    if not isinstance(value, list) or not value:
        raise ParameterError(f"{where} must be a non-empty list of values or {{linspace = [first, last, count]}}, "
                             f"got {value!r}")
    return tuple(_check_value(name, v, "sweep.grid") for v in value)


def _dotted(table: dict) -> dict:
    """``road.height = [...]`` written unquoted is TOML's table ``road = {height = [...]}``: as
    ``"road.height"`` again (in place; ``road = [names]`` and ``{linspace = ...}`` are kept)."""
    out = {}
    for name, value in table.items():
        if name + "." == ROAD_PREFIX and isinstance(value, dict) and not set(value) & {"values", "linspace", "geomspace"}:
            out.update({ROAD_PREFIX + field: v for field, v in value.items()})
        else:
            out[name] = value
    return out


def _grid(table, base_dir: Path) -> tuple[tuple, tuple]:
    if not isinstance(table, dict) or not table:
        raise ParameterError(f"sweep.grid must be a non-empty table of parameters, got {table!r}")
    table = _dotted(table)
    for name in table:
        _check_name(name, "sweep.grid")
    grid = tuple(_choices(name, value, base_dir) if name in CHOICES else _axis(name, value) for name, value in table.items())
    if math.prod(len(axis) for axis in grid) > MAX_ROWS:
        raise ParameterError(f"sweep.grid has {math.prod(len(a) for a in grid)} rows; at most {MAX_ROWS} allowed")
    return tuple(table), grid


def _samples(table, base_dir: Path) -> SweepSpec:
    if not isinstance(table, dict):
        raise ParameterError(f"sweep.samples must be a table, got {table!r}")
    method = choice("sweep.samples", "method", table.get("method"), _METHODS)
    if method == "csv":
        check_keys("sweep.samples", table, {"method", "file"})
        if "file" not in table:
            raise ParameterError("sweep.samples of method 'csv' needs file (a CSV of rows, a header of parameter names)")
        names, rows = _read_csv(Path(table["file"]) if Path(table["file"]).is_absolute() else base_dir / table["file"])
        return SweepSpec(names, method="csv", csv_rows=rows)
    check_keys("sweep.samples", table, {"method", "n", "seed", "ranges"} if method == "random" else {"method", "n", "ranges"})
    n = whole("sweep.samples", "n", table.get("n"), 1) if "n" in table else None
    if n is None:
        raise ParameterError(f"sweep.samples of method {method!r} needs n (the number of samples)")
    if n > MAX_ROWS:
        raise ParameterError(f"sweep.samples.n = {n}; at most {MAX_ROWS} allowed")
    seed = whole("sweep.samples", "seed", table.get("seed", 0), 0)
    ranges = table.get("ranges")
    if not isinstance(ranges, dict) or not ranges:
        raise ParameterError(f"sweep.samples.ranges must be a table of [lower, upper] per parameter, got {ranges!r}")
    ranges = _dotted(ranges)
    bounds = []
    for name, value in ranges.items():
        _check_name(name, "sweep.samples.ranges")
        lo, hi = pair("sweep.samples.ranges", name, value, "SI")
        bounds.append(tuple(_check_value(name, v, "sweep.samples.ranges") for v in (lo, hi)))
    return SweepSpec(tuple(ranges), method=method, n=n, seed=seed, ranges=tuple(bounds))


def _read_csv(path: Path) -> tuple[tuple, tuple]:
    """The header (parameter names) and the rows (floats, each checked) of a CSV of samples."""
    try:
        with path.open(newline="") as handle:
            lines = [line for line in csv.reader(handle) if line]
    except OSError as err:
        raise ParameterError(f"sweep.samples.file {str(path)!r} cannot be read: {err.strerror}") from None
    if len(lines) < 2:
        raise ParameterError(f"sweep.samples.file {str(path)!r} needs a header of parameter names and at least one row")
    names = tuple(name.strip() for name in lines[0])
    for name in names:
        _check_name(name, "sweep.samples.file")
    if len(set(names)) != len(names):
        raise ParameterError(f"sweep.samples.file {str(path)!r} names a column twice: {', '.join(names)}")
    rows = []
    for i, line in enumerate(lines[1:], start=2):
        if len(line) != len(names):
            raise ParameterError(f"sweep.samples.file {str(path)!r} line {i} has {len(line)} values for {len(names)} columns")
        try:
            values = [float(v) for v in line]
        except ValueError:
            raise ParameterError(f"sweep.samples.file {str(path)!r} line {i}: {line!r} are not all numbers") from None
        rows.append(tuple(_check_value(n, v, f"sweep.samples.file line {i}") for n, v in zip(names, values)))
    return names, tuple(rows)


class Rows:
    """A sweep's rows, made a block at a time (a 10^7-row sweep is never held whole).

    Attributes
    ----------
    names : tuple of str
        The columns (SI units).
    count : int
        Rows.
    """

    names: tuple = ()
    count: int = 0

    def block(self, first: int, stop: int) -> np.ndarray:
        """Rows ``first .. stop - 1`` as ``(stop - first, D)`` float64."""
        raise NotImplementedError

    def blocks(self, size: int):
        """``(first, rows)`` of consecutive blocks of ``size`` rows (the last one shorter)."""
        for first in range(0, self.count, size):
            yield first, self.block(first, min(first + size, self.count))

    def sha256(self) -> str:
        """SHA-256 of every row's float64 bytes, row after row (the manifest's ``rows_sha256``)."""
        digest = hashlib.sha256()
        for _, rows in self.blocks(HASH_BLOCK):
            digest.update(np.ascontiguousarray(rows, dtype=np.float64).tobytes())
        return digest.hexdigest()


class ArrayRows(Rows):
    """Rows already in memory, ``X (N, D)`` (the sensitivity rows, a CSV's, tests')."""

    def __init__(self, names, X):
        self.names, self.X = tuple(names), np.atleast_2d(np.asarray(X, dtype=float))
        self.count = int(self.X.shape[0])

    def block(self, first: int, stop: int) -> np.ndarray:
        return self.X[first:stop]


class SpecRows(Rows):
    """The rows of a :class:`SweepSpec`, each block computed from its row numbers: a grid's by
    unravelling them, ``random`` by advancing PCG64 to the block, ``sobol`` by fast-forwarding the
    sequence (scipy.stats.qmc, unscrambled: the points of SALib's ``sobol_sequence``); without
    ``speed`` among the parameters every row is crossed with ``speeds`` [m/s] (speed fastest)."""

    def __init__(self, spec: SweepSpec, speeds=()):
        self.spec, self.speeds = spec, np.asarray(speeds, dtype=float).ravel()
        self.crossed = "speed" not in spec.parameters and not spec.search
        self.names = spec.parameters + (("speed",) if self.crossed else ())
        if spec.grid is not None:
            base = math.prod(len(axis) for axis in spec.grid)
        else:
            base = len(spec.csv_rows) if spec.method == "csv" else spec.n
        self.base = base
        self.count = base * (self.speeds.size if self.crossed else 1)

    def block(self, first: int, stop: int) -> np.ndarray:
        if not self.crossed:
            return self._base(first, stop)
        rows, ns = np.arange(first, stop), self.speeds.size
        if rows.size == 0:
            return np.empty((0, len(self.names)))
        lo = first // ns
        base = self._base(lo, (stop - 1) // ns + 1)
        return np.column_stack([base[rows // ns - lo], self.speeds[rows % ns]])

    def _base(self, first: int, stop: int) -> np.ndarray:
        spec, d = self.spec, len(self.spec.parameters)
        if spec.grid is not None:
            index = np.unravel_index(np.arange(first, stop), tuple(len(axis) for axis in spec.grid))
            return np.column_stack([_numbers(axis)[i] for axis, i in zip(spec.grid, index)]).reshape(-1, d)
        if spec.method == "csv":
            return np.array(spec.csv_rows[first:stop], dtype=float).reshape(-1, d)
        lo, hi = (np.array(b, dtype=float) for b in zip(*spec.ranges))
        return lo + _unit(spec, first, stop) * (hi - lo)


def _numbers(axis: tuple) -> np.ndarray:
    """A grid axis as numbers: its values, or the index of each name (``road``, ``load_case``)."""
    return np.arange(len(axis), dtype=float) if isinstance(axis[0], str) else np.asarray(axis, dtype=float)


def _unit(spec: SweepSpec, first: int, stop: int) -> np.ndarray:
    """Uniform points ``first .. stop - 1`` in the unit cube: PCG64 of ``seed`` (row-major draws,
    as ``default_rng(seed).random((n, D))``), or the unscrambled Sobol sequence."""
    d = len(spec.parameters)
    if spec.method == "random":
        generator = np.random.default_rng(spec.seed)
        generator.bit_generator.advance(first * d)  # random() takes one 64-bit draw per number
        return generator.random((stop - first, d))
    import warnings

    from scipy.stats import qmc

    sequence = qmc.Sobol(d, scramble=False)
    if first:
        sequence.fast_forward(first)
    with warnings.catch_warnings():  # "balance properties" of n not a power of two: a sweep's choice
        warnings.simplefilter("ignore", UserWarning)
        return sequence.random(stop - first)


def sweep_rows(spec: SweepSpec, speeds) -> tuple[tuple, np.ndarray]:
    """The sweep's columns and all its rows ``(N, D)`` [SI] in memory (:class:`SpecRows` makes
    them a block at a time): ``speed`` appended (varying fastest) from ``speeds`` [m/s] when the
    spec does not vary it."""
    rows = SpecRows(spec, speeds)
    return rows.names, rows.block(0, rows.count)
