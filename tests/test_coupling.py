"""Jacobian coupling (issue 7, item 4b): the controller FMU's directional derivatives and the plant
slave integrating with u(t) = u_k + du/dy (y(t) - y_k).

Physics: with the damping term -c q' inside the plant's implicit integration, the co-simulation
holds at steps three times the zero-order hold's critical step (1.31 ms for paper_2d) and keeps
every paper claim over the full 6 s; the error in theta is second order in h.
"""
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from blindgrasp.cosim import CosimError, FmuSlave, FunctionSlave, GaussSeidel, PlantSlave, controller_connections
from blindgrasp.cosim.coupling import JacobianCoupling
from blindgrasp.fmu.controller import controller_of
from blindgrasp.solver.diagnostics import grasp_diagnostics
from blindgrasp.solver.initialize import algebraic_states, consistent_state
from blindgrasp.solver.prepared import prepare
from grasp_claims import BALANCE, tail

STEPS = [4e-3, 2e-3, 1e-3]
GRID = 4e-3                     # monolithic output interval = the coarsest communication step


@pytest.fixture(scope="module")
def monolithic(paper_2d_4ms):
    r = prepare(paper_2d_4ms).simulate()
    assert r.ok, r.message
    return r


@pytest.fixture(scope="module")
def runs(paper_2d_4ms, controller_fmus):
    """run(h) -> Result of the full horizon, Gauss-Seidel, Jacobian coupling, controller FMU (FMI 2);
    the plant steps with LIMEX in C, as `blindgrasp cosim` does (tests/test_fast_cosim.py: it follows the
    IDAS plant step; here it is 1 s of CPU for the three horizons instead of 11)."""
    plant = PlantSlave(paper_2d_4ms, method="limex", observe=["tip1.f", "tip2.f"])
    connections = controller_connections(paper_2d_4ms.build())
    cache = {}

    def run(h):
        if h not in cache:
            ctrl = FmuSlave(controller_fmus[2], "controller")
            coupling = JacobianCoupling(plant, ctrl, connections, "gauss-seidel")
            cache[h] = GaussSeidel([plant, ctrl], connections, h).run(paper_2d_4ms.stop_time)
            coupling.detach()
        return cache[h]
    return run


def paper_columns(problem, result):
    """The paper's diagnostics (grasp_claims' columns) of the co-simulated states, evaluated with the
    monolithic DAE's own expressions (z from its algebraic equations at each sample; all samples in
    one mapped call)."""
    pr = prepare(problem)
    flat = pr.flat
    _, _, p = consistent_state(flat, flat.p_vector(), problem.initial)
    diag = grasp_diagnostics(flat, pr.roles)
    F = flat.function("diagnostics", list(diag.values()))
    X = np.array([result[n] for n in flat.x_names])
    n = X.shape[1]
    cols = dict(zip(diag, np.array(F.map(n)(X, algebraic_states(flat, X, p), p))))
    cols["time"] = result.time
    return cols


def check_paper_claims(c):
    """tests/test_paper_claims.py's claims for paper_2d (Sec. V, Fig. 4; eq. 30): every balance
    error vanishes, the pose settles after having moved, W never increases."""
    for name, tol in BALANCE.items():
        assert abs(c[name][: len(c["time"]) // 10]).max() > 10 * tol, name   # something to converge from
        assert abs(c[name][-1]) < tol, (name, c[name][-1])
    t = tail(c)
    assert np.ptp(c["theta"][t]) < 1e-6 and np.ptp(c["dY"][t]) < 1e-7
    assert np.ptp(c["theta"]) > 1e-3
    assert np.diff(c["W"]).max() <= 1e-12 * abs(c["W"][0])


# ---------------------------------------------------------------- the FMU's directional derivatives


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_directional_derivatives_are_the_law_jacobian(paper_2d_4ms, controller_fmus, version):
    """du/dy from fmiXGetDirectionalDerivative = CasADi's Jacobian of the law, to 1e-12, at random states."""
    import casadi as ca

    from blindgrasp.cosim.coupling import controller_jacobian

    law = FunctionSlave.from_controller(controller_of(paper_2d_4ms.build()))
    y, p, c = (ca.SX.sym(n, law.fn.numel_in(k)) for k, n in enumerate("ypc"))
    J = ca.Function("J", [y, p, c], [ca.jacobian(law.fn(y, p, c), y)])
    slave = FmuSlave(controller_fmus[version], "controller")
    rng = np.random.default_rng(7)
    slave.setup(0.0)
    y0 = rng.uniform(-1, 1, len(slave.inputs))
    slave.set(dict(zip(slave.inputs, y0)))
    slave.exit_initialization()
    jac = controller_jacobian(slave, slave.outputs, slave.inputs)
    for _ in range(20):
        yk = y0 + rng.normal(0, 0.3, len(y0))
        slave.set(dict(zip(slave.inputs, yk)))
        ref = np.array(J(yk, law.p, y0[law._captured_from]))
        got = jac()
        assert got.shape == ref.shape and np.abs(ref).max() > 1e-3
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * max(1.0, np.abs(ref).max()))
    slave.terminate()


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_with_derivatives_validates(controller_fmus, version):
    assert validate_fmu(str(controller_fmus[version])) == []
    import zipfile

    from fmpy import read_model_description

    xml = zipfile.ZipFile(controller_fmus[version]).read("modelDescription.xml").decode()
    assert ('providesDirectionalDerivative="true"' if version == 2 else 'providesDirectionalDerivatives="true"') in xml
    md = read_model_description(str(controller_fmus[version]))
    assert all(u.dependencies for u in md.outputs)     # ModelStructure: which inputs each output needs


def test_fmu_refuses_derivatives_of_non_outputs(paper_2d_4ms, controller_fmus):
    from fmpy.fmi1 import FMICallException

    slave = FmuSlave(controller_fmus[2], "controller")
    slave.setup(0.0)
    slave.exit_initialization()
    f = slave._fmu
    with pytest.raises(FMICallException):
        f.getDirectionalDerivative([1001], [2001], [1.0])     # w.r.t. a parameter
    with pytest.raises(FMICallException):
        f.getDirectionalDerivative([1], [1], [1.0])           # of an input
    slave.terminate()


# ---------------------------------------------------------------- the coupled co-simulation


def test_jacobian_coupling_keeps_every_paper_claim(paper_2d_4ms, runs):
    """Full 6 s at 4, 2 and 1 ms (the zero-order hold is unstable beyond 1.31 ms)."""
    for h in STEPS:
        r = runs(h)
        assert r.ok, (h, r.message)
        assert r.time[-1] == pytest.approx(paper_2d_4ms.stop_time)
        assert np.all(r["tip1.f"][1:] > 0) and np.all(r["tip2.f"][1:] > 0)
        check_paper_claims(paper_columns(paper_2d_4ms, r))


def test_jacobian_coupling_error_in_theta(runs, monolithic):
    errs = []
    for h in STEPS:
        r = runs(h)
        stride = int(round(GRID / h))
        th = r["object.theta"][::stride]
        errs.append(np.max(np.abs(th - monolithic["object.theta"][: len(th)])))
    assert errs[0] <= 1e-4, errs
    assert errs[0] / errs[1] > 3 and errs[1] / errs[2] > 3, errs     # second order or better


def test_zero_order_hold_fails_where_the_jacobian_coupling_holds(paper_2d_4ms, controller_fmus):
    """Same plant, same FMU, 4 ms: without the coupling the grasp is lost within 0.1 s."""
    plant = PlantSlave(paper_2d_4ms, observe=["tip1.f"])
    connections = controller_connections(paper_2d_4ms.build())
    r = GaussSeidel([plant, FmuSlave(controller_fmus[2], "controller")], connections, 4e-3).run(0.3)
    assert r.status in ("contact_lost", "failed") and r.time[-1] < 0.1, r.message


def test_coupling_refuses_what_it_cannot_do(paper_2d_4ms, controller_fmus):
    plant = PlantSlave(paper_2d_4ms)
    connections = controller_connections(paper_2d_4ms.build())
    ctrl = FmuSlave(controller_fmus[2], "controller")
    with pytest.raises(CosimError, match="algorithm"):
        JacobianCoupling(plant, ctrl, connections, "newton")
    with pytest.raises(CosimError, match="no connections"):
        JacobianCoupling(plant, ctrl, [], "gauss-seidel")
    with pytest.raises(CosimError, match="PlantSlave"):
        JacobianCoupling(ctrl, ctrl, connections)


def test_limex_plant_step_matches_idas(paper_2d_4ms, controller_fmus, runs):
    """The start-up-free plant step (extrapolated linearly implicit Euler, cosim/limex.py) against
    the IDAS plant slave in the same coupled loop, 4 ms over 0.2 s (no jit: a short run)."""
    import dataclasses

    opts = dataclasses.replace(paper_2d_4ms.solver, jit=False)
    plant = PlantSlave(paper_2d_4ms, observe=["tip1.f"], options=opts, method="limex", limex_order=6, limex_step=4e-3)
    connections = controller_connections(paper_2d_4ms.build())
    ctrl = FmuSlave(controller_fmus[2], "controller")
    JacobianCoupling(plant, ctrl, connections)
    r = GaussSeidel([plant, ctrl], connections, 4e-3).run(0.2)
    assert r.ok, r.message
    ref = runs(4e-3)
    for name in ["object.theta", "finger1.q[3]", "finger2.q[2]"]:
        np.testing.assert_allclose(r[name], ref[name][: len(r.time)], rtol=0, atol=2e-5, err_msg=name)
    with pytest.raises(CosimError, match="method"):
        PlantSlave(paper_2d_4ms, method="euler")
    with pytest.raises(CosimError, match="slave 'plant': limex_rtol and limex_atol must be >= 0"):
        PlantSlave(paper_2d_4ms, method="limex", limex_rtol=-1e-5)
    with pytest.raises(CosimError, match="not both 0"):
        PlantSlave(paper_2d_4ms, method="limex", limex_rtol=0.0, limex_atol=0.0)
