"""The 3-D bodies alone: SpatialFinger and RigidObject3D. Planar reduction against the 2-D
components, energy balance, the tip frame's kinematics against finite differences."""
import casadi as ca
import numpy as np
import pytest

from blindgrasp.components import (ConstantTorque, FreeFrame, FreeFrame3D, ModelError, PlanarFinger,
                                   SpatialFinger, System)
from blindgrasp.components.frames3d import planar
from blindgrasp.solver.initialize import algebraic_state
from blindgrasp.solver.simulate import SolverOptions, Simulator

LENGTHS, MASSES = [0.065, 0.039, 0.026], [0.045, 0.025, 0.015]
I_Z = [1.584e-5, 3.169e-6, 8.45e-7]                         # the 2-D inertias (Table I)
I_XYZ = [[1.5e-5, 6.0e-7, 1.584e-5], [3.0e-6, 3.0e-7, 3.169e-6], [8.0e-7, 1.5e-7, 8.45e-7]]
BASE = (0.01, -0.02)
U = [0.004, 0.001, 0.0002]        # [N.m] a swing of ~1 rad per joint in 0.5 s (larger ones spin link 3)
Q0, QD0 = [0.3, 0.4, 0.2], [0.0, 0.0, 0.0]


def run(component, u, x0, t_end=0.5, n=51, outputs=None, frame=FreeFrame3D):
    """component with constant joint torques u and a free tip, from x0 = (q, qd): the Result."""
    s = System()
    s.add(component)
    s.add(ConstantTorque("u", u))
    s.add(frame("end"))
    s.connect("u.torque", f"{component.name}.torque")
    s.connect(f"{component.name}.tip", "end.frame")
    flat = s.flatten()
    outs = {name: flat.expr(name) for name in (outputs or [])}
    outs["E"] = flat.energy
    sim = Simulator(flat, SolverOptions(), outs)
    x0 = np.asarray(x0, float)
    r = sim.run(x0, algebraic_state(flat, x0, flat.p_values), flat.p_values, t_end, n)
    assert r.ok, r.message
    return r


def spatial(handedness=1, base_joint=False, base_inertia=0.0, inertias=None, name="f"):
    return SpatialFinger(name, LENGTHS, MASSES, I_XYZ if inertias is None else inertias,
                         base=(*BASE, 0.0), handedness=handedness, base_joint=base_joint,
                         base_inertia=base_inertia)


# -- SpatialFinger: planar reduction ---------------------------------------------------------------
@pytest.mark.parametrize("handedness", [1, -1])
@pytest.mark.parametrize("base_joint", [False, True])
def test_spatial_finger_in_the_plane_is_the_planar_finger(handedness, base_joint):
    """Confined to z = 0 (no base joint, or q_0(0) = q_0'(0) = 0 and no torque on it) the spatial
    finger follows the planar finger's trajectory under the same torques, to the solver tolerance."""
    planar_r = run(PlanarFinger("f", LENGTHS, MASSES, I_Z, base=BASE, handedness=handedness), U, Q0 + QD0,
                   frame=FreeFrame, outputs=["f.tip.r[1]", "f.tip.r[2]", "f.tip.phi", "f.tip.w"])
    o = int(base_joint)
    x0 = [0.0] * o + Q0 + [0.0] * o + QD0
    sp = run(spatial(handedness, base_joint, base_inertia=2e-6 if base_joint else 0.0), [0.0] * o + U, x0,
             outputs=[f"f.tip.{v}" for v in ("r[1]", "r[2]", "r[3]", "R[1]", "R[2]", "w[3]")])
    for k in range(3):
        assert np.ptp(planar_r[f"f.q[{k + 1}]"]) > 0.5                        # a real swing
        assert np.max(np.abs(sp[f"f.q[{k + 1 + o}]"] - planar_r[f"f.q[{k + 1}]"])) < 2e-9
        assert np.max(np.abs(sp[f"f.qd[{k + 1 + o}]"] - planar_r[f"f.qd[{k + 1}]"])) < 2e-7
    if base_joint:                       # nothing in planar motion drives the base joint
        assert np.max(np.abs(sp["f.q[1]"])) < 1e-10 and np.max(np.abs(sp["f.qd[1]"])) < 1e-10   # round-off
    for k in (1, 2):
        assert np.max(np.abs(sp[f"f.tip.r[{k}]"] - planar_r[f"f.tip.r[{k}]"])) < 1e-10
    assert np.max(np.abs(sp["f.tip.r[3]"])) < 1e-12
    # the tip frame is the 2-D frame embedded: R = [r_X(phi), ...], w = (0, 0, -phi')
    phi = planar_r["f.tip.phi"]
    assert np.max(np.abs(sp["f.tip.R[1]"] - np.cos(phi))) < 1e-8
    assert np.max(np.abs(sp["f.tip.R[2]"] + np.sin(phi))) < 1e-8
    assert np.max(np.abs(sp["f.tip.w[3]"] + planar_r["f.tip.w"])) < 1e-6
    assert np.max(np.abs(sp["E"] - planar_r["E"])) < 1e-9 * np.ptp(planar_r["E"]) + 1e-12


def _accelerations(component, u, f, t):
    """(q, qd) -> qdd of the component's Lagrange equations with port values u, f, t given."""
    tip, torque = component.ports["tip"], component.ports["torque"]
    q, qd = (v.symbol for v, _ in component.states[:2])
    qdd = component.algebraics[0].symbol
    res = ca.vertcat(*[component.numeric(e) for e, _ in component.equations])
    res = ca.substitute(res, ca.vertcat(torque.u, tip.f, tip.t), ca.DM(list(u) + list(f) + list(t)))
    sol = -ca.solve(ca.jacobian(res, qdd), ca.substitute(res, qdd, ca.DM.zeros(qdd.numel())))
    return ca.Function("qdd", [q, qd], [sol])


def test_tip_force_and_moment_enter_as_in_2d():
    """With q_0 = 0 a tip force (f_x, f_y, 0) and moment (0, 0, -m) (the 2-D moment m embedded)
    give the planar finger's accelerations; the base joint feels none of them."""
    rng = np.random.default_rng(3)
    for handedness in (1, -1):
        two = PlanarFinger("p", LENGTHS, MASSES, I_Z, base=BASE, handedness=handedness)
        three = spatial(handedness, base_joint=True, base_inertia=1e-6)
        u, f, m = rng.normal(size=3) * 1e-3, rng.normal(size=2) * 0.1, rng.normal() * 1e-3
        acc2 = _accelerations(two, u, f, [m])
        acc3 = _accelerations(three, [0.0, *u], [*f, 0.0], [0.0, 0.0, -m])
        for _ in range(5):
            q, qd = rng.normal(size=3), rng.normal(size=3)
            a2 = np.array(acc2(q, qd)).ravel()
            a3 = np.array(acc3(np.r_[0.0, q], np.r_[0.0, qd])).ravel()
            assert abs(a3[0]) < 1e-12 * np.max(np.abs(a2))
            assert np.allclose(a3[1:], a2, rtol=1e-11, atol=1e-12 * np.max(np.abs(a2)))
