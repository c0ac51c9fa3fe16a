"""The tyre footprint: the road a tyre sees, averaged over its contact patch.

A tyre of contact length ``l`` [m] does not follow the road at one point: it envelopes it. The
simplest model of that (the "footprint average", Captain et al. 1979; Wong, *Theory of Ground
Vehicles*, ch. 2) drives the tyre by the mean height under the patch centred at ``x``::

    y_eff(x) = (1/l) * integral of y(s) ds over [x - l/2, x + l/2] = (G(x + l/2) - G(x - l/2)) / l

with ``G`` the antiderivative of the road. For busopt's closed-form segments ``G`` is closed form
too (:data:`ANTIDERIVATIVES`, one per shape), so the averaged road is again a chain of smooth
closed-form segments and the engine (phases, crossing, stack, sensitivity) runs on it unchanged.
Every breakpoint ``b`` of the raw road (where a segment begins or ends) becomes two, ``b - l/2`` and
``b + l/2``: between them the patch straddles ``b``. The averaged road is one derivative smoother
than the raw one (a slope step becomes a curvature step), and a feature of length ``L_f`` becomes
``L_f + l`` long, starting ``l/2`` earlier (:func:`footprint_route`).

A typical bus tyre (275/70R22.5 or 295/80R22.5 at its rated load) has a footprint about
0.2-0.3 m long (Wong, ch. 1; tyre-maker data sheets); ``l = 0`` is point contact and leaves the
road exactly as it was. An ISO 8608 realisation (a sum of cosines) has one too: its average is each
line scaled by ``sinc(n l)``, the spectral ride's footprint filter, and tapered over the road's ends.
Measured profiles have none here and are refused with a footprint.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .bus import ParameterError
from .road import FLAT, Route, Segment, Shape

__all__ = ["ANTIDERIVATIVES", "antiderivative", "Footprint", "averaged_shape", "footprint_segments", "footprint_route"]


def _cosine(xi, th):
    h, s = th[0], th[1]  # integral of h (cos(2 pi xi / s) - 1)
    return h * (s / (2 * ca.pi) * ca.sin(2 * ca.pi * xi / s) - xi)


def _raised_cosine(xi, th):
    height, length = th[0], th[1]  # integral of H/2 (1 - cos(2 pi xi / l))
    return 0.5 * height * (xi - length / (2 * ca.pi) * ca.sin(2 * ca.pi * xi / length))


def _arc(xi, th):
    # integral of sqrt(R^2 - u^2) - (R - H), u = xi - chord/2: (u sqrt(R^2 - u^2) + R^2 asin(u/R)) / 2.
    height, chord = th[0], th[1]
    radius = (chord**2 / 4 + height**2) / (2 * height)

    def circle(u):
        return 0.5 * (u * ca.sqrt(radius**2 - u**2) + radius**2 * ca.asin(u / radius))

    return circle(xi - chord / 2) - circle(-chord / 2) - (radius - height) * xi


def _parabola(xi, th):
    height, length = th[0], th[1]  # integral of 4 H xi (l - xi) / l^2
    return 4 * height * (length * xi**2 / 2 - xi**3 / 3) / length**2


def _linear(xi, th):
    return th[0] * xi + th[1] * xi**2 / 2


def _flat(xi, th):
    return 0 * xi


def _random_lines(xi, th):
    """Integral of an ISO 8608 realisation, ``sum A (cos(k xi + phi) - cos phi)`` with
    ``th = [A; k; phi]`` (busopt.roughness): ``sum A ((sin(k xi + phi) - sin phi) / k - xi cos phi)``."""
    symbolic = isinstance(xi, (ca.SX, ca.MX)) or isinstance(th, (ca.SX, ca.MX)) or any(
        isinstance(v, (ca.SX, ca.MX)) for v in th)
    if not symbolic:  # numbers (the pieces' areas): numpy, exact to rounding
        amp, k, phi = np.asarray(th, dtype=float).reshape(3, -1)
        return float(amp @ ((np.sin(k * xi + phi) - np.sin(phi)) / k - xi * np.cos(phi)))
    th = th if isinstance(th, (ca.SX, ca.MX)) else ca.vertcat(*th)
    n = th.numel() // 3
    amp, k, phi = th[:n], th[n:2 * n], th[2 * n:]
    return ca.dot(amp, (ca.sin(k * xi + phi) - ca.sin(phi)) / k - xi * ca.cos(phi))


#: ``F(xi, theta) = integral of shape.height over [0, xi]`` by shape key (busopt.road's shapes);
#: an ISO 8608 realisation's key carries its number of lines (:func:`antiderivative`).
ANTIDERIVATIVES = {"flat": _flat, "cosine": _cosine, "raised-cosine": _raised_cosine, "arc": _arc,
                   "parabola": _parabola, "linear": _linear}


def antiderivative(key: str):
    """``F(xi, theta)`` of the shape called ``key``, or None when it has no closed form."""
    return _random_lines if key.startswith("iso8608-") else ANTIDERIVATIVES.get(key)


@functools.lru_cache(maxsize=None)
def averaged_shape(upper: Shape, lower: Shape) -> Shape:
    """The shape of one piece of averaged road: the patch's front edge on a segment of shape
    ``upper``, its rear edge on one of shape ``lower`` (``FLAT`` off the feature).

    ``height(xi, theta) = (F_upper(xi + o_u) - F_lower(xi + o_l) + C) / l`` with
    ``theta = (l, C, o_u, o_l, *theta_upper, *theta_lower)``: the offsets [m] put each edge in its
    segment's own coordinate, ``C`` [m^2] is the area of the whole segments between the edges.
    Cached, so that pieces of the same shapes share one compiled integrator.
    """
    up, lo = antiderivative(upper.key), antiderivative(lower.key)
    nu, nl = upper.n_params, lower.n_params

    def height(xi, th):
        edge_up = up(xi + th[2], th[4:4 + nu])
        edge_lo = lo(xi + th[3], th[4 + nu:4 + nu + nl])
        return (edge_up - edge_lo + th[1]) / th[0]

    return Shape(f"footprint({upper.key}|{lower.key})", height, 4 + nu + nl)


def _number(value):
    """A float from a numeric CasADi result; a symbol stays a symbol (the sensitivity's road)."""
    return value if isinstance(value, (ca.SX, ca.MX)) else float(value)


def footprint_segments(numeric: list, values: list, contact_length: float) -> list[Segment]:
    """The averaged segments of one feature's contiguous raw segments.

    Parameters
    ----------
    numeric : list of Segment
        The raw segments with numbers: they decide the pieces (which segment each patch edge is on).
    values : list of Segment
        The same segments whose starts, lengths and parameters may be CasADi symbols (the
        sensitivity's road vector): the pieces' numbers are computed from these.
    contact_length : float
        l [m], > 0.
    """
    half = contact_length / 2
    for a, b in zip(numeric, numeric[1:]):
        if abs(a.end - b.start) > 1e-9:
            raise RuntimeError("a road feature's segments are not contiguous (a busopt bug)")
    area = [_number(antiderivative(s.shape.key)(s.length, s.theta)) for s in values]
    before = [sum(area[:k]) for k in range(len(values) + 1)]  # area left of segment k (k = n: all)
    edges = [(numeric[0].start, values[0].start)] + [(n.end, v.start + v.length) for n, v in zip(numeric, values)]
    cuts = sorted(((e + side, ev + side) for e, ev in edges for side in (-half, half)), key=lambda c: c[0])
    merged = [cuts[0]]
    for cut in cuts[1:]:
        if cut[0] - merged[-1][0] > 1e-9:  # coincident breakpoints (l equal to a segment's length)
            merged.append(cut)

    def edge(x: float, at):
        """(shape, offset, theta, area to its left) of the raw piece under a patch edge at ``x``."""
        k = sum(1 for s in numeric if s.start < x)  # segments starting left of x
        if k == 0 or (k == len(numeric) and x > numeric[-1].end):
            return FLAT, 0.0, (), before[len(values)] if k else 0.0
        seg = values[k - 1]
        return seg.shape, at - seg.start, tuple(seg.theta), before[k - 1]

    out = []
    for (x0, v0), (x1, v1) in zip(merged, merged[1:]):
        mid = 0.5 * (x0 + x1)
        up_shape, up_offset, up_theta, up_area = edge(mid + half, v0 + half)
        lo_shape, lo_offset, lo_theta, lo_area = edge(mid - half, v0 - half)
        theta = (contact_length, up_area - lo_area, up_offset, lo_offset, *up_theta, *lo_theta)
        out.append(Segment(v0, v1 - v0, averaged_shape(up_shape, lo_shape), theta))
    return out


@dataclass(frozen=True, eq=False)
class Footprint:
    """A road feature as a tyre of contact length ``contact_length`` [m] sees it (module docstring).

    ``template`` is the numeric twin of a feature whose fields are CasADi symbols (the
    sensitivity's road vector); it decides the pieces. ``length`` is the feature's plus ``l``; place
    it ``l/2`` before the feature (:func:`footprint_route`).
    """

    feature: object
    contact_length: float
    template: object = None

    @property
    def length(self):
        return self.feature.length + self.contact_length

    def segments(self, start: float) -> list[Segment]:
        half = self.contact_length / 2
        template = self.feature if self.template is None else self.template
        return footprint_segments(template.segments(start + half), self.feature.segments(start + half),
                                  self.contact_length)


def check_footprint(route: Route, contact_length: float) -> None:
    """Refuse (one line) a route the footprint average cannot handle: a shape without a closed-form
    antiderivative, or two features closer than the footprint."""
    for (position, feature), name in zip(route.features, route.names):
        for seg in feature.segments(position):
            if antiderivative(seg.shape.key) is None:
                raise ParameterError(
                    f"bus.tyre_contact_length = {contact_length:g} m needs a closed-form road; road feature {name!r} "
                    f"({type(feature).__name__}) is not one (allowed: cosine-section, bump, hump, table, "
                    "parabolic-hump, iso8608), or set it to 0")
    for k, ((p0, f0), (p1, _)) in enumerate(zip(route.features, route.features[1:]), start=1):
        gap = p1 - (p0 + f0.length)
        if gap < contact_length - 1e-12:
            raise ParameterError(
                f"bus.tyre_contact_length = {contact_length:g} m is longer than the {gap:g} m of flat road between "
                f"road features {k} and {k + 1}; it must be at most the shortest gap")


def footprint_route(route: Route, contact_length: float) -> Route:
    """The route a tyre of contact length ``contact_length`` [m] sees; the route itself at 0.

    Raises
    ------
    ParameterError
        A road that cannot be averaged (:func:`check_footprint`).
    """
    if contact_length == 0:
        return route
    if not (math.isfinite(contact_length) and contact_length > 0):
        raise ParameterError(f"bus.tyre_contact_length = {contact_length!r} m must be >= 0")
    check_footprint(route, contact_length)
    half = contact_length / 2
    return Route(tuple((position - half, Footprint(feature, contact_length)) for position, feature in route.features),
                 route.names)
