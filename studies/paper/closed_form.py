r"""The paper's printed closed-form "solutions", Eqs. (16), (20)–(21), (25)–(26), AS PRINTED.

These expressions are known to be wrong (the paper study's ``report.md`` says where): they take
the particular solution of Eq. (11) as ``y_A`` (which solves Eq. 11 only for ``ω → ∞``), the
"coefficients" C₁₁ and C₁₃ depend on ``x``, and conditions II and III are fitted to states that
contradict continuity.  busopt evaluates them exactly as printed so that the paper's figures and
Tables 3–5 can be reproduced and compared with the real solution of the same ODE; nothing here is
used for design.  Plain numpy, no CasADi: the expressions are explicit functions of ``x`` and ``t``.

Setting (paper §3)
------------------
Road ``y = h cos(2πx/s)`` with ``x = v t`` on the section, flat at height ``h`` before and after it
(``h`` here is the road amplitude, not §2's CG height); front wheel at ``x``, rear wheel at
``x − (b + c)``; one spring ``k`` per axle, no damper; ``b`` = CG → front axle, ``c`` = CG → rear
axle, ``L = b + c``; ``κ = 2π/s`` and

    ω = (b + c)/√(b² + c²) · √(k/m)                                            (Eq. 12)

Section length.  The paper writes the section as ``0 ≤ x ≤ 2ns`` with ``n ∈ N*`` and calls ``s``
"the difference between two adjacent wave peaks", i.e. the wavelength of ``cos(2πx/s)``.  The
section therefore holds ``2n`` full waves: with busopt's ``P`` (number of full waves),
``section_length = P s = 2 n s``, so the paper's notation only covers even ``P``.  Every printed
formula uses ``n`` only through the product ``2ns``, so this module takes ``section_length``
(written ``Λ`` below) and substitutes ``2ns → Λ`` (``ns → Λ/2``) literally.  Any ``Λ ≥ L`` is
accepted; the road is continuous at the exit only when ``Λ/s`` is an integer, which is also what
the paper's own boundary values rely on (``cos(2πΛ/s) = 1``).  :func:`section_length_from_paper_n`
converts the paper's ``n``.

Road conditions (phases) and which ``t`` each formula uses
-----------------------------------------------------------
I   ``0 ≤ x ≤ L`` — front on the section, rear on the flat.  Eq. (7): ``y_A = h cos(κx)``,
    ``y_B = h``.  Eq. (15): ``C₁₁ = h[1 − cos(2πx/s)]``, ``C₂₁ = 0``.  Eq. (16) as printed::

        u_A1 = h cos(2πx/s) + h[1 − cos(2πx/s)] cos[(b+c)/√(b²+c²) √(k/m) t]
        u_B1 = h + (bh/c)[1 − cos(2πx/s)] cos[(b+c)/√(b²+c²) √(k/m) t]

    ``t = x/v``; the phase starts at ``x = 0`` so the absolute clock and the phase clock agree.

II  ``L ≤ x ≤ Λ`` — both wheels on the section.  Eq. (19): ``y_A = h cos(κx)``,
    ``y_B = h cos[κ(x − b − c)]``.  Eq. (20) as printed::

        C₁₂ = − c(−h + h cos[2(−b−c+2ns)π/s]) cos[θ] / ( b (cos[θ]² + sin[θ]²) )
        C₂₂ = − c(−h + h cos[2(−b−c+2ns)π/s]) csc[θ] / ( b (1 + cot[θ]²) )
        θ   = 2(b+c)√(kns) / (√(b²+c²) √(mv))                 (printed text, see below)

    and Eq. (21)::

        u_A2 = h cos(2πx/s) + C₁₂ cos(ωt) + C₂₂ sin(ωt)
        u_B2 = h cos[2π(x−b−c)/s] + (b/c) C₁₂ cos(ωt) + (b/c) C₂₂ sin(ωt)

    (``u_B2`` is printed with the factor ``c/b`` of C₁₂, C₂₂ absent, which is ``(b/c) C``.)

    *Reading of θ.*  The extracted text reads ``√(kns)/√(mv)``; taken literally this has units
    s^-1/2 and cannot be the argument of a cosine.  The dimensionally consistent reading, and the
    one the derivation implies, is ``θ = 2(b+c)√k·ns/(√(b²+c²)·√m·v) = ω·(2ns)/v = ω Λ/v``, the
    phase ``ω t`` at the instant the front wheel reaches ``x = 2ns``.  busopt uses that reading.

    *Reading of t.*  Because θ is ``ω`` times the absolute time ``Λ/v`` of the end of the section,
    the conditions (18) were imposed at ``t = Λ/v`` of the absolute clock, so ``t = x/v`` in
    Eq. (21) (a phase clock starting at ``x = L`` would put the fitted instant at the wrong
    place).  With the identities ``cos²θ + sin²θ = 1`` and ``csc θ/(1 + cot²θ) = sin θ``,
    ``C₁₂ cos ωt + C₂₂ sin ωt = (c/b) h [1 − cos(2π(Λ − L)/s)] cos(ω(t − Λ/v))``.  The module
    evaluates the simplified form: it equals the printed one wherever that is defined and stays
    finite where the printed ``csc θ``/``cot θ`` are 0/0 (``sin θ = 0``); the tests check the two
    against each other.

    What the printed coefficients satisfy: at ``x = Λ``, ``u_B2 = h`` and the *homogeneous* part
    of ``u_B2`` is at rest — not Eq. (18)'s ``du_B/dt = 0`` (the road slope term
    ``−hκv sin(2π(Λ−L)/s)`` remains), and not at the instant "the rear wheel enters the uneven
    section", which is ``x = L``.  Continuity with condition I at ``x = L`` (Eq. 17) is not
    satisfied either: the printed state jumps there.

III ``Λ ≤ x ≤ Λ + L`` — front back on the flat, rear still on the section.  Eq. (24):
    ``y_A = h``, ``y_B = h cos[κ(x − b − c)]``.  Eq. (25): ``C₁₃ = h[1 − cos(2πx/s)]``,
    ``C₂₃ = 0``.  Eq. (26) as printed::

        u_A3 = h + h[1 − cos(2πx/s)] cos[(b+c)/√(b²+c²) √(k/m) t]
        u_B3 = h cos[2π(x−b−c)/s] + (bh/c)[1 − cos(2πx/s)] cos[(b+c)/√(b²+c²) √(k/m) t]

    *Reading of t — ambiguous.*  Nothing in Eq. (25)–(26) pins the clock: ``C₁₃`` vanishes at
    ``x = Λ`` (integer ``Λ/s``), so the printed expression satisfies "rest at the phase start"
    (``u_A = h``, ``du_A/dt = 0`` at ``x = Λ``) for any choice of origin of ``t``, and satisfies
    Eq. (23) (``u_A = h``, ``du_A/dt = 0`` at ``x = Λ + L``) for neither.  The paper never
    redefines ``t`` and writes ``x = v t`` throughout, so the default is the absolute clock
    ``t = x/v`` (``condition_iii_clock="absolute"``); ``condition_iii_clock="phase"`` uses the
    time since the phase start, ``t = (x − Λ)/v``, i.e. Eq. (16)'s pattern restarted at
    ``x = Λ``, which is the other plausible reading of how the figures were computed.

Net quantities and accelerations
--------------------------------
"Net displacement" is Eq. (6): ``δ = u − y`` (spring deflection), at A and B.  By construction of
all three printed forms, ``δ_B = (b/c) δ_A`` (Eq. 13) in every condition.  The paper's "net
acceleration" is not defined; both readings are returned: ``d²δ/dt²`` (``net_acc_*``) and
``d²u/dt²`` (``acc_*``, absolute vertical acceleration of the body point).  They differ by the
road term ``d²y/dt² = −hκ²v² cos(κ·)``.  Derivatives are taken analytically in time at constant
``v`` (``d/dt = v d/dx`` on every ``x``-dependence, including inside ``C₁₁`` and ``C₁₃``, because
the printed expressions are functions of ``x = v t`` and ``t``).  With ``p = 1 − cos κx`` and
``q = cos ωτ`` (``τ`` the clock of the phase)::

    d²(h p q)/dt² = h [κ²v² cos(κx) q − 2 κ v ω sin(κx) sin(ωτ) − ω² p q]

``ode_residual = d²u_A/dt² + ω² (u_A − y_A)`` is Eq. (11) divided by ``m(b²+c²)/(b+c)``: zero
for a true solution, and not zero for the printed ones.

Boundary samples
----------------
:func:`paper_closed_form` labels ``0 ≤ x ≤ L`` as I, ``L < x ≤ Λ`` as II and ``Λ < x ≤ Λ + L``
as III (a boundary belongs to the phase that ends there, which is the state the paper's Eqs. (17)
and (22) say the next phase "should satisfy").  Because the printed forms jump at ``x = L`` and
``x = Λ``, use :func:`paper_closed_form_condition` to evaluate one condition's formula on its own
closed interval (or anywhere), as Tables 3–5 and :func:`paper_peak_table` do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "CONDITIONS",
    "PaperClosedForm",
    "PaperPeakRow",
    "PaperPeakTable",
    "paper_closed_form",
    "paper_closed_form_condition",
    "paper_condition_ii_coefficients",
    "paper_omega",
    "paper_peak_table",
    "section_length_from_paper_n",
]

Condition = Literal["I", "II", "III"]
Clock = Literal["absolute", "phase"]

#: The paper's road conditions, in driving order.
CONDITIONS: tuple[str, ...] = ("I", "II", "III")


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Params:
    """Validated numbers shared by every evaluation (internal)."""

    h: float
    s: float
    k: float
    mass: float
    b: float
    c: float
    v: float
    section_length: float
    clock: str

    @property
    def wheelbase(self) -> float:
        return self.b + self.c

    @property
    def kappa(self) -> float:
        """Road wavenumber 2π/s, rad/m."""
        return 2.0 * math.pi / self.s

    @property
    def omega(self) -> float:
        """Eq. (12) natural frequency, rad/s."""
        return paper_omega(self.k, self.mass, self.b, self.c)


def _positive(name: str, value: float) -> float:
    number = float(value)
    if not (math.isfinite(number) and number > 0.0):
        raise ValueError(f"{name} = {value!r} is outside the allowed range (> 0, finite)")
    return number


def _params(
    h: float, s: float, k: float, mass: float, b: float, c: float, v: float,
    section_length: float, clock: str = "absolute",
) -> _Params:
    """Validate the inputs; messages name the field, the value and the allowed range."""
    h = float(h)
    if not math.isfinite(h):
        raise ValueError(f"h = {h!r} (road amplitude, m) must be finite")
    s, k, mass, b, c, v = (
        _positive(name, value)
        for name, value in (("s", s), ("k", k), ("mass", mass), ("b", b), ("c", c), ("v", v))
    )
    section_length = float(section_length)
    if not (math.isfinite(section_length) and section_length >= b + c):
        # The paper's three conditions assume both wheels are on the section at once (2ns ≥ b+c).
        raise ValueError(
            f"section_length = {section_length!r} is outside the allowed range "
            f"(>= b + c = {b + c!r} m, finite)"
        )
    if clock not in ("absolute", "phase"):
        raise ValueError(
            f"condition_iii_clock = {clock!r} is not allowed (use 'absolute' or 'phase')"
        )
    return _Params(h, s, k, mass, b, c, v, section_length, clock)


def paper_omega(k: float, mass: float, b: float, c: float) -> float:
    """Natural frequency of Eq. (12), rad/s: ``ω = (b + c)/√(b² + c²) · √(k/m)``.

    Parameters
    ----------
    k : float
        Spring stiffness per axle, N/m.
    mass : float
        Bus mass, kg.
    b, c : float
        CG to front / rear axle, m.

    Returns
    -------
    float
        ω, rad/s.
    """
    return (b + c) / math.sqrt(b * b + c * c) * math.sqrt(k / mass)


def section_length_from_paper_n(n: int, s: float) -> float:
    """Section length ``2 n s`` (m) of the paper's ``0 ≤ x ≤ 2ns``, ``n ∈ N*``.

    Parameters
    ----------
    n : int
        The paper's positive integer ``n``; the section holds ``P = 2n`` full waves.
    s : float
        Wavelength, m.

    Returns
    -------
    float
        ``section_length = 2 n s``, m.
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n = {n!r} is outside the allowed range (integer >= 1)")
    return 2.0 * int(n) * _positive("s", s)


def paper_condition_ii_coefficients(
    *, h: float, s: float, k: float, mass: float, b: float, c: float, v: float,
    section_length: float,
) -> tuple[float, float]:
    """C₁₂ and C₂₂ of Eq. (20), m, with ``2ns = section_length``.

    Evaluated in the simplified form ``C₁₂ = −(c/b) N cos θ``, ``C₂₂ = −(c/b) N sin θ`` with
    ``N = −h + h cos[2π(Λ − b − c)/s]`` and ``θ = ω Λ/v``; the printed denominators
    ``cos²θ + sin²θ`` and ``(1 + cot²θ)/csc θ`` equal 1 and ``1/sin θ``.  See the module
    docstring for the reading of the printed ``√(kns)/√(mv)``.

    Parameters
    ----------
    h, s, k, mass, b, c, v, section_length : float
        As in :func:`paper_closed_form`.

    Returns
    -------
    (C12, C22) : tuple of float
        Coefficients of ``cos ωt`` and ``sin ωt`` in ``u_A2``, m.
    """
    p = _params(h, s, k, mass, b, c, v, section_length)
    c12, c22 = _c2(p)
    return float(c12), float(c22)


def _c2(p: _Params) -> tuple[float, float]:
    theta = p.omega * p.section_length / p.v  # = ω·2ns/v (see module docstring)
    # Printed "(−h + h cos[2(−b−c+2ns)π/s])", with 2ns → Λ.
    numer = -p.h + p.h * math.cos(2.0 * (-p.b - p.c + p.section_length) * math.pi / p.s)
    c12 = -p.c * numer * math.cos(theta) / p.b
    c22 = -p.c * numer * math.sin(theta) / p.b
    return c12, c22


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------
def _readonly(values: ArrayLike, dtype: Any = float) -> np.ndarray:
    array = np.array(values, dtype=dtype)
    array.setflags(write=False)
    return array


_UNITS = {
    "x": "m", "t": "s", "condition": "", "y_front": "m", "y_rear": "m",
    "u_front": "m", "u_rear": "m", "vel_front": "m/s", "vel_rear": "m/s",
    "net_front": "m", "net_rear": "m", "acc_front": "m/s^2", "acc_rear": "m/s^2",
    "net_acc_front": "m/s^2", "net_acc_rear": "m/s^2", "ode_residual": "m/s^2",
    "omega": "rad/s",
}


@dataclass(frozen=True)
class PaperClosedForm:
    """The paper's printed closed forms sampled over the front-wheel travel ``x``.

    All arrays have the shape of ``x`` and are read-only.  "front" is point A (above the front
    axle), "rear" is point B (above the rear axle).

    Attributes
    ----------
    x : numpy.ndarray
        Front-wheel travel from the section start, m.
    t : numpy.ndarray
        Absolute time ``x/v``, s (condition III's ``"phase"`` clock is internal to the formula).
    condition : numpy.ndarray of str
        Road condition of each sample: ``"I"``, ``"II"`` or ``"III"``.
    y_front, y_rear : numpy.ndarray
        Road height under the front / rear wheel as the paper sets it in each condition
        (Eqs. 7, 19, 24), m.
    u_front, u_rear : numpy.ndarray
        Absolute vertical displacement ``u_A``, ``u_B`` as printed (Eqs. 16, 21, 26), m.
    vel_front, vel_rear : numpy.ndarray
        ``du/dt`` of the printed expressions, m/s.
    net_front, net_rear : numpy.ndarray
        Net displacement ``δ = u − y`` (Eq. 6, spring deflection), m.
    acc_front, acc_rear : numpy.ndarray
        ``d²u/dt²`` of the printed expressions (absolute vertical acceleration), m/s².
    net_acc_front, net_acc_rear : numpy.ndarray
        ``d²δ/dt²`` (second time derivative of the net displacement), m/s².
    ode_residual : numpy.ndarray
        ``d²u_A/dt² + ω² (u_A − y_A)``, m/s²: Eq. (11) divided by ``m(b²+c²)/(b+c)``, zero for a
        true solution of the paper's own ODE.
    omega : float
        Natural frequency of Eq. (12), rad/s.
    """

    x: np.ndarray = field(metadata={"unit": "m"})
    t: np.ndarray = field(metadata={"unit": "s"})
    condition: np.ndarray = field(metadata={"unit": ""})
    y_front: np.ndarray = field(metadata={"unit": "m"})
    y_rear: np.ndarray = field(metadata={"unit": "m"})
    u_front: np.ndarray = field(metadata={"unit": "m"})
    u_rear: np.ndarray = field(metadata={"unit": "m"})
    vel_front: np.ndarray = field(metadata={"unit": "m/s"})
    vel_rear: np.ndarray = field(metadata={"unit": "m/s"})
    net_front: np.ndarray = field(metadata={"unit": "m"})
    net_rear: np.ndarray = field(metadata={"unit": "m"})
    acc_front: np.ndarray = field(metadata={"unit": "m/s^2"})
    acc_rear: np.ndarray = field(metadata={"unit": "m/s^2"})
    net_acc_front: np.ndarray = field(metadata={"unit": "m/s^2"})
    net_acc_rear: np.ndarray = field(metadata={"unit": "m/s^2"})
    ode_residual: np.ndarray = field(metadata={"unit": "m/s^2"})
    omega: float = field(metadata={"unit": "rad/s"})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: every array as a (nested) list, plus ``omega`` and ``units``."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.tolist() if isinstance(value, np.ndarray) else float(value)
        out["units"] = dict(_UNITS)
        return out


def _evaluate(condition: str, x: np.ndarray, p: _Params) -> dict[str, np.ndarray]:
    """Evaluate one condition's printed formula and its time derivatives at ``x``."""
    kap, om, v, h, L = p.kappa, p.omega, p.v, p.h, p.wheelbase
    ratio = p.b / p.c  # Eq. (13): δ_B = (b/c) δ_A
    t = x / v
    zero = np.zeros_like(x)

    # Road under each wheel and its time derivatives (d/dt = v d/dx).
    def wave(arg_x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (h * np.cos(kap * arg_x),
                -h * kap * v * np.sin(kap * arg_x),
                -h * (kap * v) ** 2 * np.cos(kap * arg_x))

    flat = (np.full_like(x, h), zero, zero)

    def decaying_term(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # g = h [1 − cos κx] cos ωτ, the C₁₁/C₁₃ term of Eqs. (16) and (26), with x = v t.
        cos_x, sin_x = np.cos(kap * x), np.sin(kap * x)
        pp, dp, ddp = 1.0 - cos_x, kap * v * sin_x, (kap * v) ** 2 * cos_x
        q, dq, ddq = np.cos(om * tau), -om * np.sin(om * tau), -(om ** 2) * np.cos(om * tau)
        return h * pp * q, h * (dp * q + pp * dq), h * (ddp * q + 2.0 * dp * dq + pp * ddq)

    if condition == "I":
        y_a, y_b = wave(x), flat
        g = decaying_term(t)  # phase starts at x = 0: absolute and phase clocks coincide
    elif condition == "II":
        y_a, y_b = wave(x), wave(x - L)
        c12, c22 = _c2(p)
        cos_t, sin_t = np.cos(om * t), np.sin(om * t)  # absolute clock, fixed by θ = ωΛ/v
        g = (c12 * cos_t + c22 * sin_t,
             om * (-c12 * sin_t + c22 * cos_t),
             -(om ** 2) * (c12 * cos_t + c22 * sin_t))
    elif condition == "III":
        y_a, y_b = flat, wave(x - L)
        tau = t if p.clock == "absolute" else t - p.section_length / v
        g = decaying_term(tau)
    else:
        raise ValueError(f"condition = {condition!r} is not one of {CONDITIONS}")

    # Every printed form is u_A = y_A + g and u_B = y_B + (b/c) g (Eq. 13 built in).
    net_a, net_b = g, tuple(ratio * term for term in g)
    u_a = tuple(ya + ga for ya, ga in zip(y_a, net_a))
    u_b = tuple(yb + gb for yb, gb in zip(y_b, net_b))
    return {
        "t": t,
        "y_front": y_a[0], "y_rear": y_b[0],
        "u_front": u_a[0], "u_rear": u_b[0],
        "vel_front": u_a[1], "vel_rear": u_b[1],
        "net_front": net_a[0], "net_rear": net_b[0],
        "acc_front": u_a[2], "acc_rear": u_b[2],
        "net_acc_front": net_a[2], "net_acc_rear": net_b[2],
        "ode_residual": u_a[2] + om ** 2 * net_a[0],
    }


def _pack(
    x: np.ndarray, labels: np.ndarray, values: dict[str, np.ndarray], omega: float
) -> PaperClosedForm:
    return PaperClosedForm(
        x=_readonly(x),
        condition=_readonly(labels, dtype="<U3"),
        omega=float(omega),
        **{name: _readonly(value) for name, value in values.items()},
    )


def paper_closed_form_condition(
    condition: Condition,
    x: ArrayLike,
    *,
    h: float, s: float, k: float, mass: float, b: float, c: float, v: float,
    section_length: float,
    condition_iii_clock: Clock = "absolute",
) -> PaperClosedForm:
    """Evaluate ONE road condition's printed formula at any ``x`` (no range check).

    Use it to look at a formula on its own closed interval, at a phase boundary from either side,
    or outside its interval.  Parameters as in :func:`paper_closed_form`.

    Parameters
    ----------
    condition : {"I", "II", "III"}
        Which printed formula: Eq. (16), Eq. (21) or Eq. (26).
    x : array_like
        Front-wheel travel, m.

    Returns
    -------
    PaperClosedForm
        Every sample labelled ``condition``.
    """
    p = _params(h, s, k, mass, b, c, v, section_length, condition_iii_clock)
    if condition not in CONDITIONS:
        raise ValueError(f"condition = {condition!r} is not one of {CONDITIONS}")
    xa = np.asarray(x, dtype=float)
    labels = np.full(xa.shape, condition, dtype="<U3")
    return _pack(xa, labels, _evaluate(condition, xa, p), p.omega)


def paper_closed_form(
    x: ArrayLike,
    *,
    h: float, s: float, k: float, mass: float, b: float, c: float, v: float,
    section_length: float,
    condition_iii_clock: Clock = "absolute",
) -> PaperClosedForm:
    """The paper's closed forms (Eqs. 16, 21, 26) over a crossing, evaluated as printed.

    Parameters
    ----------
    x : array_like
        Front-wheel travel from the start of the section, m; every value must lie in
        ``[0, section_length + b + c]`` (the printed forms stop when the rear wheel leaves).
    h : float
        Road amplitude of ``y = h cos(2πx/s)``, m (the flat road sits at height ``h``).
    s : float
        Wavelength (distance between adjacent crests), m (> 0).
    k : float
        Spring stiffness per axle (the same front and rear), N/m (> 0).
    mass : float
        Bus mass ``m``, kg (> 0).
    b : float
        CG to front axle, m (> 0).
    c : float
        CG to rear axle, m (> 0).
    v : float
        Constant speed, m/s (> 0); ``x = v t``.
    section_length : float
        Length of the uneven section, m: the paper's ``2ns`` (``= P s`` with ``P = 2n`` full
        waves).  Must be ``>= b + c``.  See :func:`section_length_from_paper_n`.
    condition_iii_clock : {"absolute", "phase"}, optional
        Time ``t`` in Eq. (26): ``"absolute"`` (default) ``t = x/v``; ``"phase"``
        ``t = (x − section_length)/v``.  The printed text does not decide (module docstring).

    Returns
    -------
    PaperClosedForm
        Displacements (m), velocities (m/s), accelerations (m/s²) at A and B, per-sample labels
        (I on ``[0, L]``, II on ``(L, Λ]``, III on ``(Λ, Λ + L]``).

    Raises
    ------
    ValueError
        For a parameter out of range or an ``x`` outside ``[0, section_length + b + c]``.
    """
    p = _params(h, s, k, mass, b, c, v, section_length, condition_iii_clock)
    xa = np.asarray(x, dtype=float)
    end = p.section_length + p.wheelbase
    if xa.size and not (np.all(np.isfinite(xa)) and xa.min() >= 0.0 and xa.max() <= end):
        raise ValueError(
            f"x spans [{np.nanmin(xa)!r}, {np.nanmax(xa)!r}] m, outside the allowed range "
            f"[0, section_length + b + c] = [0, {end!r}] m"
        )
    labels = np.where(xa <= p.wheelbase, "I", np.where(xa <= p.section_length, "II", "III"))
    values = {name: np.empty_like(xa) for name in _evaluate("I", xa[:0], p)}
    for cond in CONDITIONS:
        mask = labels == cond
        if np.any(mask):
            for name, value in _evaluate(cond, xa[mask], p).items():
                values[name][mask] = value
    return _pack(xa, labels.astype("<U3"), values, p.omega)


# --------------------------------------------------------------------------------------------
# Peak table (Tables 3–5)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PaperPeakRow:
    """Peaks of the printed closed form over one road condition's closed interval.

    Attributes
    ----------
    condition : str
        ``"I"``, ``"II"`` or ``"III"``.
    x_start, x_end : float
        Interval of front-wheel travel searched, m.
    max_net_front, max_net_rear : float
        ``max |δ_A|``, ``max |δ_B|``, m (the tables' "net displacement", printed there in cm).
    max_net_acc_front, max_net_acc_rear : float
        ``max |d²δ/dt²|`` at A and B, m/s² (one reading of "net acceleration").
    max_acc_front, max_acc_rear : float
        ``max |d²u/dt²|`` at A and B, m/s² (the other reading).
    samples : int
        Number of grid points used.
    """

    condition: str
    x_start: float = field(metadata={"unit": "m"})
    x_end: float = field(metadata={"unit": "m"})
    max_net_front: float = field(metadata={"unit": "m"})
    max_net_rear: float = field(metadata={"unit": "m"})
    max_net_acc_front: float = field(metadata={"unit": "m/s^2"})
    max_net_acc_rear: float = field(metadata={"unit": "m/s^2"})
    max_acc_front: float = field(metadata={"unit": "m/s^2"})
    max_acc_rear: float = field(metadata={"unit": "m/s^2"})
    samples: int

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (SI units)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class PaperPeakTable:
    """Peaks per road condition at one speed, for comparison with the paper's Tables 3–5.

    Attributes
    ----------
    v : float
        Speed, m/s.
    rows : tuple of PaperPeakRow
        One row per condition, in the order I, II, III.
    """

    v: float
    rows: tuple[PaperPeakRow, ...]

    def __getitem__(self, condition: str) -> PaperPeakRow:
        for row in self.rows:
            if row.condition == condition:
                return row
        raise KeyError(f"condition {condition!r} not in {CONDITIONS}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: ``{"v": ..., "rows": [...]}`` (SI units)."""
        return {"v": self.v, "rows": [row.to_dict() for row in self.rows]}

    def format(self) -> str:
        """Text table in the paper's units (displacement cm, acceleration m/s²)."""
        head = (f"v = {self.v:g} m/s   cond  dA [cm]  dB [cm]  d2dA [m/s2]  d2dB [m/s2]"
                f"  d2uA [m/s2]  d2uB [m/s2]")
        lines = [head]
        for r in self.rows:
            lines.append(
                f"{'':16}{r.condition:>4} {100 * r.max_net_front:8.2f} {100 * r.max_net_rear:8.2f}"
                f" {r.max_net_acc_front:12.3f} {r.max_net_acc_rear:12.3f}"
                f" {r.max_acc_front:12.3f} {r.max_acc_rear:12.3f}"
            )
        return "\n".join(lines)


def paper_peak_table(
    *,
    h: float, s: float, k: float, mass: float, b: float, c: float, v: float,
    section_length: float,
    condition_iii_clock: Clock = "absolute",
    samples: int | None = None,
) -> PaperPeakTable:
    """Maximum |net displacement| and |acceleration| per road condition (Tables 3–5).

    Each condition's printed formula is sampled on its own closed interval (I ``[0, L]``,
    II ``[L, Λ]``, III ``[Λ, Λ + L]``) — the paper's intervals, and the way its figures are
    drawn — so a boundary value counts for both conditions that meet there.

    Parameters
    ----------
    h, s, k, mass, b, c, v, section_length, condition_iii_clock
        As in :func:`paper_closed_form`.
    samples : int, optional
        Grid points per condition.  Default: enough for 400 points per shortest period in ``x``
        (the wavelength ``s`` or the free-vibration length ``2πv/ω``), at least 2001; the relative
        error of a sampled peak is then below ``1 − cos(π/400) ≈ 3e-5``.

    Returns
    -------
    PaperPeakTable
        Rows for I, II, III, SI units (multiply displacements by 100 for the tables' cm).
    """
    p = _params(h, s, k, mass, b, c, v, section_length, condition_iii_clock)
    L, lam = p.wheelbase, p.section_length
    intervals = {"I": (0.0, L), "II": (L, lam), "III": (lam, lam + L)}
    shortest = min(p.s, 2.0 * math.pi * p.v / p.omega)
    rows = []
    for cond in CONDITIONS:
        x0, x1 = intervals[cond]
        n = samples if samples is not None else max(2001, math.ceil(400 * (x1 - x0) / shortest) + 1)
        if n < 2:
            raise ValueError(f"samples = {samples!r} is outside the allowed range (>= 2)")
        xs = np.linspace(x0, x1, n)
        r = _evaluate(cond, xs, p)
        rows.append(PaperPeakRow(
            condition=cond, x_start=x0, x_end=x1,
            max_net_front=float(np.max(np.abs(r["net_front"]))),
            max_net_rear=float(np.max(np.abs(r["net_rear"]))),
            max_net_acc_front=float(np.max(np.abs(r["net_acc_front"]))),
            max_net_acc_rear=float(np.max(np.abs(r["net_acc_rear"]))),
            max_acc_front=float(np.max(np.abs(r["acc_front"]))),
            max_acc_rear=float(np.max(np.abs(r["acc_rear"]))),
            samples=int(n),
        ))
    return PaperPeakTable(v=float(p.v), rows=tuple(rows))
