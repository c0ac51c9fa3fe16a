"""Independent exact oracle for the `halfcar` and `paper` models crossing a cosine section.

Nothing here imports `busopt`: the equations are written out again from the conventions stated
below (and in the README), so that busopt's CasADi/CVODES numbers can be checked against
something that shares no code with them.  The second part of the module, `ExactRoute`, extends the
oracle to every road feature (bump, hump, table, measured profile), several features on one route,
seats, pitch, and the ISO 2631-1 weightings Wk and Wf written again from the ISO 8041-1 formulas.

Conventions
-----------
SI units; displacements from static equilibrium on flat road, positive up, gravity dropped.
The front wheel is at distance x = v t along the road, the rear wheel at x - L.  The road is

    y(x) = h (cos(2 pi x / s) - 1)   for 0 <= x <= ell  (ell = section_length),   y = 0 elsewhere.

Phases
------
The crossing is split at every x where a wheel enters or leaves the section, i.e. at the sorted
boundaries {0, ell, L, ell + L}, plus a flat tail of length `tail` after x = ell + L.  Each phase is
labelled by which wheels are on the section at its midpoint: "I" (front only), "II" (both),
"III" (rear only), "between" (neither, front has left and rear has not arrived: only if ell < L),
"tail" (neither, after the rear has left).  Zero-length phases (e.g. ell == L) are dropped.

Augmented LTI state
-------------------
We work in time t (x = v t).  Inside a phase the road under wheel w (w = A front, B rear, with
entry point x_w = 0 for A and x_w = L for B) is either 0 or

    y_w(t) = h cos(phi_w) - h,      phi_w = omega (t - x_w / v),   omega = 2 pi v / s.

This is the output of the exosystem with three states

    e1 = h cos(phi_w),   e2 = -h sin(phi_w),   e3 = -h,
    e1' = omega e2,      e2' = -omega e1,      e3' = 0,

so that  y_w = e1 + e3,   dy_w/dt = omega e2,   d2y_w/dt2 = -omega^2 e1.
The full layout is X = [vehicle states; e_A (3); e_B (3)].  A phase keeps only the exosystems of
the wheels that are on the section: an off-section wheel's three states (and its rows and columns
of A) are dropped, so its road input is exactly 0 (not a 1e-17 residue of the Pade solve in expm).
At each phase start the vehicle states are carried over from the end of the previous phase
(displacements and velocities are continuous) and the exosystem states are set to their exact
values at the phase start (h cos(omega (x0 - x_w)/v ...) or 0).  Then, exactly,

    X(t) = expm(A (t - t0)) X(t0)      on the phase t0 <= t <= t1.

Vehicle states:
  * halfcar: [z, theta, z', theta'] (heave of the CG, pitch nose-up).  z_A = z + b theta,
    z_B = z - c theta, delta_w = z_w - y_w, F_A = -k_f delta_A - c_f delta_A',
    F_B = -k_r delta_B - c_r delta_B', m z'' = F_A + F_B, I theta'' = b F_A - c F_B.
  * halfcar4: [z, theta, z_uf, z_ur, z', theta', z_uf', z_ur'], the half car on an unsprung mass
    and a tyre per axle, the tyre always in contact (no lift-off: the system stays linear).
    The suspension acts between body point and wheel, F_A = -k_f (z_A - z_uf) - c_f (z_A' - z_uf'),
    the tyre between wheel and road, T_A = k_tf (y_A - z_uf) + c_tf (y_A' - z_uf');
    m z'' = F_A + F_B, I theta'' = b F_A - c F_B, m_uf z_uf'' = T_A - F_A, m_ur z_ur'' = T_B - F_B.
    Its deflection is the suspension's (z_A - z_uf); it adds the wheel displacement and
    acceleration, the tyre deflection y - z_u and the dynamic tyre load T.
  * paper: [u_A, u_A'], M u_A'' + K (u_A - y_A) = 0 with rho = k_f b/(k_r c), M = m (c + b rho)/L,
    K = k_f L / c;  u_B = rho (u_A - y_A) + y_B, theta = (u_A - u_B)/L.

Every reported quantity q is linear in X: q = C_q X.  Because X' = A X holds exactly (the exosystem
reproduces the road derivatives), the velocity of a displacement q is C_q A X and its acceleration
C_q A^2 X: the accelerations are the equations of motion evaluated at the sample, never a difference
of samples.

Sampling accuracy
-----------------
Samples are taken at n_per_phase uniform points in x per phase (both ends included, so every
boundary x appears twice, once per phase).  Three ways of evaluating X at the samples were measured
(paper bus, 2001 samples per phase, undamped, against the closed-form free vibration of the tail
and the closed-form forced response of phase I):
  * "step", X_{i+1} = expm(A dt) X_i: the rounding accumulates, ~1.6e-12 to 3e-12 relative after
    2001 steps (about 10-50x worse than the others);
  * "direct", X_i = expm(A tau_i) X0 for every sample: 2e-15 (phase I) to 1.7e-13 (2 s tail),
    growing only with the phase angle omega tau itself (1e-12 for a 20 s tail, which is the
    conditioning of the problem, not of the method); but 2001 expm calls per phase (~30 ms);
  * "two-level" (the default): with i = q K + r, K = ceil(sqrt(n)),
    X_i = expm(A r dt) [expm(A q K dt) X0], both factors direct, so every sample is two products
    away from X0 whatever n is: the same accuracy as "direct" (they agree to ~3e-14) with ~2 sqrt(n)
    expm calls (~2 ms per phase).  The last sample of a phase is expm(A (t1 - t0)) X0 exactly.

Peaks
-----
`exact_peaks` takes the sampled max of |q| in a window and refines each leading sampled local
maximum by Brent root-finding of q'(t) = C_q A X(t) (evaluated exactly from the nearest sample,
X(t) = expm(A (t - t_i)) X_i), so the returned peak is the continuous peak to ~1e-13 relative.
Accelerations jump at phase boundaries (y'' jumps); each phase is treated on its own closed
interval, so the one-sided limits at the ends count.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

__all__ = ["exact_halfcar", "exact_halfcar4", "HALFCAR4_QUANTITIES", "exact_paper", "exact_peaks", "exact_value", "phase_layout", "QUANTITIES",
           "ExactRoute", "iso_weighting_response", "ISO_WEIGHTINGS"]

#: names of the per-sample quantities (all linear in the augmented state)
QUANTITIES = (
    "front_axle_displacement", "front_axle_velocity", "front_axle_acceleration", "front_axle_deflection",
    "rear_axle_displacement", "rear_axle_velocity", "rear_axle_acceleration", "rear_axle_deflection",
    "pitch", "heave", "road_front", "road_rear",
)


# ----------------------------------------------------------------------------------------- phases
def phase_layout(section_length: float, L: float, tail: float):
    """Phases of the crossing as a list of (label, x_start, x_end, front_on, rear_on)."""
    ell = float(section_length)
    if ell <= 0:
        raise ValueError(f"section_length must be > 0, got {ell}")
    if tail < 0:
        raise ValueError(f"tail must be >= 0, got {tail}")
    cuts = sorted({0.0, ell, float(L), ell + L})
    if tail > 0:
        cuts.append(ell + L + tail)
    phases = []
    for x0, x1 in zip(cuts[:-1], cuts[1:]):
        if x1 - x0 <= 0:
            continue
        xm = 0.5 * (x0 + x1)
        front_on = 0.0 < xm < ell
        rear_on = 0.0 < xm - L < ell
        if front_on and rear_on:
            label = "II"
        elif front_on:
            label = "I"
        elif rear_on:
            label = "III"
        elif xm < ell + L:
            label = "between"
        else:
            label = "tail"
        phases.append((label, x0, x1, front_on, rear_on))
    return phases


# ------------------------------------------------------------------------- augmented-state models
NE = 3  # exosystem states per wheel


def _exo_block(omega: float) -> np.ndarray:
    return np.array([[0.0, omega, 0.0], [-omega, 0.0, 0.0], [0.0, 0.0, 0.0]])


def _exo_state(h: float, omega_x: float, x0: float, x_w: float, on: bool) -> np.ndarray:
    """Exosystem state of a wheel entering at x_w, at front-wheel position x0 (phase start)."""
    if not on:
        return np.zeros(NE)
    phi = omega_x * (x0 - x_w)
    return np.array([h * math.cos(phi), -h * math.sin(phi), -h])


class _Model:
    """Vehicle part of the augmented system: nv states, A-matrix builder and output rows."""

    nv: int

    def build_A(self, omega: float, front_on: bool, rear_on: bool) -> np.ndarray:  # pragma: no cover
        """Full-layout augmented matrix of a phase (omega: road frequency in rad/s)."""
        raise NotImplementedError

    def output_rows(self, A: np.ndarray, omega: float) -> dict[str, np.ndarray]:  # pragma: no cover
        """Row C_q (full layout) of every quantity in QUANTITIES: q = C_q X."""
        raise NotImplementedError

    # indices into the augmented state
    def iA(self):
        return slice(self.nv, self.nv + NE)

    def iB(self):
        return slice(self.nv + NE, self.nv + 2 * NE)

    def road_rows(self, omega: float):
        """Rows giving y_w, dy_w/dt for both wheels (zero contribution when the block is off)."""
        n = self.nv + 2 * NE
        yA, dyA, yB, dyB = (np.zeros(n) for _ in range(4))
        a, bb = self.nv, self.nv + NE
        yA[a] = 1.0
        yA[a + 2] = 1.0
        dyA[a + 1] = omega
        yB[bb] = 1.0
        yB[bb + 2] = 1.0
        dyB[bb + 1] = omega
        return yA, dyA, yB, dyB


class _HalfCar(_Model):
    nv = 4

    def __init__(self, m, I, b, c, k_f, k_r, c_f, c_r):
        self.m, self.I, self.b, self.c = float(m), float(I), float(b), float(c)
        self.k_f, self.k_r, self.c_f, self.c_r = float(k_f), float(k_r), float(c_f), float(c_r)

    def _rows(self, omega):
        """Rows (over the augmented state) of z_A, z_A', z_B, z_B', y_A, y_A', y_B, y_B'."""
        n = self.nv + 2 * NE
        b, c = self.b, self.c
        zA, vA, zB, vB = (np.zeros(n) for _ in range(4))
        zA[0], zA[1] = 1.0, b
        vA[2], vA[3] = 1.0, b
        zB[0], zB[1] = 1.0, -c
        vB[2], vB[3] = 1.0, -c
        return (zA, vA, zB, vB) + self.road_rows(omega)

    def build_A(self, omega, front_on, rear_on):
        n = self.nv + 2 * NE
        zA, vA, zB, vB, yA, dyA, yB, dyB = self._rows(omega)
        A = np.zeros((n, n))
        if front_on:
            A[self.iA(), self.iA()] = _exo_block(omega)
        if rear_on:
            A[self.iB(), self.iB()] = _exo_block(omega)
        # road rows only see the exosystem states, which are zero when a wheel is off
        FA = -self.k_f * (zA - yA) - self.c_f * (vA - dyA)
        FB = -self.k_r * (zB - yB) - self.c_r * (vB - dyB)
        A[0, 2] = 1.0
        A[1, 3] = 1.0
        A[2] = (FA + FB) / self.m
        A[3] = (self.b * FA - self.c * FB) / self.I
        return A

    def output_rows(self, A, omega):
        zA, vA, zB, vB, yA, dyA, yB, dyB = self._rows(omega)
        heave = np.zeros_like(zA)
        heave[0] = 1.0
        pitch = np.zeros_like(zA)
        pitch[1] = 1.0
        return {
            "front_axle_displacement": zA, "front_axle_velocity": vA,
            "front_axle_acceleration": vA @ A, "front_axle_deflection": zA - yA,
            "rear_axle_displacement": zB, "rear_axle_velocity": vB,
            "rear_axle_acceleration": vB @ A, "rear_axle_deflection": zB - yB,
            "pitch": pitch, "heave": heave, "road_front": yA, "road_rear": yB,
        }


#: quantities of the 4-DOF half car: those of the half car plus the wheels and tyres
HALFCAR4_QUANTITIES = QUANTITIES + tuple(
    f"{side}_{q}" for side in ("front", "rear")
    for q in ("wheel_displacement", "wheel_acceleration", "tyre_deflection", "dynamic_tyre_load"))


class _HalfCar4(_Model):
    nv = 8
    quantities = HALFCAR4_QUANTITIES

    def __init__(self, m, I, b, c, k_f, k_r, c_f, c_r, m_uf, m_ur, k_tf, k_tr, c_tf, c_tr):
        self.m, self.I, self.b, self.c = float(m), float(I), float(b), float(c)
        self.k = (float(k_f), float(k_r))
        self.cs = (float(c_f), float(c_r))
        self.mu = (float(m_uf), float(m_ur))
        self.kt = (float(k_tf), float(k_tr))
        self.ct = (float(c_tf), float(c_tr))

    def _rows(self, omega):
        """Rows of the body points, the wheels (displacement, velocity) and the roads, per axle."""
        n = self.nv + 2 * NE
        b, c = self.b, self.c
        zA, vA, zB, vB, uA, duA, uB, duB = (np.zeros(n) for _ in range(8))
        zA[0], zA[1] = 1.0, b
        vA[4], vA[5] = 1.0, b
        zB[0], zB[1] = 1.0, -c
        vB[4], vB[5] = 1.0, -c
        uA[2], uB[3], duA[6], duB[7] = 1.0, 1.0, 1.0, 1.0
        return (zA, vA, zB, vB, uA, duA, uB, duB) + self.road_rows(omega)

    def _forces(self, omega):
        """Rows of the suspension forces on the body and the tyre forces on the wheels."""
        zA, vA, zB, vB, uA, duA, uB, duB, yA, dyA, yB, dyB = self._rows(omega)
        F = [-self.k[0] * (zA - uA) - self.cs[0] * (vA - duA), -self.k[1] * (zB - uB) - self.cs[1] * (vB - duB)]
        T = [self.kt[0] * (yA - uA) + self.ct[0] * (dyA - duA), self.kt[1] * (yB - uB) + self.ct[1] * (dyB - duB)]
        return F, T

    def build_A(self, omega, front_on, rear_on):
        n = self.nv + 2 * NE
        A = np.zeros((n, n))
        if front_on:
            A[self.iA(), self.iA()] = _exo_block(omega)
        if rear_on:
            A[self.iB(), self.iB()] = _exo_block(omega)
        F, T = self._forces(omega)
        for i in range(4):
            A[i, 4 + i] = 1.0
        A[4] = (F[0] + F[1]) / self.m
        A[5] = (self.b * F[0] - self.c * F[1]) / self.I
        A[6] = (T[0] - F[0]) / self.mu[0]
        A[7] = (T[1] - F[1]) / self.mu[1]
        return A

    def output_rows(self, A, omega):
        zA, vA, zB, vB, uA, duA, uB, duB, yA, dyA, yB, dyB = self._rows(omega)
        _, T = self._forces(omega)
        heave, pitch = np.zeros_like(zA), np.zeros_like(zA)
        heave[0], pitch[1] = 1.0, 1.0
        return {
            "front_axle_displacement": zA, "front_axle_velocity": vA,
            "front_axle_acceleration": vA @ A, "front_axle_deflection": zA - uA,
            "rear_axle_displacement": zB, "rear_axle_velocity": vB,
            "rear_axle_acceleration": vB @ A, "rear_axle_deflection": zB - uB,
            "pitch": pitch, "heave": heave, "road_front": yA, "road_rear": yB,
            "front_wheel_displacement": uA, "front_wheel_acceleration": duA @ A,
            "front_tyre_deflection": yA - uA, "front_dynamic_tyre_load": T[0],
            "rear_wheel_displacement": uB, "rear_wheel_acceleration": duB @ A,
            "rear_tyre_deflection": yB - uB, "rear_dynamic_tyre_load": T[1],
        }


class _Paper(_Model):
    nv = 2

    def __init__(self, m, b, c, k_f, k_r):
        self.m, self.b, self.c, self.k_f, self.k_r = map(float, (m, b, c, k_f, k_r))
        L = self.b + self.c
        self.L = L
        self.rho = self.k_f * self.b / (self.k_r * self.c)
        self.M = self.m * (self.c + self.b * self.rho) / L
        self.K = self.k_f * L / self.c

    def build_A(self, omega, front_on, rear_on):
        n = self.nv + 2 * NE
        yA = self.road_rows(omega)[0]
        A = np.zeros((n, n))
        if front_on:
            A[self.iA(), self.iA()] = _exo_block(omega)
        if rear_on:
            A[self.iB(), self.iB()] = _exo_block(omega)
        uA = np.zeros(n)
        uA[0] = 1.0
        A[0, 1] = 1.0
        A[1] = -(self.K / self.M) * (uA - yA)
        return A

    def output_rows(self, A, omega):
        n = self.nv + 2 * NE
        yA, dyA, yB, dyB = self.road_rows(omega)
        uA = np.zeros(n)
        uA[0] = 1.0
        uB = self.rho * (uA - yA) + yB
        # X' = A X exactly, so d/dt of any linear output row r is r @ A
        return {
            "front_axle_displacement": uA, "front_axle_velocity": uA @ A,
            "front_axle_acceleration": uA @ A @ A, "front_axle_deflection": uA - yA,
            "rear_axle_displacement": uB, "rear_axle_velocity": uB @ A,
            "rear_axle_acceleration": uB @ A @ A, "rear_axle_deflection": uB - yB,
            "pitch": (uA - uB) / self.L, "heave": (self.c * uA + self.b * uB) / self.L,
            "road_front": yA, "road_rear": yB,
        }


# ------------------------------------------------------------------------ per-phase system, march
def phase_system(model: _Model, phase, X_prev_vehicle, h, s, v, L):
    """The per-phase pair (A, X0) on the phase's augmented state, plus `keep`, the indices of that
    state in the full layout [vehicle; e_A; e_B] (an off-section wheel's exosystem is left out)."""
    label, x0, x1, front_on, rear_on = phase
    omega_x = 2.0 * math.pi / s            # rad per metre
    omega = omega_x * v                     # rad per second
    A = model.build_A(omega, front_on, rear_on)
    X0 = np.concatenate([
        np.asarray(X_prev_vehicle, dtype=float),
        _exo_state(h, omega_x, x0, 0.0, front_on),
        _exo_state(h, omega_x, x0, L, rear_on),
    ])
    keep = np.concatenate([np.arange(model.nv),
                           np.arange(model.nv, model.nv + NE) if front_on else [],
                           np.arange(model.nv + NE, model.nv + 2 * NE) if rear_on else []]).astype(int)
    return A[np.ix_(keep, keep)], X0[keep], keep


def propagate(A: np.ndarray, X0: np.ndarray, taus: np.ndarray, method: str = "two-level") -> np.ndarray:
    """States X(t0 + tau) for each tau (shape (len(taus), n)).

    "two-level" (default, uniform taus): expm(A r dtau) expm(A q K dtau) X0 with K ~ sqrt(n);
    "direct": expm(A tau_i) X0 for every sample (batched, ~20x slower, same accuracy);
    "step": repeated multiplication by expm(A dtau) -- kept to measure its accumulated error.
    """
    taus = np.asarray(taus, dtype=float)
    if method == "direct":
        Phi = expm(A[None, :, :] * taus[:, None, None])
        return Phi @ X0
    if method == "two-level":
        # uniform taus, tau_i = tau_0 + (q K + r) dtau: X_i = expm(A r dtau) expm(A (tau_0 + q K dtau)) X0,
        # both factors computed directly: ~2 sqrt(n) expm calls, error independent of n.
        n = len(taus)
        dt = (taus[-1] - taus[0]) / (n - 1) if n > 1 else 0.0
        K = max(1, int(math.ceil(math.sqrt(n))))
        q = np.arange(0, n, K)
        anchors = expm(A[None, :, :] * (taus[0] + q * dt)[:, None, None]) @ X0        # (nq, ns)
        Phi_r = expm(A[None, :, :] * (np.arange(K) * dt)[:, None, None])              # (K, ns, ns)
        out = np.einsum("rij,qj->qri", Phi_r, anchors).reshape(-1, len(X0))[:n]
        out[-1] = expm(A * taus[-1]) @ X0  # the phase end exactly, free of the rounding of dt
        return out
    if method == "step":
        dt = taus[1] - taus[0]
        P = expm(A * dt)
        out = np.empty((len(taus), len(X0)))
        out[0] = expm(A * taus[0]) @ X0
        for i in range(1, len(taus)):
            out[i] = P @ out[i - 1]
        return out
    raise ValueError(f"method must be 'two-level', 'direct' or 'step', got {method!r}")


def _crossing(model, h, s, section_length, v, tail, n_per_phase, L, method="two-level"):
    if v <= 0:
        raise ValueError(f"v must be > 0, got {v}")
    if s <= 0:
        raise ValueError(f"s must be > 0, got {s}")
    if n_per_phase < 2:
        raise ValueError(f"n_per_phase must be >= 2, got {n_per_phase}")
    omega = 2.0 * math.pi / s * v
    phases = phase_layout(section_length, L, tail)
    Xv = np.zeros(model.nv)
    names = getattr(model, "quantities", QUANTITIES)
    cols = {k: [] for k in names}
    xs, labels, segs = [], [], []
    for ph in phases:
        label, x0, x1, _, _ = ph
        A, X0, keep = phase_system(model, ph, Xv, h, s, v, L)
        xg = np.linspace(x0, x1, n_per_phase)
        taus = (xg - x0) / v
        X = propagate(A, X0, taus, method)
        # output rows on the full layout, restricted to the kept states (the dropped states are
        # identically zero and their rows/columns of the full A are zero, so r A restricts too)
        A_full = model.build_A(omega, ph[3], ph[4])
        rows = {k: r[keep] for k, r in model.output_rows(A_full, omega).items()}
        for k in names:
            cols[k].append(X @ rows[k])
        xs.append(xg)
        labels.append(np.full(n_per_phase, label, dtype=object))
        segs.append({"label": label, "x0": x0, "x1": x1, "t0": x0 / v, "t1": x1 / v,
                     "A": A, "X0": X0, "X": X, "t": x0 / v + taus, "rows": rows})
        Xv = X[-1, : model.nv].copy()
    x = np.concatenate(xs)
    res = {"x": x, "t": x / v, "phase": np.concatenate(labels).astype(str)}
    for k in names:
        res[k] = np.concatenate(cols[k])
    res["_segments"] = segs  # everything exact_peaks / exact_value need to evaluate between samples
    return res


def exact_halfcar(m, I, b, c, k_f, k_r, c_f, c_r, h, s, section_length, v, tail,
                  n_per_phase=2001, method="two-level"):
    """Exact response of the pitch-plane half car (heave + pitch) crossing the cosine section."""
    model = _HalfCar(m, I, b, c, k_f, k_r, c_f, c_r)
    return _crossing(model, h, s, section_length, v, tail, n_per_phase, float(b) + float(c), method)


def exact_halfcar4(m, I, b, c, k_f, k_r, c_f, c_r, m_uf, m_ur, k_tf, k_tr, c_tf, c_tr, h, s, section_length, v,
                   tail, n_per_phase=2001, method="two-level"):
    """Exact response of the 4-DOF half car (tyres always in contact) crossing the cosine section;
    its quantities are :data:`HALFCAR4_QUANTITIES`."""
    model = _HalfCar4(m, I, b, c, k_f, k_r, c_f, c_r, m_uf, m_ur, k_tf, k_tr, c_tf, c_tr)
    return _crossing(model, h, s, section_length, v, tail, n_per_phase, float(b) + float(c), method)


def exact_paper(m, b, c, k_f, k_r, h, s, section_length, v, tail, n_per_phase=2001, method="two-level"):
    """Exact response of the paper's one-DOF model (Eq. 11 generalised) crossing the cosine section."""
    model = _Paper(m, b, c, k_f, k_r)
    return _crossing(model, h, s, section_length, v, tail, n_per_phase, model.L, method)


# ------------------------------------------------------------------------- evaluation and peaks
def _seg_state(seg, t):
    """Exact augmented state at time t inside segment seg, from the nearest stored sample."""
    ts = seg["t"]
    i = int(np.clip(np.searchsorted(ts, t), 0, len(ts) - 1))
    if i > 0 and abs(ts[i - 1] - t) < abs(ts[i] - t):
        i -= 1
    return expm(seg["A"] * (t - ts[i])) @ seg["X"][i]


def exact_value(result, name, t, phase_index=None):
    """Exact value of quantity `name` at time t (in phase number phase_index, else the first phase
    whose closed interval contains t)."""
    segs = result["_segments"]
    if phase_index is None:
        phase_index = next(j for j, sg in enumerate(segs) if sg["t0"] <= t <= sg["t1"])
    seg = segs[phase_index]
    return float(seg["rows"][name] @ _seg_state(seg, t))


def _window_segments(result, window):
    """(segment, t_lo, t_hi) pieces selected by window: None (all), a phase label, a list of
    labels, or a tuple (x_lo, x_hi) of front-wheel positions."""
    segs = result["_segments"]
    v = result["x"][-1] / result["t"][-1]
    if window is None:
        return [(sg, sg["t0"], sg["t1"]) for sg in segs]
    if isinstance(window, str):
        window = [window]
    if isinstance(window, tuple) and len(window) == 2 and all(isinstance(w, (int, float)) for w in window):
        lo, hi = float(window[0]) / v, float(window[1]) / v
        out = []
        for sg in segs:
            a, b = max(lo, sg["t0"]), min(hi, sg["t1"])
            if a <= b:
                out.append((sg, a, b))
        if not out:
            raise ValueError(f"window {window} selects no part of the crossing")
        return out
    labels = set(window)
    known = {sg["label"] for sg in segs}
    if not labels <= known:
        raise ValueError(f"unknown phase label(s) {sorted(labels - known)}; this crossing has {sorted(known)}")
    return [(sg, sg["t0"], sg["t1"]) for sg in segs if sg["label"] in labels]


def _piece_candidates(seg, row, t_lo, t_hi):
    """Times and |q| = |row @ X| of the samples strictly inside [t_lo, t_hi] plus the two ends
    (evaluated exactly), each time once: (t, |q|, idx), idx = sample index or -1 for an end."""
    ts = seg["t"]
    sel = np.nonzero((ts > t_lo) & (ts < t_hi))[0]  # strictly inside: the ends are added once
    t = np.concatenate([[t_lo], ts[sel], [t_hi]])
    q = np.concatenate([[row @ _seg_state(seg, t_lo)], seg["X"][sel] @ row, [row @ _seg_state(seg, t_hi)]])
    idx = np.concatenate([[-1], sel, [-1]])
    return t, np.abs(q), idx


def _refine(seg, drow, row, l, r):
    """|q| at the root of q' on [l, r] if q' changes sign there, else None."""
    def dq(t):
        return float(drow @ _seg_state(seg, t))

    gl, gr = dq(l), dq(r)
    if gl == 0.0:
        return abs(float(row @ _seg_state(seg, l))), l
    if gl * gr < 0:
        tr = brentq(dq, l, r, xtol=1e-15 * max(1.0, abs(r)), rtol=4 * np.finfo(float).eps, maxiter=200)
        return abs(float(row @ _seg_state(seg, tr))), tr
    return None


def _window_peak(pieces, name):
    """Continuous max |q| over the pieces: (value, t)."""
    samples = [(seg, *_piece_candidates(seg, seg["rows"][name], a, b)) for seg, a, b in pieces]
    smax = max(aq.max() for _, _, aq, _ in samples)
    best = max(((aq.max(), t[np.argmax(aq)]) for _, t, aq, _ in samples), key=lambda p: p[0])
    if smax == 0.0:
        return best
    for seg, t, aq, _ in samples:
        # between samples |q| can exceed the sampled max by at most ~ |q''| dt^2 / 8; keep (with a
        # wide margin) every sampled local max that could still win, and refine it
        dt = np.max(np.diff(t)) if len(t) > 1 else 0.0
        wmax = np.max(np.abs(np.linalg.eigvals(seg["A"])))
        margin = min(1.0, 10.0 * (wmax * dt) ** 2 + 1e-12)
        row = seg["rows"][name]
        drow = row @ seg["A"]
        for j in np.nonzero(aq >= smax * (1.0 - margin))[0]:
            left = aq[j - 1] <= aq[j] if j > 0 else True
            right = aq[j + 1] <= aq[j] if j < len(t) - 1 else True
            if not (left and right):
                continue
            brackets = ([(t[j - 1], t[j])] if j > 0 else []) + ([(t[j], t[j + 1])] if j < len(t) - 1 else [])
            for l, r in brackets:
                if r <= l:
                    continue
                p = _refine(seg, drow, row, l, r)
                if p is not None and p[0] > best[0]:
                    best = p
    return best


def exact_peaks(result, window=None, with_location=False, quantities=QUANTITIES):
    """Continuous max |q| of each quantity over the window.

    window: None (whole crossing), a phase label ("I", "II", "III", "between", "tail"), a list of
    labels, or a tuple (x_lo, x_hi) in front-wheel position.  Returns {name: peak}, or with
    with_location=True {name: (peak, t, x)}.
    """
    pieces = _window_segments(result, window)
    v = result["x"][-1] / result["t"][-1]
    out = {}
    for name in quantities:
        val, t = _window_peak(pieces, name)
        out[name] = (float(val), float(t), float(t) * v) if with_location else float(val)
    return out


# ===================================================================================================
# Any route: every road feature, several features, seats, pitch, and the ISO 2631-1 weightings
# ===================================================================================================
#
# The same idea as above, generalised.  A route is a list of features placed along the road (front
# wheel position, flat road y = 0 between and around them).  Each feature is cut into *pieces* of
# road on which the height is one formula of the local coordinate xi = x_wheel - piece_start:
#
#   "cos"   y = C + A cos(k xi)            the cosine section (A = h, C = -h, k = 2 pi / s) and the
#                                          1 - cos bump (A = -H/2, C = H/2, k = 2 pi / l)
#   "poly"  y = c0 + c1 xi + c2 xi^2 + c3 xi^3   a table's ramps and plateau (c2 = c3 = 0), the
#                                          parabolic hump (c1 = 4H/l, c2 = -4H/l^2), and each
#                                          knot interval of a measured profile (the not-a-knot cubic
#                                          spline through the detrended points, built by scipy)
#   "arc"   y = sqrt(R^2 - (xi - chord/2)^2) - (R - H),  R = (chord^2/4 + H^2) / (2 H)   the hump
#
# The crossing is cut at every x where a wheel meets a piece boundary.  Between cuts, a "cos" or
# "poly" road is the output of a linear exosystem (a rotation, or the nilpotent chain of the
# polynomial's x-derivatives, advanced at d xi/dt = v), so the phase is solved exactly by expm of
# the augmented LTI system, as in the first part.  On an "arc" there is no finite exosystem: that
# phase is integrated by scipy's DOP853 at rtol 1e-12 with the road and its derivatives in closed
# form.  The vehicle is written as S' = F S + G u with u = [y, dy/dt, d2y/dt2] under the front and
# the rear wheel; every output is q = Cq S + Dq u.
#
# Weightings.  Each requested point carries its own Wk and Wf filters (8 states each), driven by
# that point's absolute acceleration (not an interpolation of axle filters).  The filters are the
# ISO 8041-1 stages written again here, each realised in controllable canonical form in physical
# units (xi'' + (w/Q) xi' + w^2 xi = input; output n2 xi'' + n1 xi' + n0 xi), cascaded: a
# different realisation from busopt's frequency-normalised one.  Running integrals (int a^2,
# int a_w^2, int a_w^4, int a_wf^2) are Gauss-Legendre quadratures of the exact states.

_SQRT2 = math.sqrt(2.0)

#: ISO 8041-1 weighting parameters [Hz, -]: f1, f2 band limits (Q 1/sqrt2), a-v transition f3 (zero;
#: inf: none), f4, Q4, upward step f5, Q5, f6, Q6, gain K.  Wf has no transition zero (f3 = inf):
#: with f3 = 0.25 Hz the factors miss ISO 8041-1 Table B.5 by a factor up to 8 (checked in
#: tests/test_oracle_features.py against the table typed in tests/test_weighting.py).
ISO_WEIGHTINGS = {
    "Wk": dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, Q4=0.63, f5=2.37, Q5=0.91, f6=3.35, Q6=0.91, K=1.0),
    "Wf": dict(f1=0.08, f2=0.63, f3=math.inf, f4=0.25, Q4=0.86, f5=0.0625, Q5=0.80, f6=0.10, Q6=0.80, K=1.0),
}


def _iso_stages(name):
    """The stages of an ISO weighting as (n2, n1, n0, a1, a0): (n2 s^2 + n1 s + n0)/(s^2 + a1 s + a0)."""
    p = ISO_WEIGHTINGS[name]
    w = {k: 2.0 * math.pi * p[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6")}
    w3_inv = 0.0 if math.isinf(p["f3"]) else 1.0 / w["f3"]
    # high-pass 1/(1 + sqrt2 w1/s + (w1/s)^2), low-pass 1/(1 + sqrt2 s/w2 + (s/w2)^2),
    # transition (1 + s/w3)/(1 + s/(Q4 w4) + (s/w4)^2),
    # step (1 + s/(Q5 w5) + (s/w5)^2)/(1 + s/(Q6 w6) + (s/w6)^2) (w5/w6)^2, all times K
    w1, w2, w4, w5, w6 = w["f1"], w["f2"], w["f4"], w["f5"], w["f6"]
    return [
        (1.0, 0.0, 0.0, _SQRT2 * w1, w1 * w1),
        (0.0, 0.0, w2 * w2, _SQRT2 * w2, w2 * w2),
        (0.0, w4 * w4 * w3_inv, w4 * w4, w4 / p["Q4"], w4 * w4),
        (p["K"], p["K"] * w5 / p["Q5"], p["K"] * w5 * w5, w6 / p["Q6"], w6 * w6),
    ]


def iso_weighting_response(name, f_hz):
    """|H(j 2 pi f)| of the oracle's weighting (to check it against the ISO tables)."""
    s = 2j * math.pi * np.asarray(f_hz, dtype=float)
    h = np.ones_like(s)
    for n2, n1, n0, a1, a0 in _iso_stages(name):
        h = h * (n2 * s * s + n1 * s + n0) / (s * s + a1 * s + a0)
    return h


def _iso_state_space(name):
    """(A, B, C, D) of the cascade, controllable canonical form per stage, physical units."""
    A = np.zeros((0, 0))
    B = np.zeros((0, 1))
    C = np.zeros((1, 0))
    D = np.ones((1, 1))
    for n2, n1, n0, a1, a0 in _iso_stages(name):
        As = np.array([[0.0, 1.0], [-a0, -a1]])
        Bs = np.array([[0.0], [1.0]])
        Cs = np.array([[n0 - n2 * a0, n1 - n2 * a1]])  # n2 xi'' = n2 (u - a1 xi' - a0 xi)
        Ds = np.array([[n2]])
        n = A.shape[0]
        A = np.block([[A, np.zeros((n, 2))], [Bs @ C, As]])
        B = np.vstack([B, Bs @ D])
        C = np.hstack([Ds @ C, Cs])
        D = Ds @ D
    return A, B, C, D


def _route_pieces(features):
    """Road pieces (start, end, kind, data) in order along the road, from (position, kind, params)."""
    pieces = []
    for pos, kind, prm in sorted(features, key=lambda f: f[0]):
        pos = float(pos)
        if kind == "cosine":
            h, s, P = prm["amplitude"], prm["wavelength"], prm.get("periods", 1)
            pieces.append((pos, pos + P * s, "cos", (h, -h, 2 * math.pi / s)))
        elif kind == "bump":
            H, ln = prm["height"], prm["length"]
            pieces.append((pos, pos + ln, "cos", (-H / 2, H / 2, 2 * math.pi / ln)))
        elif kind == "hump":
            pieces.append((pos, pos + prm["chord"], "arc", (prm["height"], prm["chord"])))
        elif kind == "parabolic-hump":  # y = 4 H xi (l - xi) / l^2
            H, ln = prm["height"], prm["length"]
            pieces.append((pos, pos + ln, "poly", (0.0, 4 * H / ln, -4 * H / ln**2, 0.0)))
        elif kind == "table":
            H, r, p = prm["height"], prm["ramp_length"], prm["plateau_length"]
            g = H / r
            pieces += [(pos, pos + r, "poly", (0.0, g, 0.0, 0.0)),
                       (pos + r, pos + r + p, "poly", (H, 0.0, 0.0, 0.0)),
                       (pos + r + p, pos + 2 * r + p, "poly", (H, -g, 0.0, 0.0))]
        elif kind == "profile":
            from scipy.interpolate import CubicSpline
            x = np.asarray(prm["x"], float)
            y = np.asarray(prm["y"], float)
            # detrended by the chord through the end points, shifted to start at 0 (the README)
            y = y - y[0] - (y[-1] - y[0]) / (x[-1] - x[0]) * (x - x[0])
            x = x - x[0]
            cs = CubicSpline(x, y, bc_type="not-a-knot")
            for i in range(len(x) - 1):
                c3, c2, c1, c0 = cs.c[:, i]
                pieces.append((pos + x[i], pos + x[i + 1], "poly", (c0, c1, c2, c3)))
        else:
            raise ValueError(f"unknown feature kind {kind!r}")
    return pieces


def road_height(piece, xi):
    """y, dy/dxi, d2y/dxi2 of a piece at local coordinates xi (numpy)."""
    _, _, kind, d = piece
    xi = np.asarray(xi, float)
    if kind == "cos":
        A, C, k = d
        return C + A * np.cos(k * xi), -A * k * np.sin(k * xi), -A * k * k * np.cos(k * xi)
    if kind == "poly":
        c0, c1, c2, c3 = d
        return (c0 + xi * (c1 + xi * (c2 + xi * c3)), c1 + xi * (2 * c2 + 3 * c3 * xi), 2 * c2 + 6 * c3 * xi)
    H, chord = d
    R = (chord * chord / 4 + H * H) / (2 * H)
    u = xi - chord / 2
    r = np.sqrt(R * R - u * u)
    return r - (R - H), -u / r, -R * R / r**3


def _exosystem(piece, xi0, v):
    """(E, e0, Cy) with e' = E e, y = Cy e, exact for "cos" and "poly"; xi0 local start, v speed."""
    _, _, kind, d = piece
    if kind == "cos":
        A, C, k = d
        w = k * v
        E = np.array([[0.0, -w, 0.0], [w, 0.0, 0.0], [0.0, 0.0, 0.0]])
        return E, np.array([A * math.cos(k * xi0), A * math.sin(k * xi0), C]), np.array([1.0, 0.0, 1.0])
    c0, c1, c2, c3 = d
    E = v * np.diag([1.0, 1.0, 1.0], 1)
    e0 = np.array([c0 + xi0 * (c1 + xi0 * (c2 + xi0 * c3)), c1 + xi0 * (2 * c2 + 3 * c3 * xi0),
                   2 * c2 + 6 * c3 * xi0, 6 * c3])
    return E, e0, np.array([1.0, 0.0, 0.0, 0.0])


class ExactRoute:
    """Exact (expm) or DOP853 (arc pieces) response of a bus crossing a route of road features.

    Parameters
    ----------
    model : {"halfcar", "paper"}
    bus : dict
        m [kg], I [kg m^2] (halfcar), b, c [m] (CG to front / rear axle), k_f, k_r [N/m],
        c_f, c_r [N s/m] (halfcar).
    features : list of (position [m], kind, params)
        kind "cosine" (amplitude, wavelength, periods), "bump" (height, length), "hump"
        (height, chord), "table" (height, ramp_length, plateau_length), "parabolic-hump" (height,
        length), "profile" (x, y arrays).
    v : float
        Speed [m/s].
    tail : float
        Flat road [m] after the rear wheel leaves the last feature.
    points : dict of name -> x [m behind the front axle]
        Body points to report ("front_axle" at 0 and "rear_axle" at L are always there).
    weighted : bool
        Carry the Wk and Wf filters of every point.

    Time t = 0 when the front wheel meets the first feature.  Quantity names: "pitch",
    "pitch_rate", "road_front", "road_rear", and "POINT_Q" for Q in displacement, velocity,
    acceleration, deflection (axles), weighted (Wk a_w), sickness (Wf a_wf).
    """

    def __init__(self, model, bus, features, v, tail, points=None, weighted=False):
        self.model, self.v, self.weighted = model, float(v), bool(weighted)
        p = {"I": 1.0, "c_f": 0.0, "c_r": 0.0, **bus}
        self.L = L = float(p["b"] + p["c"])
        self.points = {"front_axle": 0.0, "rear_axle": L, **(points or {})}
        self.road = _route_pieces(features)
        self._vehicle(model, p)
        x_start = self.road[0][0]
        self.x_start = x_start
        x_end = self.road[-1][1] + L + tail
        cuts = {x_start, x_end}
        for a, b, _, _ in self.road:
            cuts.update((a, b, a + L, b + L))
        cuts = sorted(c for c in cuts if x_start <= c <= x_end)
        merged = [cuts[0]]
        for c in cuts[1:]:
            if c - merged[-1] > 1e-9:
                merged.append(c)
        self.duration = (x_end - x_start) / self.v
        #: Until the rear wheel leaves the last feature [s] (what the r.m.s. values average over).
        self.exposure = (self.road[-1][1] + L - x_start) / self.v
        S = np.zeros(self.nS)
        self.pieces = []
        for x0, x1 in zip(merged, merged[1:]):
            mid = 0.5 * (x0 + x1)
            under = [next((pc for pc in self.road if pc[0] < mid - off < pc[1]), None) for off in (0.0, L)]
            piece = self._piece(x0, x1, under, S)
            S = self._state(piece, piece["t1"])[: self.nS]
            self.pieces.append(piece)

    # ------------------------------------------------------------------------------ the vehicle
    def _vehicle(self, model, p):
        """F, G and the output rows (over S and u = [yA, dyA, ddyA, yB, dyB, ddyB])."""
        L = self.L
        b, c = float(p["b"]), float(p["c"])
        if model == "halfcar":
            m, I, kf, kr, cf, cr = (float(p[k]) for k in ("m", "I", "k_f", "k_r", "c_f", "c_r"))
            nv = 4
            # forces as rows over [S (4); u (6)]: F_A = -kf (z + b th - yA) - cf (z' + b th' - dyA)
            FA = np.array([-kf, -kf * b, -cf, -cf * b, kf, cf, 0, 0, 0, 0])
            FB = np.array([-kr, kr * c, -cr, cr * c, 0, 0, 0, kr, cr, 0])
            rows = np.zeros((nv, nv + 6))
            rows[0, 2] = rows[1, 3] = 1.0
            rows[2] = (FA + FB) / m
            rows[3] = (b * FA - c * FB) / I

            def point(xs):  # displacement, velocity, acceleration rows of a point xs behind A
                arm = b - xs
                d = np.zeros(nv + 6)
                d[0], d[1] = 1.0, arm
                vel = np.zeros(nv + 6)
                vel[2], vel[3] = 1.0, arm
                return d, vel, rows[2] + arm * rows[3]

            pitch, pitch_rate = np.eye(nv + 6)[1], np.eye(nv + 6)[3]
        elif model == "paper":
            m, kf, kr = float(p["m"]), float(p["k_f"]), float(p["k_r"])
            rho = kf * b / (kr * c)
            M = m * (c + b * rho) / L
            K = kf * L / c
            nv = 2
            rows = np.zeros((nv, nv + 6))
            rows[0, 1] = 1.0
            rows[1, 0], rows[1, 2] = -K / M, K / M
            uA, duA, dduA = np.eye(nv + 6)[0], np.eye(nv + 6)[1], rows[1]
            e = np.eye(nv + 6)
            uB = rho * (uA - e[2]) + e[5]
            duB = rho * (duA - e[3]) + e[6]
            dduB = rho * (dduA - e[4]) + e[7]

            def point(xs):
                w = xs / L
                return (1 - w) * uA + w * uB, (1 - w) * duA + w * duB, (1 - w) * dduA + w * dduB

            pitch, pitch_rate = (uA - uB) / L, (duA - duB) / L
        else:
            raise ValueError(f"unknown model {model!r}")
        e = np.eye(nv + 6)
        out = {"pitch": pitch, "pitch_rate": pitch_rate, "road_front": e[nv], "road_rear": e[nv + 3]}
        for name, xs in self.points.items():
            out[f"{name}_displacement"], out[f"{name}_velocity"], out[f"{name}_acceleration"] = point(xs)
        out["front_axle_deflection"] = out["front_axle_displacement"] - e[nv]
        out["rear_axle_deflection"] = out["rear_axle_displacement"] - e[nv + 3]
        # the augmented S = [vehicle; Wk, Wf of each point]
        nS = nv
        F = np.zeros((0, 0))
        F_rows = [rows]
        outputs = {k: np.concatenate([r[:nv], np.zeros(0), r[nv:]]) for k, r in out.items()}  # over [S; u]
        if self.weighted:
            filt = {w: _iso_state_space(w) for w in ("Wk", "Wf")}
            blocks, extra = [], {}
            n_f = sum(filt[w][0].shape[0] for w in filt) * len(self.points)
            nS = nv + n_f
            new_rows = np.zeros((n_f, nS + 6))
            k = 0
            for name in self.points:
                acc = out[f"{name}_acceleration"]
                acc_full = np.concatenate([acc[:nv], np.zeros(n_f), acc[nv:]])
                for w, label in (("Wk", "weighted"), ("Wf", "sickness")):
                    Aw, Bw, Cw, Dw = filt[w]
                    nw = Aw.shape[0]
                    sl = slice(nv + k, nv + k + nw)
                    new_rows[k: k + nw, sl] = Aw
                    new_rows[k: k + nw] += Bw @ acc_full[None, :]
                    o = Dw[0, 0] * acc_full
                    o[sl] += Cw[0]
                    extra[f"{name}_{label}"] = o
                    k += nw
            pad = lambda r: np.concatenate([r[:nv], np.zeros(n_f), r[nv:]])  # noqa: E731
            outputs = {k2: pad(r) for k2, r in out.items()} | extra
            rows = np.vstack([np.hstack([rows[:, :nv], np.zeros((nv, n_f)), rows[:, nv:]]), new_rows])
        self.nv, self.nS = nv, nS
        self.F, self.G = rows[:, :nS], rows[:, nS:]
        self.out = outputs  # name -> row over [S (nS); u (6)]

    # ------------------------------------------------------------------------------ the pieces
    def _piece(self, x0, x1, under, S0):
        v, L = self.v, self.L
        t0, t1 = (x0 - self.x_start) / v, (x1 - self.x_start) / v
        piece = {"t0": t0, "t1": t1, "x0": x0, "x1": x1, "under": under, "S0": S0}
        if any(pc is not None and pc[2] == "arc" for pc in under):
            piece["kind"] = "dop853"

            def u_of(t):
                t = np.atleast_1d(np.asarray(t, float))
                u = np.zeros((6, t.size))
                for w, (pc, off) in enumerate(zip(under, (0.0, L))):
                    if pc is not None:
                        y, dy, ddy = road_height(pc, self.x_start + v * t - off - pc[0])
                        u[3 * w], u[3 * w + 1], u[3 * w + 2] = y, v * dy, v * v * ddy
                return u

            from scipy.integrate import solve_ivp
            F, G = self.F, self.G
            sol = solve_ivp(lambda t, S: F @ S + G @ u_of(t)[:, 0], (t0, t1), S0, method="DOP853",
                            rtol=1e-12, atol=1e-15, dense_output=True)
            assert sol.success, sol.message
            piece["sol"], piece["u_of"] = sol, u_of
            return piece
        piece["kind"] = "expm"
        blocks, e0s, U = [], [], []
        n_e = 0
        for w, (pc, off) in enumerate(zip(under, (0.0, L))):
            if pc is None:
                continue
            E, e0, Cy = _exosystem(pc, x0 - off - pc[0], v)
            blocks.append((w, E, Cy, n_e))
            e0s.append(e0)
            n_e += len(e0)
        Umap = np.zeros((6, n_e))  # u = Umap e
        Eall = np.zeros((n_e, n_e))
        for w, E, Cy, i in blocks:
            n = len(Cy)
            Eall[i: i + n, i: i + n] = E
            Umap[3 * w, i: i + n] = Cy
            Umap[3 * w + 1, i: i + n] = Cy @ E
            Umap[3 * w + 2, i: i + n] = Cy @ E @ E
        nS = self.nS
        M = np.zeros((nS + n_e, nS + n_e))
        M[:nS, :nS] = self.F
        M[:nS, nS:] = self.G @ Umap
        M[nS:, nS:] = Eall
        piece["M"] = M
        piece["z0"] = np.concatenate([S0, *e0s]) if e0s else S0.copy()
        piece["rows"] = {k: np.concatenate([r[:nS], r[nS:] @ Umap]) for k, r in self.out.items()}
        return piece

    def _state(self, piece, t):
        """[S; e] (expm piece) or S (DOP853 piece) at one time t of the piece."""
        if piece["kind"] == "expm":
            return expm(piece["M"] * (t - piece["t0"])) @ piece["z0"]
        return piece["sol"].sol(t)

    def _states(self, piece, t):
        """States at many times of a piece (rows); two-level propagation when t is uniform."""
        t = np.asarray(t, float)
        if piece["kind"] == "dop853":
            return piece["sol"].sol(t).T
        M, z0 = piece["M"], piece["z0"]
        if t.size > 2:
            dt = (t[-1] - t[0]) / (t.size - 1)
            if np.allclose(np.diff(t), dt, rtol=1e-9, atol=1e-14):
                base = expm(M * (t[0] - piece["t0"])) @ z0
                return propagate(M, base, t - t[0], "two-level")
        return np.array([expm(M * (ti - piece["t0"])) @ z0 for ti in t])

    def _values(self, piece, t, name, Z):
        """Quantity `name` from states Z (rows) at times t of a piece."""
        if piece["kind"] == "expm":
            return Z @ piece["rows"][name]
        row = self.out[name]
        return Z @ row[: self.nS] + row[self.nS:] @ piece["u_of"](t)

    # ------------------------------------------------------------------------------ public API
    def piece_index(self, t, side=0):
        """The piece holding time t: side -1 the one ending at t, +1 the one starting at t."""
        t0 = np.array([p["t0"] for p in self.pieces])
        t1 = np.array([p["t1"] for p in self.pieces])
        eps = 1e-12 * max(1.0, self.duration)
        if side > 0:
            cand = np.flatnonzero((t0 <= t + eps) & (t < t1 - eps))
        elif side < 0:
            cand = np.flatnonzero((t0 < t - eps) & (t <= t1 + eps))
        else:
            cand = np.flatnonzero((t0 <= t + eps) & (t <= t1 + eps) & (t1 >= t - eps))
        if cand.size == 0:
            cand = [int(np.argmin(np.minimum(abs(t0 - t), abs(t1 - t))))]
        return int(cand[0] if side >= 0 else cand[-1])

    def sample(self, t, names, side=None):
        """{name: values at times t}; `side` per sample (-1, 0, +1) picks one-sided limits at cuts."""
        t = np.asarray(t, float)
        side = np.zeros(t.size, int) if side is None else np.asarray(side)
        idx = np.array([self.piece_index(ti, si) for ti, si in zip(t, side)])
        out = {n: np.empty(t.size) for n in names}
        for k in np.unique(idx):
            sel = np.flatnonzero(idx == k)
            pc = self.pieces[k]
            # uniform runs of samples (busopt's grid is uniform within each of its phases)
            breaks = np.flatnonzero(np.abs(np.diff(np.diff(t[sel]))) > 1e-9 * max(1e-3, np.ptp(t[sel]))) + 1
            for run in np.split(sel, np.unique(np.r_[breaks, breaks + 1]) if breaks.size else []):
                if run.size == 0:
                    continue
                Z = self._states(pc, t[run])
                for n in names:
                    out[n][run] = self._values(pc, t[run], n, Z)
        return out

    def value(self, name, t, piece):
        return float(self._values(self.pieces[piece], np.array([t]), name, self._state(self.pieces[piece], t)[None, :])[0])

    def peak(self, name, t_lo=0.0, t_hi=None, dt=2e-3):
        """Continuous max |q| over [t_lo, t_hi] (default: whole crossing), refined by Brent."""
        from scipy.optimize import minimize_scalar
        t_hi = self.duration if t_hi is None else t_hi
        best = (0.0, 0.0)
        for k, pc in enumerate(self.pieces):
            a, b = max(t_lo, pc["t0"]), min(t_hi, pc["t1"])
            if b < a:
                continue
            n = max(5, int(math.ceil((b - a) / dt)) + 1)
            t = np.linspace(a, b, n)
            q = np.abs(self._values(pc, t, name, self._states(pc, t)))
            for j in np.flatnonzero(q >= q.max() * (1 - 1e-3)):
                if q[j] < best[0] * (1 - 1e-3):
                    continue
                lo, hi = t[max(j - 1, 0)], t[min(j + 1, n - 1)]
                res = minimize_scalar(lambda s: -abs(self.value(name, s, k)), bounds=(lo, hi), method="bounded",
                                      options={"xatol": 1e-10})
                cand = max((q[j], t[j]), (-res.fun, res.x))
                if cand[0] > best[0]:
                    best = (float(cand[0]), float(cand[1]))
        return best[0]

    def integrals(self, point, h=0.02, order=12, until=None):
        """int a^2, int a_w^2, int a_w^4, int a_wf^2 of a point (Gauss-Legendre) from the start of
        the crossing until ``until`` [s] (default its end)."""
        xg, wg = np.polynomial.legendre.leggauss(order)
        names = [f"{point}_acceleration", f"{point}_weighted", f"{point}_sickness"]
        tot = dict(a2=0.0, aw2=0.0, aw4=0.0, awf2=0.0)
        until = self.duration if until is None else until
        for pc in self.pieces:
            t1 = min(pc["t1"], until)
            if t1 <= pc["t0"]:
                continue
            n = max(1, int(math.ceil((t1 - pc["t0"]) / h)))
            edges = np.linspace(pc["t0"], t1, n + 1)
            half = 0.5 * (edges[1] - edges[0])
            t = (edges[:-1, None] + half * (xg[None, :] + 1)).ravel()
            wts = np.tile(half * wg, n)
            if pc["kind"] == "expm":
                starts = self._states(pc, edges[:-1])
                Phi = expm(pc["M"][None] * (half * (xg + 1))[:, None, None])
                Z = np.einsum("kij,sj->ski", Phi, starts).reshape(-1, len(pc["z0"]))
            else:
                Z = self._states(pc, t)
            a, aw, awf = (self._values(pc, t, nm, Z) for nm in names)
            tot["a2"] += wts @ a**2
            tot["aw2"] += wts @ aw**2
            tot["aw4"] += wts @ aw**4
            tot["awf2"] += wts @ awf**2
        return tot
