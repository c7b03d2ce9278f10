"""Components alone and small assemblies: energy, force law, free fall, connect semantics, index 1."""
import casadi as ca
import numpy as np
import pytest

from blindgrasp.components import (ConstantTorque, FreeFrame, PlanarFinger, RigidObject2D, SoftTip,
                                   System)
from blindgrasp.solver.initialize import algebraic_state
from blindgrasp.solver.simulate import SolverOptions, Simulator


def finger(name="finger", handedness=1):
    return PlanarFinger(name, [0.065, 0.039, 0.026], [0.045, 0.025, 0.015],
                        [1.584e-5, 3.169e-6, 8.45e-7], base=(0.01, -0.02), handedness=handedness)


def free_finger(handedness=1):
    s = System()
    s.add(finger(handedness=handedness))
    s.add(ConstantTorque("zero", [0, 0, 0]))
    s.add(FreeFrame("end"))
    s.connect("zero.torque", "finger.torque")
    s.connect("finger.tip", "end.frame")
    return s


@pytest.mark.parametrize("handedness", [1, -1])
def test_free_finger_conserves_energy(handedness):
    flat = free_finger(handedness).flatten()
    sim = Simulator(flat, SolverOptions(), {"E": flat.energy, "P": flat.expr("finger.P")})
    x0 = np.zeros(6)
    x0[:3] = [0.9, -0.5, 1.2]
    x0[3:] = [2.0, -1.0, 0.5]
    r = sim.run(x0, algebraic_state(flat, x0, flat.p_values), flat.p_values, 2.0, 201)
    assert r.ok
    E = r["E"]
    assert np.ptp(r["finger.q[1]"]) > 0.5                 # it swings
    assert np.ptp(E) < 1e-8 * (np.ptp(r["P"]) + 1e-12)


def test_finger_lagrange_matches_single_pendulum():
    """One link: I_O q'' = -m g l_c sin q, with I_O = I + m l_c^2."""
    s = System()
    s.add(PlanarFinger("p", [0.1], [0.2], [1e-4]))
    s.add(ConstantTorque("u", [0.0]))
    s.add(FreeFrame("e"))
    s.connect("u.torque", "p.torque")
    s.connect("p.tip", "e.frame")
    flat = s.flatten()
    x0 = np.array([0.3, 0.0])
    z0 = algebraic_state(flat, x0, flat.p_values)
    m, lc, I, g = 0.2, 0.05, 1e-4, 9.81
    assert z0[0] == pytest.approx(-m * g * lc * np.sin(0.3) / (I + m * lc ** 2), rel=1e-12)


def tip_function():
    tip = SoftTip("tip", r=0.01, k=3e5, c=1000)
    a, b = tip.ports["frame_a"], tip.ports["frame_b"]
    args = [a.r, a.phi, a.v, a.w, b.r, b.phi, b.v, b.w]
    off = next(v.symbol for v, _ in tip.states if v.name == "tip.off_face")
    out = [ca.substitute(tip.numeric(tip.observed[f"tip.{k}"]), off, 0) for k in ("dx", "dxd", "f")]   # on the face
    return ca.Function("tip", args, out)


@pytest.mark.parametrize("dx, dxd", [(1e-3, 0.0), (2e-3, 0.05), (1e-3, -0.1), (5e-4, 0.3)])
def test_soft_tip_force_law(dx, dxd):
    """Surface at x = 0 with outward normal -x (frame angle pi); centre at distance r - dx."""
    F = tip_function()
    r = 0.01
    d, dd, f = F([-(r - dx), 0.05], 0.0, [dxd, 0.2], 0.0, [0.0, 0.0], np.pi, [0.0, 0.0], 0.0)
    assert float(d) == pytest.approx(dx, rel=1e-9)
    assert float(dd) == pytest.approx(dxd, rel=1e-9, abs=1e-15)
    assert float(f) == pytest.approx(3e5 * dx ** 2 + 1000 * dx * dxd, rel=1e-9)   # eqs. 9-10


def test_soft_tip_no_force_when_separated():
    F = tip_function()
    _, _, f = F([-0.0101, 0.0], 0.0, [-1.0, 0.0], 0.0, [0.0, 0.0], np.pi, [0.0, 0.0], 0.0)
    assert float(f) == 0.0


def test_soft_tip_rolling_geometry_moves_with_surface():
    """dx depends only on the relative pose: shifting and turning both frames together changes nothing."""
    F = tip_function()
    base = F([-0.0095, 0.01], 0.3, [0, 0], 0, [0.0, 0.0], np.pi, [0, 0], 0)[0]
    c, s = np.cos(0.4), np.sin(0.4)
    R = np.array([[c, s], [-s, c]])        # r_X, r_Y columns for angle 0.4
    moved = F(list(R @ [-0.0095, 0.01] + [1, 2]), 0.7, [0, 0], 0, [1.0, 2.0], np.pi + 0.4, [0, 0], 0)[0]
    assert float(moved) == pytest.approx(float(base), rel=1e-12)


def test_object_falls_at_g():
    s = System()
    s.add(RigidObject2D("obj", M=0.04, I=1.2e-5, l1=0.01, l2=0.02, h=0.05, theta0=0.1))
    s.add(FreeFrame("a"))
    s.add(FreeFrame("b"))
    s.connect("obj.surface1", "a.frame")
    s.connect("obj.surface2", "b.frame")
    flat = s.flatten()
    sim = Simulator(flat, SolverOptions())
    x0 = np.array([0.0, 0.0, 0.2, 0.3, -0.1, 1.5])
    r = sim.run(x0, algebraic_state(flat, x0, flat.p_values), flat.p_values, 0.5, 51)
    t = r.time
    assert np.allclose(r["obj.x[2]"], -0.1 * t + 0.5 * 9.81 * t ** 2, atol=1e-9)
    assert np.allclose(r["obj.x[1]"], 0.3 * t, atol=1e-9)
    assert np.allclose(r["obj.theta"], 0.2 + 1.5 * t, atol=1e-9)
    assert np.allclose(r["obj.a[2]"], 9.81)


def test_connect_semantics():
    """Potentials of connected ports are equal, flows sum to zero (positive into each component)."""
    s = System()
    s.add(finger("f"))
    s.add(SoftTip("tip", 0.01, 3e5, 1000))
    s.add(RigidObject2D("obj", 0.04, 1.2e-5, 0.013, 0.023, 0.05))
    s.add(ConstantTorque("u", [0.0, 0.0, 0.0]))
    s.add(FreeFrame("free"))
    for a, b in [("f.tip", "tip.frame_a"), ("tip.frame_b", "obj.surface1"), ("u.torque", "f.torque"),
                 ("obj.surface2", "free.frame")]:
        s.connect(a, b)
    flat = s.flatten()
    rng = np.random.default_rng(1)
    fn = lambda e: ca.Function("e", [flat.x, flat.z, flat.p], [e])
    X, Z = rng.normal(size=flat.x.numel()), rng.normal(size=flat.z.numel())
    for pa, pb in [("f.tip", "tip.frame_a"), ("tip.frame_b", "obj.surface1")]:
        for v in ["r[1]", "r[2]", "phi", "v[1]", "w", "a[2]", "dw"]:
            ea, eb = flat.expr(f"{pa}.{v}"), flat.expr(f"{pb}.{v}")
            assert float(fn(ea - eb)(X, Z, flat.p_values)) == 0.0
        for v in ["f[1]", "f[2]", "t"]:
            total = fn(flat.expr(f"{pa}.{v}") + flat.expr(f"{pb}.{v}"))(X, Z, flat.p_values)
            assert abs(float(total)) < 1e-12
            assert abs(float(fn(flat.expr(f"{pa}.{v}"))(X, Z, flat.p_values))) > 0   # a real force
    # the third law seen from the bodies: force on the finger = - force on the object
    f_finger = fn(flat.expr("f.tip.f[1]"))(X, Z, flat.p_values)
    f_obj = fn(flat.expr("obj.surface1.f[1]"))(X, Z, flat.p_values)
    assert float(f_finger) == pytest.approx(-float(f_obj), rel=1e-12)
    # aliases are eliminated: only accelerations and the multiplier remain algebraic
    assert sorted(flat.z_names) == sorted(["f.qdd[1]", "f.qdd[2]", "f.qdd[3]", "tip.lambda",
                                           "obj.a[1]", "obj.a[2]", "obj.dw"])


def test_flattened_dae_is_index_one_along_the_solution(paper_2d):
    prepared, r = paper_2d
    flat = prepared.flat
    J = ca.Function("dgdz", [flat.x, flat.z, flat.p], [ca.jacobian(flat.alg, flat.z)])
    x = np.array([r[n] for n in flat.x_names])
    z = np.array([r[n] for n in flat.z_names])
    pv = r.p
    for k in range(0, len(r.time), 60):
        Jk = np.array(J(x[:, k], z[:, k], pv))
        assert np.linalg.cond(Jk) < 1e10
