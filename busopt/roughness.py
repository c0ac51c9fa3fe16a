"""ISO 8608 random road profiles: the displacement PSD of the road classes and a road feature.

ISO 8608 describes a road's roughness by the one-sided displacement power spectral density in
spatial frequency ``n`` [cycles/m],

    Gd(n) = Gd(n0) (n / n0)^(-w),      n0 = 0.1 cycles/m,

with the waviness ``w`` (2 for the classes of the standard) and ``Gd(n0)`` [m^3] the roughness:
the classes A..H have the geometric means 16, 64, 256, ..., 262 144 x 1e-6 m^3 (a factor 4 per
class) and run from half to twice their mean (:data:`CLASSES`, :func:`road_class`).

A realisation (:class:`Iso8608Road`) is the sum of cosines of ISO 8608 (Annex, the standard's
simulation method) with deterministic amplitudes and random phases,

    y(x) = sum_i A_i [cos(2 pi n_i x + phi_i) - cos(phi_i)],    A_i = sqrt(2 Gd(n_i) dn),

on the grid ``n_i = i dn``, ``dn = 1 / length``, of every line inside the band (default the
standard's 0.011-2.83 cycles/m). Each line carries exactly the power ``Gd(n_i) dn`` of its band, so
the periodogram of the profile over its length equals ``Gd`` at the lines (no scatter: the
randomness is in the phases only). The grid makes the profile periodic with period ``length``, so
``y(0) = y(length) = 0`` (the constant ``- sum A_i cos(phi_i)`` shifts it to meet the flat road)
and every derivative is continuous across the period; the slope jumps where the road meets the
flat road at both ends (the phases split there, as for a measured profile).

Phases: ``phi_i = 2 pi u_i`` with ``u_i`` the first 8 bytes of ``SHA-256("busopt-iso8608:SEED:i")``
read as a big-endian integer over 2^64: the same seed gives the same profile on every machine and
every version of numpy.

The height is one closed-form segment (no kinks inside), whose ``theta`` holds the amplitudes,
the wavenumbers ``2 pi n_i`` and the phases; the shape depends only on the number of lines, so
every seed, class and waviness of the same length and band shares one compiled integrator.

A tyre of contact length ``l`` [m] averaging the road over its patch (:mod:`busopt.footprint`) is
a centred box filter: ``y_eff(x) = (1/l) int y over [x - l/2, x + l/2]`` turns ``exp(i 2 pi n x)``
into ``sinc(n l) exp(i 2 pi n x)`` with ``sinc(z) = sin(pi z) / (pi z)`` (real: no phase), so the
road the tyre sees has the PSD ``Gd(n) sinc(n l)^2`` (:func:`footprint_filter`).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .bus import ParameterError
from .road import Segment, Shape
from .validation import number, pair

__all__ = ["CLASSES", "N0", "DEFAULT_BAND", "MIN_LINES", "Iso8608Road", "displacement_psd", "footprint_filter", "road_class",
           "class_roughness", "check_wheelbase", "iso8608_features"]

#: Reference spatial frequency of ISO 8608 [cycles/m].
N0 = 0.1
#: Geometric mean of Gd(n0) [m^3] per ISO 8608 class (a factor 4 per class).
CLASSES = {name: 16e-6 * 4.0**k for k, name in enumerate("ABCDEFGH")}
#: The standard's band of spatial frequencies [cycles/m] (wavelengths 0.35 to 91 m).
DEFAULT_BAND = (0.011, 2.83)
#: Fewest spectral lines a realisation may have in its band (the length sets their spacing).
MIN_LINES = 16
# Points per block when heights are evaluated in numpy (a block of lines x points stays small).
_BLOCK = 2048


def displacement_psd(n, gd: float, waviness: float = 2.0):
    """ISO 8608 displacement PSD ``Gd(n) = gd (n / n0)^-w`` [m^3] at spatial frequencies ``n`` [cycles/m].

    Parameters
    ----------
    n : float or array_like
        Spatial frequency [cycles/m], > 0.
    gd : float
        Gd(n0) [m^3] at n0 = 0.1 cycles/m.
    waviness : float
        w [-] (2 for the ISO classes).
    """
    return gd * (np.asarray(n, dtype=float) / N0) ** (-waviness)


def footprint_filter(n, contact_length: float):
    """The footprint average's transfer function ``sinc(n l) = sin(pi n l) / (pi n l)`` [-] at
    spatial frequencies ``n`` [cycles/m] for a contact length ``l`` [m] (1 at ``l = 0``).

    The mean of ``exp(i 2 pi n s)`` over ``s`` in ``[x - l/2, x + l/2]`` is ``sinc(n l) exp(i 2 pi n x)``
    (module docstring): real, changing sign at its zeros ``n = k / l`` (k = 1, 2, ...), so a
    response to the road the tyre sees is ``sinc(n l)`` times the point-contact one and its PSD
    ``Gd(n) sinc(n l)^2`` (verified against the numerically averaged profile, ``tests/test_ride.py``).
    """
    return np.sinc(np.asarray(n, dtype=float) * contact_length)


def class_roughness(name: str) -> float:
    """Geometric mean Gd(n0) [m^3] of ISO 8608 class ``name`` (``"A"`` .. ``"H"``)."""
    if name not in CLASSES:
        raise ParameterError(f"road.class = {name!r}; allowed values are {', '.join(CLASSES)}")
    return CLASSES[name]


def road_class(gd: float) -> str:
    """The ISO 8608 class whose range ``[mean / 2, 2 mean)`` holds Gd(n0) = ``gd`` [m^3].

    Below class A's range it is still A, above H's still H (the standard's table is open at both
    ends).
    """
    for name, mean in CLASSES.items():
        if gd < 2.0 * mean:
            return name
    return "H"


def _phases(seed: int, count: int) -> np.ndarray:
    """``count`` phases [rad] from ``seed``, the same on every machine (module docstring)."""
    u = [int.from_bytes(hashlib.sha256(f"busopt-iso8608:{seed}:{i}".encode()).digest()[:8], "big")
         for i in range(count)]
    return 2.0 * math.pi * np.array(u, dtype=float) / 2.0**64


def _height(xi, th):
    """``sum A_i (cos(k_i xi + phi_i) - cos phi_i)``; ``th = [A; k; phi]`` (3N, k = 2 pi n)."""
    n = th.numel() // 3 if hasattr(th, "numel") else len(th) // 3
    if isinstance(xi, (ca.SX, ca.MX)):
        amp, k, phi = th[:n], th[n:2 * n], th[2 * n:]
        return ca.dot(amp, ca.cos(k * xi + phi) - ca.cos(phi))
    # Numbers (Segment.height): blocks of points, so that lines x points stays small.
    th = np.asarray(ca.DM(th) if not isinstance(th, (tuple, list, np.ndarray)) else th, dtype=float).ravel()
    amp, k, phi = th[:n], th[n:2 * n], th[2 * n:]
    x = np.asarray(xi, dtype=float).ravel()
    y = np.empty_like(x)
    offset = amp @ np.cos(phi)
    for i in range(0, x.size, _BLOCK):
        y[i:i + _BLOCK] = np.cos(np.outer(x[i:i + _BLOCK], k) + phi) @ amp - offset
    return ca.DM(y)


@functools.lru_cache(maxsize=None)
def _shape(lines: int) -> Shape:
    """One shape per number of lines (shared by every seed and class: numbers go through theta)."""
    return Shape(f"iso8608-{lines}", _height, 3 * lines)


def _check_band(band) -> tuple[float, float]:
    lo, hi = pair("road", "band", tuple(band) if isinstance(band, list) else band, "cycles/m", positive=True)
    if not lo < hi:
        raise ParameterError(f"road.band = [{lo:g}, {hi:g}] cycles/m needs 0 < lower < upper (iso8608)")
    return lo, hi


def _finite(name: str, value, unit: str) -> float:
    return number("road", name, value, unit)


@dataclass(frozen=True, eq=False)
class Iso8608Road:
    """A random road of ISO 8608 roughness: one realisation of length ``length`` (module docstring).

    Parameters
    ----------
    length : float
        [m], at least the wheelbase (checked against the bus by :func:`check_wheelbase`).
    gd : float
        Gd(n0) [m^3] at n0 = 0.1 cycles/m, > 0. Give it or ``road_class`` (:attr:`roughness` is
        the value in force either way).
    road_class : str, optional
        ISO 8608 class ``"A"`` .. ``"H"``: ``gd`` is its geometric mean (:data:`CLASSES`).
    waviness : float
        w [-], in (0, 5] (ISO 8608: 2).
    seed : int
        Whole number >= 0 choosing the phases (the same seed, the same profile everywhere).
    band : (float, float)
        Spatial frequencies [cycles/m] the profile holds, ``0 < lower < upper``.

    Raises
    ------
    ParameterError
        One line naming ``road.FIELD``: unknown class, ``gd <= 0``, a band with lower >= upper,
        fewer than :data:`MIN_LINES` lines in the band for the length.
    """

    length: float
    gd: float | None = None
    road_class: str | None = None
    waviness: float = 2.0
    seed: int = 0
    band: tuple = DEFAULT_BAND
    #: No sensitivity parameters (busopt.sensitivity): the line grid changes with the length.
    parameter_fields = ()
    lines: np.ndarray = field(init=False, repr=False)
    amplitudes: np.ndarray = field(init=False, repr=False)
    phases: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        set_ = functools.partial(object.__setattr__, self)
        length = _finite("length", self.length, "m")
        if length <= 0:
            raise ParameterError(f"road.length = {self.length!r} m must be > 0 (iso8608)")
        if (self.gd is None) == (self.road_class is None):
            raise ParameterError("road of type 'iso8608' needs exactly one of class (A..H) and gd [m^3]")
        gd = class_roughness(self.road_class) if self.gd is None else _finite("gd", self.gd, "m^3")
        if gd <= 0:
            raise ParameterError(f"road.gd = {self.gd!r} m^3 must be > 0 (iso8608)")
        w = _finite("waviness", self.waviness, "1")
        if not 0 < w <= 5:
            raise ParameterError(f"road.waviness = {self.waviness!r} must be in (0, 5] (iso8608; ISO classes: 2)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError(f"road.seed = {self.seed!r} must be a whole number >= 0 (iso8608)")
        lo, hi = _check_band(self.band)
        dn = 1.0 / length
        index = np.arange(math.ceil(lo / dn - 1e-9), math.floor(hi / dn + 1e-9) + 1)
        if index.size < MIN_LINES:
            raise ParameterError(
                f"road.length = {length:g} m spaces the lines {dn:.3g} cycles/m apart: only {index.size} fall in "
                f"road.band = [{lo:g}, {hi:g}] cycles/m, at least {MIN_LINES} are needed (lengthen the road to "
                f"{math.ceil(MIN_LINES / (hi - lo)):g} m or widen the band) (iso8608)")
        lines = index * dn
        for name, value in (("length", length), ("gd", None if self.gd is None else gd), ("waviness", w),
                            ("band", (lo, hi)),
                            ("lines", lines), ("amplitudes", np.sqrt(2.0 * displacement_psd(lines, gd, w) * dn)),
                            ("phases", _phases(self.seed, lines.size))):
            set_(name, value)

    @classmethod
    def from_table(cls, **table) -> "Iso8608Road":
        """From a ``[road]`` table's keys (``class`` is ``road_class``; ``band`` a list)."""
        table = dict(table)
        if "class" in table:
            table["road_class"] = table.pop("class")
        if "band" in table and isinstance(table["band"], list):
            table["band"] = tuple(table["band"])
        return cls(**table)

    def with_seed(self, seed: int) -> "Iso8608Road":
        """The same road (length, roughness, waviness, band) with the phases of ``seed``."""
        return dataclasses.replace(self, seed=seed)

    @property
    def roughness(self) -> float:
        """Gd(n0) [m^3]: ``gd``, or the class's geometric mean."""
        return CLASSES[self.road_class] if self.road_class is not None else self.gd

    @property
    def spacing(self) -> float:
        """Line spacing dn = 1 / length [cycles/m]."""
        return 1.0 / self.length

    @property
    def label(self) -> str:
        """The class (``"C"``) or the class the roughness falls in (``"~C"``) for a given gd."""
        return self.road_class if self.road_class is not None else f"~{road_class(self.gd)}"

    def psd(self, n):
        """This road's Gd(n) [m^3] at ``n`` [cycles/m] (zero outside the band)."""
        n = np.asarray(n, dtype=float)
        inside = (n >= self.band[0]) & (n <= self.band[1])
        return np.where(inside, displacement_psd(np.where(inside, n, 1.0), self.roughness, self.waviness), 0.0)

    @property
    def theta(self) -> tuple:
        return tuple(np.concatenate([self.amplitudes, 2 * math.pi * self.lines, self.phases]))

    def height(self, x, derivative: int = 0) -> np.ndarray:
        """``d^k y / dx^k`` [m / m^k] at local positions ``x`` [m] in ``[0, length]``, k = 0, 1, 2 (closed form)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        k = 2 * math.pi * self.lines
        out = np.empty_like(x)
        for i in range(0, x.size, _BLOCK):
            arg = np.outer(x[i:i + _BLOCK], k) + self.phases
            if derivative == 0:
                out[i:i + _BLOCK] = np.cos(arg) @ self.amplitudes - self.amplitudes @ np.cos(self.phases)
            elif derivative == 1:
                out[i:i + _BLOCK] = -np.sin(arg) @ (self.amplitudes * k)
            else:
                out[i:i + _BLOCK] = -np.cos(arg) @ (self.amplitudes * k * k)
        return out

    def segments(self, start: float) -> list[Segment]:
        return [Segment(start, self.length, _shape(self.lines.size), self.theta)]


def iso8608_features(route) -> list:
    """The :class:`Iso8608Road` features of a route, in order."""
    return [feature for _, feature in route.features if isinstance(feature, Iso8608Road)]


def check_wheelbase(route, wheelbase: float) -> None:
    """Refuse an ISO 8608 road shorter than the wheelbase [m] (the rear wheel never sees it all)."""
    for feature in iso8608_features(route):
        if feature.length < wheelbase:
            raise ParameterError(f"road.length = {feature.length:g} m is shorter than the wheelbase "
                                 f"{wheelbase:g} m (iso8608): the rear wheel must cross the whole profile")
