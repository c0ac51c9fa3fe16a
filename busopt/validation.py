"""Checks of user-supplied values: table keys, numbers, whole numbers, pairs, choices and seats.

One place for the checks every section (``[run]``, ``[seats]``, ``[speed_limit]``, ``[optimize]``,
...) and every API entry point makes, so that each error reads the same: ONE line naming
``section.key``, the value and what is allowed. Each check raises ``error`` (default
:class:`busopt.bus.ParameterError`; the config parser passes its subclass ``ConfigError``).
"""

from __future__ import annotations

import math

from .bus import ParameterError

__all__ = ["check_keys", "number", "whole", "pair", "choice", "seat_list", "check_on_body"]


def check_keys(section: str, table: dict, allowed, *, error=ParameterError) -> None:
    """Raise ``error`` naming the first (sorted) key of ``table`` that is not in ``allowed``."""
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise error(f"unknown key {section}.{unknown[0]}; allowed keys are {', '.join(sorted(allowed))}")


def number(section: str, key: str, value, unit: str, *, positive=False, nonnegative=False,
           error=ParameterError) -> float:
    """``value`` as a float: a finite real number (not a bool), optionally > 0 or >= 0 [``unit``]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise error(f"{section}.{key} must be a number in {unit}, got {value!r}")
    if positive and value <= 0:
        raise error(f"{section}.{key} = {value!r} {unit} must be > 0")
    if nonnegative and value < 0:
        raise error(f"{section}.{key} = {value!r} {unit} must be >= 0")
    return float(value)


def whole(section: str, key: str, value, minimum: int) -> int:
    """``value`` unchanged if it is an int (not a bool) >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ParameterError(f"{section}.{key} = {value!r} must be a whole number >= {minimum}")
    return value


def pair(section: str, key: str, value, unit: str, *, positive=False, nonnegative=False) -> tuple:
    """``[lower, upper]`` as a tuple of floats with lower <= upper (lower > 0 or >= 0 if asked)."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ParameterError(f"{section}.{key} must be [lower, upper] in {unit}, got {value!r}")
    lo = number(section, key, value[0], unit)
    hi = number(section, key, value[1], unit)
    if positive and lo <= 0:
        raise ParameterError(f"{section}.{key}: lower {lo:g} {unit} must be > 0")
    if nonnegative and lo < 0:
        raise ParameterError(f"{section}.{key}: lower {lo:g} {unit} must be >= 0")
    if lo > hi:
        raise ParameterError(f"{section}.{key}: lower {lo:g} > upper {hi:g}")
    return (lo, hi)


def choice(section: str, key: str, value, allowed) -> str:
    """``value`` unchanged if it is one of ``allowed`` (listed in the message in the given order)."""
    if value not in allowed:
        raise ParameterError(f"{section}.{key} = {value!r}; allowed values are {', '.join(allowed)}")
    return value


def seat_list(section: str, value) -> tuple | None:
    """``section.seats``: None, or a non-empty list of seat positions [m] as a tuple of floats."""
    if value is None:
        return None
    if not isinstance(value, (list, tuple)) or not value:
        raise ParameterError(f"{section}.seats must be a non-empty list of seat positions in m, got {value!r}")
    return tuple(number(section, "seats", s, "m") for s in value)


def check_on_body(seats, body_range: tuple[float, float], where: str | None = None, *,
                  range_unit: str = "m behind the front axle", error=ParameterError) -> None:
    """Raise ``error`` (one line) for the first seat position that is not on the body.

    Parameters
    ----------
    seats : iterable of float
        Seat positions [m behind the front axle]; None entries are skipped.
    body_range : (float, float)
        The body's first and last position [m] (:attr:`busopt.bus.Bus.body_range`).
    where : str, optional
        The key that holds the seats (``"speed_limit.seats"``): the message reads "WHERE contains
        X m, off the body". Without it, a seat given to the API directly: "seat position X m is off
        the body" (a non-number is refused too).
    range_unit : str
        How the message states the allowed range's unit.
    """
    first, last = body_range
    for pos in seats:
        if pos is None:
            continue
        if where is None:
            if isinstance(pos, bool) or not isinstance(pos, (int, float)) or not first <= pos <= last:
                raise error(f"seat position {pos!r} m is off the body; allowed range is "
                            f"[{first:g}, {last:g}] {range_unit}")
        elif not first <= pos <= last:
            raise error(f"{where} contains {pos!r} m, off the body; allowed range is [{first:g}, {last:g}] {range_unit}")
