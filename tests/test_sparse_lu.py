"""The IDA driver's sparse LU of the Newton matrix (solver/ida.py `elimination`, templates/ida_driver.c
bg_ls_setup): its fixed pattern holds every fill-in, and a run on it equals the dense LU's run."""
from pathlib import Path

import casadi as ca
import numpy as np

from blindgrasp.runner import prepare
from blindgrasp.scenario import Scenario
from blindgrasp.solver.ida import elimination

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def factor_on_pattern(A, defines, arrays):
    """What bg_ls_setup and bg_ls_solve compute, in numpy, touching only the pattern's entries:
    a fill-in the pattern misses is never updated, and the solve is then wrong."""
    piv, lptr, lrow = arrays["bg_lu_piv"], arrays["bg_lu_lptr"], arrays["bg_lu_lrow"]
    uptr, ucol, trail = arrays["bg_lu_uptr"], arrays["bg_lu_ucol"], arrays["bg_lu_alg"][: defines["BG_LU_NA"]]
    nd, A = defines["BG_LU_ND"], A.copy()
    for s in range(nd):
        k, rows, cols = piv[s], lrow[lptr[s]:lptr[s + 1]], ucol[uptr[s]:uptr[s + 1]]
        A[rows, k] /= A[k, k]
        for j in cols:
            A[rows, j] -= A[rows, k] * A[k, j]
    S = A[np.ix_(trail, trail)]

    def solve(b):
        x = b.copy()
        for s in range(nd):
            rows = lrow[lptr[s]:lptr[s + 1]]
            x[rows] -= A[rows, piv[s]] * x[piv[s]]
        x[trail] = np.linalg.inv(S) @ x[trail]            # bg_ls_solve: the Schur complement by its inverse
        for s in reversed(range(nd)):
            k, cols = piv[s], ucol[uptr[s]:uptr[s + 1]]
            x[k] = (x[k] - A[k, cols] @ x[cols]) / A[k, k]
        return x
    return solve


def test_pattern_holds_every_fill_in():
    """A chain of springs and dampers with one constraint (x = [q; v], z = [a; lambda]; the rows of a
    mechanical DAE: q' = v, v' = a, M a = f(q, v) + G' lambda, G q = 0), every entry random on the
    Jacobian's pattern: the LU on `elimination`'s pattern solves the Newton matrix as numpy does,
    to the round-off of its condition."""
    n = 5
    q, v, a, lam, p = (ca.SX.sym(s, k) for s, k in (("q", n), ("v", n), ("a", n), ("lam", 1), ("p", 0)))
    rng = np.random.default_rng(3)
    K = rng.uniform(1, 3, (n, n)) * (rng.uniform(size=(n, n)) < 0.5)
    f = ca.mtimes(ca.DM(K), ca.sin(q)) + 0.1 * v * v[0]
    G = ca.DM(rng.uniform(1, 2, (1, n)))
    x, z = ca.vertcat(q, v), ca.vertcat(a, lam)
    ode, alg = ca.vertcat(v, a), ca.vertcat(0.5 * a - f - ca.mtimes(G.T, lam), ca.mtimes(G, q))
    quad = ca.sumsqr(v)                        # a quadrature: a dense row, an empty column
    J = ca.jacobian(ca.vertcat(ode, alg, quad), ca.vertcat(x, z))
    sp = J.sparsity()
    nx, nz = x.numel(), z.numel()
    m = nx + nz + 1
    keep, red = list(range(m)), list(range(m))
    defines, arrays, code = elimination(sp.colind(), sp.row(), keep, red, nx, nz)
    assert defines["BG_LU_ND"] == nx + 1 and defines["BG_LU_NA"] == nz
    assert "bg_lu_lower" in code and "bg_lu_upper" in code
    y = rng.uniform(-1, 1, nx + nz)
    Jv = np.array(ca.Function("J", [x, z, p], [J])(y[:nx], y[nx:], []).full())
    cj = 40.0
    A = np.zeros((m, m))
    algebraic = [nx <= i < nx + nz for i in range(m)]
    A[:, : nx + nz] = np.where(np.array(algebraic)[:, None], Jv, -Jv)
    A[~np.array(algebraic), ~np.array(algebraic)] += cj
    b = rng.standard_normal(m)
    x_lu, x_np = factor_on_pattern(A, defines, arrays)(b), np.linalg.solve(A, b)
    assert np.max(np.abs(x_lu - x_np)) <= 1e3 * np.linalg.cond(A) * 2.2e-16 * np.max(np.abs(x_np))


def test_run_on_the_sparse_lu_equals_the_dense_lu():
    """paper_3d over 0.5 s: the Newton matrix (41 x 41) factorised on its pattern every time (no
    fallback), and the run's states at the end equal those of the same driver on SUNDIALS' dense
    LU to the run's tolerance: each run's global error is below its steps' local errors summed,
    steps x (reltol |y| + abstol) (bench/check.py `tolerance`)."""
    prepared = prepare(Scenario.load(SCENARIOS / "paper_3d.yaml", ["simulation.stop_time=0.5"]))
    driver = prepared.simulator.driver()
    assert driver is not None
    driver.dense_lu(True)
    before = driver.lu_counts()
    dense = prepared.simulate()
    after_dense = driver.lu_counts()
    driver.dense_lu(False)
    sparse = prepared.simulate()
    after_sparse = driver.lu_counts()
    assert after_sparse["installed"]
    assert after_dense["sparse"] == before["sparse"] and after_dense["dense"] > before["dense"]
    assert after_sparse["dense"] == after_dense["dense"] and after_sparse["sparse"] > after_dense["sparse"]
    o = prepared.problem.solver
    steps = max(dense.stats["solver"]["steps"], sparse.stats["solver"]["steps"])
    flat = prepared.flat
    for name in [n for n in flat.x_names if "." in n and not n.startswith("tip")]:
        a, b = dense.columns[name], sparse.columns[name]
        bound = 2 * steps * (o.reltol * float(np.max(np.abs(a))) + o.abstol)
        assert abs(a[-1] - b[-1]) <= bound, (name, a[-1], b[-1], bound)
    assert dense.status == sparse.status == "ok"
