"""The ``[sweep]`` section: which parameters vary (a grid or samples), which outputs each row gets.

A sweep is a table of rows, one crossing per row and road: each row sets some :class:`Bus` fields
and the speed, the other fields keep the config's bus. The rows come from a grid (the Cartesian
product of each parameter's values, the last parameter varying fastest) or from samples (uniform
random with a seed, the unscrambled Sobol sequence of SALib, or a CSV file of rows). Without
``speed`` among the parameters, every row is crossed with ``run.speeds`` (speed varies fastest).

.. code-block:: toml

    [sweep]
    outputs = ["peak_acceleration@9.0", "weighted_rms@9.0", "peak_deflection@front_axle"]
    chunk = 64                                   # rows per task

    [sweep.grid]                                 # or [sweep.samples]
    k_front = { linspace = [1.0e5, 2.0e5, 5] }   # N/m
    k_rear = { geomspace = [1.0e5, 4.0e5, 3] }
    speed = [4.0, 8.0]                           # m/s, a plain list of values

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
import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..bus import Bus, ParameterError
from ..sensitivity.samples import Criterion
from ..validation import check_keys, choice, number, pair, whole
from ..validity import check_speed

__all__ = ["SweepSpec", "parse_output", "sweep_rows", "DEFAULT_CHUNK"]

#: Rows per task: the per-task overhead of Dask is ~2 ms, a chunk of 64 crossings takes ~0.1-1 s.
DEFAULT_CHUNK = 64
_METHODS = ("random", "sobol", "csv")
#: Largest number of rows a sweep may hold (10^8 rows x 8 columns: 6.4 GB of float64 in memory).
MAX_ROWS = 100_000_000


@dataclass(frozen=True)
class SweepSpec:
    """The ``[sweep]`` section, checked.

    Attributes
    ----------
    parameters : tuple of str
        Varied columns: Bus field names and ``speed`` (SI units).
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
    outputs : tuple of Criterion or None
        None: the config's default criteria (:func:`busopt.sensitivity.samples.default_criteria`).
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
            outputs = tuple(parse_output(text) for text in outputs)
        if "grid" in table:
            names, grid = _grid(table["grid"])
            return cls(names, grid=grid, outputs=outputs, chunk=chunk)
        return dataclasses.replace(_samples(table["samples"], base_dir), outputs=outputs, chunk=chunk)


def parse_output(text) -> Criterion:
    """``QUANTITY@POINT`` (``peak_acceleration@9.0``, ``peak_deflection@front_axle``) as a Criterion."""
    if not isinstance(text, str) or text.count("@") != 1:
        raise ParameterError(f"sweep.outputs: {text!r} is not QUANTITY@POINT (e.g. peak_acceleration@9.0)")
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
    return Bus.check_field(name, value, where)


def _check_name(name: str, where: str) -> None:
    fields = {f.name for f in dataclasses.fields(Bus)}
    if name != "speed" and name not in fields:
        raise ParameterError(f"{where}.{name} is not a sweep parameter; allowed: speed, {', '.join(sorted(fields))}")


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


def _grid(table) -> tuple[tuple, tuple]:
    if not isinstance(table, dict) or not table:
        raise ParameterError(f"sweep.grid must be a non-empty table of parameters, got {table!r}")
    for name in table:
        _check_name(name, "sweep.grid")
    grid = tuple(_axis(name, value) for name, value in table.items())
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


def sweep_rows(spec: SweepSpec, speeds) -> tuple[tuple, np.ndarray]:
    """The sweep's columns and rows ``(N, D)`` [SI], in a fixed order: ``speed`` appended (varying
    fastest) from ``speeds`` [m/s] when the spec does not vary it."""
    if spec.grid is not None:
        X = np.array(list(itertools.product(*spec.grid)), dtype=float).reshape(-1, len(spec.parameters))
    elif spec.method == "csv":
        X = np.array(spec.csv_rows, dtype=float)
    else:
        X = _sampled(spec)
    names = spec.parameters
    if "speed" not in names:
        speeds = np.asarray(speeds, dtype=float)
        X = np.column_stack([np.repeat(X, speeds.size, axis=0), np.tile(speeds, X.shape[0])])
        names = names + ("speed",)
    return names, X


def _sampled(spec: SweepSpec) -> np.ndarray:
    """``n`` uniform samples in the ranges: numpy's PCG64 of ``seed``, or SALib's Sobol sequence."""
    lo, hi = (np.array(b, dtype=float) for b in zip(*spec.ranges))
    if spec.method == "random":
        unit = np.random.default_rng(spec.seed).random((spec.n, len(spec.parameters)))
    else:
        from SALib.sample import sobol_sequence  # SALib's import is slow: only for a Sobol sweep

        unit = sobol_sequence.sample(spec.n, len(spec.parameters))
    return lo + unit * (hi - lo)
