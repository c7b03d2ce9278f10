"""The fast co-simulation path (issue 7, item 5): the plant step in generated C, the FMU calls
direct, the directional derivatives compressed. Same numbers as the paths they replace.

- The C step (cosim/limex_c.py) at fixed order is the CasADi graph's method (cosim/limex.py), the
  linear systems solved differently (reduced LU against a dense inverse; condition ~1e6): equal to 1e-8 relative
  on a 4 ms step with an affine input, one and two basic steps, order 6.
- The C step's order control (at fixed order it is the graph above) meets its tolerance: a looser
  one takes fewer columns, each within its scale, a basic step whose last column misses it halved.
- Closed loop, 4 ms, Jacobian coupling, full 6 s: the fast path (C step with order control, the
  Jacobian kept for two steps) follows the IDAS plant slave's trajectory within the order
  control's tolerance, atol + rtol max |x| (measured 8.2e-8 rad in theta, 1.6e-7 in the joint
  angles; fixed order 6: 6.4e-6 and 1.3e-5; the coupling error of either path against the
  monolithic run is 9e-5 rad in theta) and stays within the acceptance bound of 1e-4 rad of the
  monolithic run.
- The compressed directional derivatives are the column-by-column ones, to roundoff.
Speed is measured by `python -m blindgrasp.bench.cosim`, not here.
"""
from contextlib import contextmanager

import casadi as ca
import numpy as np
import pytest

from blindgrasp.cosim import FmuSlave, GaussSeidel, PlantSlave, SlaveError, controller_connections
from blindgrasp.cosim.coupling import JacobianCoupling, _ViaFmpy
from blindgrasp.cosim.fmi_direct import Jacobian, allowed
from blindgrasp.cosim.limex import LimexStep
from blindgrasp.cosim.limex_c import rows
from blindgrasp.fmu.controller import export_controller
from blindgrasp.scenario import Scenario
from blindgrasp.solver import cache
from blindgrasp.solver.prepared import prepare

H = 4e-3


@pytest.fixture(scope="module")
def problem(scenario_dir):
    return Scenario.load(scenario_dir / "paper_2d.yaml", [f"simulation.output_interval={H}"]).problem()


@pytest.fixture(scope="module")
def fmu(problem, tmp_path_factory):
    return export_controller(problem, tmp_path_factory.mktemp("fast") / "controller.fmu", 2)


@pytest.fixture(scope="module")
def fast_plant(problem):
    """The fast plant slave (LIMEX in C), built once: its ODE form takes ~2 s of symbolic work."""
    return PlantSlave(problem, method="limex", observe=["tip1.f", "tip2.f"])


@pytest.fixture(scope="module")
def loops(problem, fmu, fast_plant):
    """Gauss-Seidel, Jacobian coupling, 4 ms, 6 s: the IDAS plant slave and the fast (C) one."""
    connections = controller_connections(problem.build())
    out = {}
    for key, plant in (("idas", PlantSlave(problem, method="idas", observe=["tip1.f", "tip2.f"])),
                       ("fast", fast_plant)):
        ctrl = FmuSlave(fmu, "controller")
        coupling = JacobianCoupling(plant, ctrl, connections)
        out[key] = GaussSeidel([plant, ctrl], connections, H).run(problem.stop_time)
        coupling.detach()
        out[f"{key}_plant"] = plant
    return out


@pytest.fixture(scope="module")
def transient(problem, fmu, fast_plant):
    """(x, P): the coupled loop's state at 0.1 s, inside the grasp transient, and the plant's
    parameters with the controller's torques there (zero-order hold)."""
    plant = fast_plant
    connections = controller_connections(problem.build())
    ctrl = FmuSlave(fmu, "controller")
    JacobianCoupling(plant, ctrl, connections)
    r = GaussSeidel([plant, ctrl], connections, H).run(0.1)
    plant.coupling.detach()
    assert r.ok, r.message
    x = np.array([r[n][-1] for n in plant.flat.x_names])
    P = plant._full_p()
    P[plant.input_positions] = [r[n][-1] for n in ("finger1.u[1]", "finger1.u[2]", "finger1.u[3]",
                                                    "finger2.u[1]", "finger2.u[2]")]
    return x, P


@contextmanager
def fixed_order(c):
    """The C step without its order control (as the CasADi graph, which is fixed-order)."""
    kept = c.tolerance
    c.control(None)
    try:
        yield c
    finally:
        c.control(kept)


def test_c_step_is_the_casadi_step(fast_plant, transient):
    plant = fast_plant
    x, P = transient[0], transient[1].copy()
    nu, nx = len(plant.inputs), len(x)
    rng = np.random.default_rng(3)
    D = rng.normal(0, 1e-3, (nu, nx))                  # an affine input du/dx, the curvature term r
    P[len(plant.p): len(plant.p) + nu * nx] = D.ravel(order="F")
    P[len(plant.p) + nu * nx: len(plant.p) + nu * nx + nx] = x
    P[-nu:] = rng.normal(0, 1e-4, nu)
    xdot, z = plant._ode_form()
    with fixed_order(plant._compiled_limex()) as c:
        _compare_with_the_graph(plant, c, x, P, xdot, z)


def _compare_with_the_graph(plant, c, x, P, xdot, z):
    flat = plant.flat
    mx = LimexStep(flat.x, plant._P, xdot, z, flat.z, plant._tau, plant._mon, order=6, jit=False)
    for n_basic in (1, 2):
        xr, zr, mr = (np.array(a).ravel() for a in mx.function(n_basic)(x, P, H))
        xc, zc, mc = (a.copy() for a in c(x, P, H, n_basic))
        assert np.max(np.abs(xr - x)) > 1e-3                      # the step moves the state
        for got, ref in ((xc, xr), (zc, zr), (mc, mr)):
            # LU of the reduced system against CasADi's dense inverse: condition ~1e6 (the distal link)
            np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-9 * max(1.0, np.abs(ref).max()))
    # the kept Jacobian (W-method): the Jacobian of a state eps away, a step that differs from the
    # fresh one in proportion to the Jacobian's change (first order in eps, below eps relative)
    diffs = []
    for eps in (1e-4, 1e-5):
        c(x, P, H, 1)
        xs, _, _ = (a.copy() for a in c(x * (1 + eps), P, H, 1, fresh=False))
        xf, _, _ = (a.copy() for a in c(x * (1 + eps), P, H, 1, fresh=True))
        diffs.append(np.max(np.abs(xs - xf)))
        assert 0 < diffs[-1] < eps * max(1.0, np.abs(xf).max())
    assert 10 / 2 < diffs[0] / diffs[1] < 10 * 2           # measured 12.0 (5.6e-5, 4.7e-6)


def test_order_control_meets_its_tolerance(fast_plant, transient):
    """Order control (templates/limex_step.c): one 4 ms step from the grasp transient, against 64
    basic steps of order 6 (within 2e-11 of 128 basic steps: roundoff, 1e-3 of the
    tightest tolerance's scale here). Each tolerance's error is within its
    scale: the subdiagonal estimate bounds the error of T_k,k-1 and the step takes T_kk, one order
    higher, so the scaled error is <= 1 but for the estimate's own uncertainty (bound 3; measured
    0.40, 0.10, 0.41), and a tighter tolerance takes more columns. At these tolerances even the
    6th column of the whole 4 ms misses rtol 1e-5 and 1e-7: the step is halved (measured 1 and 2
    rejections), never accepted unconverged. The fixed-order step is 1.6e-5 off: the bound
    discriminates."""
    x, P = transient
    c = fast_plant._compiled_limex()
    with fixed_order(c):
        ref = c(x, P, H, 64)[0].copy()
        fixed = c(x, P, H, 1)[0].copy()
    kept, stats = c.tolerance, []
    try:
        for rtol in (1e-3, 1e-5, 1e-7):
            atol = rtol / 100
            c.control((rtol, atol))
            c.stats[:] = 0
            xc = c(x, P, H, 1)[0].copy()
            assert np.max(np.abs(xc - ref) / (atol + rtol * np.abs(ref))) <= 3, rtol
            assert np.max(np.abs(fixed - ref) / (atol + rtol * np.abs(ref))) > 3 or rtol == 1e-3
            assert c.stats[5] == 0                          # nothing accepted unconverged
            stats.append(c.stats.copy())
    finally:
        c.control(kept)
    columns, rhs, rejected = ([s[k] for s in stats] for k in (1, 2, 4))
    assert columns[0] < columns[1] < columns[2] and rhs[0] < rhs[1] < rhs[2], stats
    assert columns[0] < 6 and rejected[0] == 0 and rejected[1] >= 1 and rejected[2] >= 1, stats


def test_ode_rows(fast_plant):
    """paper_2d: 8 kinematic rows (q' = qd, object x' = v, theta' = w), 6 held (the tips' discrete
    states separated, off_face, edge_energy), 8 dynamic."""
    plant = fast_plant
    flat = plant.flat
    xdot, _ = plant._ode_form()
    dyn, kin, zero = rows(flat.x, xdot)
    names = flat.x_names
    assert [names[i] for i in zero] == [f"tip{i}.{d}" for i in (1, 2) for d in ("separated", "off_face", "edge_energy")]
    assert {names[i]: names[j] for i, j in kin} == {
        "finger1.q[1]": "finger1.qd[1]", "finger1.q[2]": "finger1.qd[2]", "finger1.q[3]": "finger1.qd[3]",
        "finger2.q[1]": "finger2.qd[1]", "finger2.q[2]": "finger2.qd[2]", "object.x[1]": "object.v[1]",
        "object.x[2]": "object.v[2]", "object.theta": "object.w"}
    assert len(dyn) == 8
    # a chain x0' = x1, x1' = x2 (x2 dynamic): x1 is not a kinematic row of a dynamic one -> dynamic
    x = ca.SX.sym("x", 3)
    d, k, zr = rows(x, ca.vertcat(x[1], x[2], -x[0]))
    assert k == [(1, 2)] and d == [0, 2] and zr == []


def test_fast_path_follows_the_idas_path(loops, problem):
    fast, ref = loops["fast"], loops["idas"]
    assert fast.ok and ref.ok, (fast.message, ref.message)
    assert fast.time[-1] == pytest.approx(problem.stop_time)
    assert np.all(fast["tip1.f"][1:] > 0) and np.all(fast["tip2.f"][1:] > 0)      # contact kept
    # within the tolerance the LIMEX step's order control holds each step to, atol + rtol max |x|
    # (IDAS at the scenario's 1e-10 is exact at this scale): measured theta 8.2e-8 rad, joint
    # angles <= 1.6e-7 rad (finger2.q[2]); at fixed order 6 (no control) 6.4e-6 and 1.3e-5, theta's
    # far over its bound (1e-7 + 1e-5 * 0.02 rad). Each path's own error against the monolithic run is 9e-5 (theta) and 6-7e-5.
    rtol, atol = loops["fast_plant"].limex_tolerance
    joints = [n for n in ref.columns if ".q[" in n]
    assert len(joints) == 5
    for name in ["object.theta"] + joints:
        d = np.max(np.abs(fast[name] - ref[name]))
        assert d < atol + rtol * np.max(np.abs(ref[name])), (name, d, np.max(np.abs(ref[name])))
    assert loops["fast_plant"]._c_limex is not None         # it ran in C, not on CasADi's graph


def test_fast_path_within_the_acceptance_bound(loops, problem):
    mono = prepare(problem).simulate()
    assert mono.ok
    th = loops["fast"]["object.theta"]
    err = np.max(np.abs(th - mono["object.theta"][: len(th)]))
    assert err <= 1e-4, err


def test_compressed_derivatives_are_the_columns(fmu, problem):
    slave = FmuSlave(fmu, "controller")
    slave.setup(0.0)
    rng = np.random.default_rng(11)
    y0 = rng.uniform(-1, 1, len(slave.inputs))
    slave.set(dict(zip(slave.inputs, y0.tolist())))
    slave.exit_initialization()
    vr = {v.name: v.valueReference for v in slave.model_description.modelVariables}
    outs, ins = slave.outputs, slave.inputs
    deps = slave.feedthrough()
    fast = Jacobian(slave._fmu, 2, [vr[n] for n in outs], [vr[n] for n in ins],
                    [[i for i, o in enumerate(outs) if n in deps[o]] for n in ins])
    slow = _ViaFmpy(slave, [vr[n] for n in outs], [vr[n] for n in ins])
    assert len(fast.groups) == 6 and sorted(j for g in fast.groups for j in g) == list(range(len(ins)))
    for _ in range(5):
        slave.set(dict(zip(slave.inputs, (y0 + rng.normal(0, 0.2, len(y0))).tolist())))
        ref = slow().copy()
        assert np.count_nonzero(ref) > len(outs)
        np.testing.assert_allclose(fast(), ref, rtol=0, atol=1e-14 * np.abs(ref).max())
    assert allowed(slave._fmu)
    slave.terminate()


def test_the_c_step_refuses_a_state_that_is_not_finite(fast_plant):
    plant = fast_plant
    plant.setup(0.0)
    plant.x = plant.x.copy()
    plant.x[3] = np.nan
    with pytest.raises(SlaveError, match="not finite"):
        plant.do_step(0.0, H)


def test_the_c_step_is_compiled_once(problem, loops):
    """A second plant slave of the same model loads the cached library (solver/cache.py)."""
    before = cache.stats["compiles"]
    plant = PlantSlave(problem, method="limex")
    assert plant._compiled_limex() is not None
    assert cache.stats["compiles"] == before
    assert plant._c_limex.library == loops["fast_plant"]._c_limex.library


def test_coupled_parameters_in_c_are_the_python_ones(problem, fmu, fast_plant):
    """P = [p, vec(D), x_ref, r] of two consecutive Jacobian-coupled steps (the second with the
    curvature term r): assembled in C (bg_coupled_parameters) as JacobianCoupling does in numpy."""
    plant = fast_plant
    connections = controller_connections(problem.build())
    coupling = JacobianCoupling(plant, FmuSlave(fmu, "controller"), connections)
    coupling.detach()
    rows, cols = coupling._rows_cols
    rng = np.random.default_rng(5)
    plant.setup(0.0)
    assemble = plant._c_coupled(rows, cols, True)
    c = plant._c_limex
    x0, x1 = plant.x.copy(), plant.x + rng.normal(0, 1e-3, plant.x.size)
    J0, J1 = (rng.normal(0, 1.0, (len(rows), len(cols))) for _ in range(2))
    u0, u1 = rng.normal(0, 1e-2, len(rows)), rng.normal(0, 1e-2, len(rows))
    D = []
    for x, J, u, first in ((x0, J0, u0, True), (x1, J1, u1, False)):
        plant.x = x
        plant.p[plant.input_positions] = u
        Dk = np.zeros((len(plant.inputs), len(x)))
        Dk[np.ix_(rows, cols)] = J
        D.append(Dk)
        assemble(J.copy(), first)
        r = np.zeros(len(u)) if first else u - u0 - D[0] @ (x - x0)
        ref = np.concatenate([plant.p, Dk.ravel(order="F"), x, r])
        np.testing.assert_allclose(c.P, ref, rtol=0, atol=1e-15)
        np.testing.assert_allclose(plant._full_p(), ref, rtol=0, atol=1e-15)     # the slave's own view
        if not first:
            assert np.abs(r).max() > 1e-4
    with pytest.raises(SlaveError, match="input Jacobian is not finite"):
        assemble(np.full_like(J0, np.nan), False)
