"""Shared test helpers."""

import json
import os
import subprocess
import sys
from pathlib import Path

# One OpenBLAS thread, set before numpy loads (here, and in every subprocess a test starts): the
# oracles' many small scipy expm / solve calls (tests/exact.py) spent their time waking and
# syncing BLAS threads. Measured on the idle machine: tests/test_shock_criteria.py on two pytest
# workers 400 s with the default threads, 10.6 s with one (its two exact-oracle tests alone 61 s /
# 4.4 s); busopt's own paths do not change (a hump speed limit 0.100 s either way).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]


def run_benchmark_quick(script: str) -> dict:
    """Run ``benchmarks/SCRIPT --quick --json`` in a fresh process and return its JSON.

    A fresh process, so that reported CasADi build times are real builds and nothing this test
    session cached leaks in. The environment (BLAS threading included) is passed on as is.
    """
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--quick", "--json"], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)


def nlp_jacobian_errors(settings, cfg, design=None):
    """Largest relative error of every NLP constraint Jacobian column against central differences.

    Returns ``(errors, by_kind, n)``: per column (scaled variable) the worst error over every row
    relative to that column's largest derivative; per kind of row (``objective``, a series' kind
    ``comfort``/``travel``/``tyre-load``/``lift-off``, ``sag``, ``frequency``, ``rf-frequency``,
    ``rf-damping``) the worst error over the columns relative to that kind's own largest derivative
    in the column (at least 1e-6 of the column's); ``n`` the number of variables.

    The NLP's crossings run at the config's tolerances here (``nlp_reltol`` 1e-10): the derivative
    code is the same at any tolerance, and central differences of a crossing at the default 1e-8
    are too noisy to check it to 1e-5.
    """
    import dataclasses

    import numpy as np

    from busopt.optimize import Run

    settings = dataclasses.replace(settings, nlp_reltol=1e-10)
    run = Run(cfg, settings, lambda m: None)
    p, solver = run.p, run.solver
    design = p.full_design([np.mean(p.box[n]) for n in p.design_names]) if design is None else design
    sims = p.simulate_designs(design[None, :])
    top = run.objective_top(sims)
    # The samples of every series within half of its own peak (the exchange would take fewer), so
    # that every kind of row is differentiated; rows far below their peak are left out because
    # central differences of them are dominated by the integrator's error.
    selection = {}
    for k in range(len(p.series)):
        f = np.abs(p.series_values(sims, k, False)[0][0])
        selection[k] = set(np.flatnonzero(f >= 0.5 * f.max()).tolist())
    nlp, _, _, rows, _ = solver.build(selection)
    x = np.r_[[design[["k_front", "k_rear", "c_front", "c_rear"].index(n)] for n in p.design_names], top] / solver.scales
    jac = np.asarray(nlp.get_function("nlp_jac_g")(x, [])[1])
    g = nlp.get_function("nlp_g")
    row_kind = np.concatenate([[key[0] if kind == "series" else kind] * n for kind, key, _, n in rows])
    errors, by_kind = [], {kind: 0.0 for kind in row_kind}
    for i in range(x.size):
        # Steps (scaled variables) where truncation ~h^2 and integrator noise ~1/h balance, measured
        # at reltol 1e-10: 1e-3 (errors 5e-7..8e-6; 5e-5..5e-4 at 1e-2, up to 6e-4 at 1e-5).
        h = 1e-3 * max(1.0, abs(x[i]))
        e = np.zeros_like(x)
        e[i] = h
        fd = (np.asarray(g(x + e, [])).ravel() - np.asarray(g(x - e, [])).ravel()) / (2 * h)
        scale = max(np.max(np.abs(fd)), 1e-12)
        errors.append(float(np.max(np.abs(jac[:, i] - fd)) / scale))
        for kind in by_kind:
            mine = row_kind == kind
            own = max(np.max(np.abs(fd[mine])), 1e-6 * scale)
            by_kind[kind] = max(by_kind[kind], float(np.max(np.abs(jac[mine, i] - fd[mine])) / own))
    return errors, by_kind, x.size
