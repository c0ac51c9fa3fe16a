"""Settings of the paper study: the full run and the ``--fast`` run differ only in grid sizes."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from busopt.simulate import SolverOptions

__all__ = ["StudySettings"]


def _design_axis(n: int) -> tuple:
    """``n`` stiffnesses from 50 to 300 kN/m, log-spaced, plus Table 6's 100 and 150 kN/m (so that
    the paper's three groups are points of the brute-force grid)."""
    axis = set(np.round(np.geomspace(50_000.0, 300_000.0, n), 1).tolist()) | {100_000.0, 150_000.0}
    return tuple(sorted(float(k) for k in axis))


@dataclass(frozen=True)
class StudySettings:
    """Every choice the study makes that the paper does not, in one place (SI units).

    Attributes
    ----------
    fast : bool
        Coarse grids (seconds) instead of the full ones (minutes).
    h : float
        Road amplitude [m]: 0.03 m, implied by the tables (front net displacement ≈ 2h, rear ≈ 4h).
    nominal_s, nominal_k : float
        busopt's default road wavelength [m] and the paper's spring [N/m]: with these Eq. 11
        resonates at 8 m/s, the paper's claim taken at face value.
    periods : tuple of int
        Whole numbers of waves P = 2n tried for the paper's section ``0 <= x <= 2ns``; the first
        is busopt's default (P = 2, the shortest section with both wheels on the waves at once).
    zeta : float
        Damping ratio per axle of the damped halfcar, ``c = 2 zeta sqrt(k m_axle)``.
    tail : float
        Flat road after the section [m] included in "whole crossing" peaks.
    tolerance : float
        Relative tolerance of "reproduced" / "reachable" (a printed cell is reachable if some
        parameters give a value within this fraction of it).
    s_max, k_min, k_max : float
        Box of the fit: ``L/P (1 + s_margin) <= s <= s_max`` [m], ``k_min <= k <= k_max`` [N/m].
    cf_grid, cf_samples, ode_grid, ode_samples : int
        Grid points per axis of the (s, k) scan and samples per road condition, closed forms and ODE.
    ode_periods : tuple of int
        Numbers of waves tried for the ODE fit.
    seeds, local_grid, max_outer, max_iter : int
        IPOPT starts per fit (best distinct coarse-grid points, each refined on a local grid of
        ``local_grid``² points), argmax updates, IPOPT iterations per solve.
    ode_seeds, ode_local_grid : int
        The same for the ODE (each point a CVODES crossing per speed, so fewer).
    betas : tuple of float
        Sharpness of the smooth maximum in the continuation stage of each fit (relative units).
    fit_tolerances : tuple of float
        CVODES (reltol, abstol) inside the fit (the verification uses busopt's defaults).
    sweep : tuple of float
        Speeds of the peak-versus-speed curves [m/s].
    sample_spacing : float
        Output sample spacing [m] of the simulated crossings (peaks are refined between samples).
    nlp_sets, nlp_models, nlp_scan_points, nlp_starts, nlp_max_iter
        What busopt's NLP layer is run on (parameter sets, study models) and its scan, starts and
        IPOPT iteration cap.
    design_k : tuple of float
        Stiffness axis of the brute-force (k_front, k_rear) grid [N/m].
    speed_perturbation : float
        Speed change [m/s] around the Table 6 speed at which Conclusion 3 is judged again.
    plausible_rms_factor : float
        A road variant is plausible when the printed tables' RMS on it is at most this times the fit's.
    similar_factor : float
        "Similar regardless of the speed": the largest of the four speeds' peaks at most this times
        the smallest.
    zeta_range : tuple of float
        Damping ratios tried besides ``zeta``.
    pitch_inertia_factors : tuple of float
        Factors on the preset's pitch inertia tried (the paper gives none).
    map_periods : tuple of int
        Section lengths (whole waves) of the verdict map's rows.
    map_s_span : float
        The verdict map's wavelengths run from the fitted s divided by this factor to s times it
        (geometric, the fitted s in the middle).
    map_s_points : int
        Wavelengths per row of the verdict map (odd, so that the fitted s is one of them).
    """

    fast: bool = False
    h: float = 0.03
    nominal_s: float = 10.6
    nominal_k: float = 150_000.0
    periods: tuple = (2, 4)
    zeta: float = 0.25
    tail: float = 20.0
    tolerance: float = 0.05
    s_margin: float = 0.02
    s_max: float = 40.0
    k_min: float = 20_000.0
    k_max: float = 2_000_000.0
    cf_grid: int = 40
    cf_samples: int = 161
    ode_grid: int = 24
    ode_samples: int = 61
    ode_periods: tuple = (2, 4)
    seeds: int = 3
    local_grid: int = 13
    ode_seeds: int = 2
    ode_local_grid: int = 5
    max_outer: int = 4
    max_iter: int = 100
    betas: tuple = (100.0, 1000.0, 10000.0)
    fit_tolerances: tuple = (1e-9, 1e-11)
    sweep: tuple = field(default_factory=lambda: tuple(np.round(np.arange(2.0, 20.0001, 0.25), 6)))
    sample_spacing: float = 0.05
    nlp_sets: tuple = ("nominal", "fit")
    nlp_models: tuple = ("paper", "halfcar_damped")
    nlp_scan_points: int = 9
    nlp_starts: int = 3
    nlp_max_iter: int = 100
    design_k: tuple = field(default_factory=lambda: _design_axis(13))
    speed_perturbation: float = 0.25
    plausible_rms_factor: float = 2.0
    similar_factor: float = 1.5
    zeta_range: tuple = (0.15, 0.4)
    pitch_inertia_factors: tuple = (0.7, 1.3)
    map_periods: tuple = (2, 3, 4, 5)
    map_s_span: float = 1.4
    map_s_points: int = 9

    @classmethod
    def for_run(cls, fast: bool) -> "StudySettings":
        if not fast:
            return cls()
        return cls(
            fast=True, cf_grid=12, cf_samples=61, ode_grid=6, ode_samples=31, ode_periods=(2,), seeds=1, local_grid=5, ode_seeds=1, ode_local_grid=3,
            betas=(300.0,),
            max_outer=0, max_iter=30, fit_tolerances=(1e-7, 1e-9), sweep=tuple(float(v) for v in np.arange(2.0, 20.0001, 2.0)),
            design_k=_design_axis(2),
            periods=(2,), sample_spacing=0.25, nlp_sets=("nominal",), nlp_models=("halfcar_damped",),
            nlp_scan_points=3, nlp_starts=1, nlp_max_iter=30, map_s_points=3,
        )

    @property
    def options(self) -> SolverOptions:
        """Solver options of every simulated crossing of the study (busopt's tolerances)."""
        return SolverOptions(sample_spacing=self.sample_spacing)

    def to_dict(self) -> dict:
        out = asdict(self)
        out["units"] = {
            "h": "m", "nominal_s": "m", "nominal_k": "N/m", "zeta": "1", "tail": "m", "tolerance": "1",
            "s_max": "m", "k_min": "N/m", "k_max": "N/m", "sweep": "m/s", "design_k": "N/m", "sample_spacing": "m",
            "speed_perturbation": "m/s", "zeta_range": "1", "pitch_inertia_factors": "1",
            "map_s_span": "1",
        }
        return out
