"""The 3-D bodies alone: SpatialFinger and RigidObject3D. Planar reduction against the 2-D
components, energy balance, the tip frame's kinematics against finite differences."""
import casadi as ca
import numpy as np
import pytest

from blindgrasp.components import (ConstantTorque, FreeFrame, FreeFrame3D, InitializationError, ModelError,
                                   PlanarFinger, RigidObject2D, RigidObject3D, SpatialFinger, System)
from blindgrasp.components.component import Component
from blindgrasp.components.ports import Frame2D, Frame3D
from blindgrasp.solver import InitialSpec, Problem, prepare
from blindgrasp.solver.initialize import algebraic_state
from blindgrasp.solver.simulate import SolverOptions, Simulator

LENGTHS, MASSES = [0.065, 0.039, 0.026], [0.045, 0.025, 0.015]
I_Z = [1.584e-5, 3.169e-6, 8.45e-7]                         # the 2-D inertias (Table I)
I_XYZ = [[1.53e-5, 6.0e-7, 1.584e-5], [3.0e-6, 3.0e-7, 3.169e-6], [8.0e-7, 1.5e-7, 8.45e-7]]   # I_Z <= I_X + I_Y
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
    outs = {name: flat.expr(name) for name in (outputs or []) if name != "p0"}
    if "p0" in (outputs or []):                     # generalised momentum of the base joint, dK/dq_0'
        outs["p0"] = ca.jacobian(flat.expr(f"{component.name}.K"), flat.x)[flat.x_names.index("f.qd[1]")]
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
             outputs=[f"f.tip.{v}" for v in ("r[1]", "r[2]", "r[3]", "w[3]", *R_NAMES)])
    for k in range(3):
        assert np.ptp(planar_r[f"f.q[{k + 1}]"]) > 0.5                        # a real swing
        assert np.max(np.abs(sp[f"f.q[{k + 1 + o}]"] - planar_r[f"f.q[{k + 1}]"])) < 2e-9
        assert np.max(np.abs(sp[f"f.qd[{k + 1 + o}]"] - planar_r[f"f.qd[{k + 1}]"])) < 2e-7
    if base_joint:       # nothing in planar motion drives the base joint; q_0 is neutral (no force
        # restores it), so the solver's Newton tolerance random-walks it: measured 1.5e-11 rad, 1.2e-10 rad/s
        assert np.max(np.abs(sp["f.q[1]"])) < 1e-9 and np.max(np.abs(sp["f.qd[1]"])) < 1e-8
    for k in (1, 2):
        assert np.max(np.abs(sp[f"f.tip.r[{k}]"] - planar_r[f"f.tip.r[{k}]"])) < 1e-10
    assert np.max(np.abs(sp["f.tip.r[3]"])) < 1e-12
    # the tip frame is the 2-D frame embedded: R = [r_X(phi), r_Y(phi), e_z], w = (0, 0, -phi')
    assert _embedding_error(sp, "f.tip", planar_r["f.tip.phi"]) < 1e-8
    assert np.max(np.abs(sp["f.tip.w[3]"] + planar_r["f.tip.w"])) < 1e-6
    assert np.max(np.abs(sp["E"] - planar_r["E"])) < 1e-9 * np.ptp(planar_r["E"]) + 1e-12


R_NAMES = [f"R[{k}]" for k in range(1, 10)]


def _embedding_error(r, frame, phi):
    """max |R - R(phi)| of a Frame3D's sampled R against the 2-D frame at angle phi embedded."""
    c, s = np.cos(phi), np.sin(phi)
    planar_R = [c, -s, 0 * c, s, c, 0 * c, 0 * c, 0 * c, 1 + 0 * c]      # r_X, r_Y, e_z stacked
    return max(np.max(np.abs(r[f"{frame}.R[{k + 1}]"] - planar_R[k])) for k in range(9))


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


# -- SpatialFinger: 3-D motion ---------------------------------------------------------------------
X3D = [0.4, 0.3, 0.4, 0.2, 3.0, 1.0, -2.0, 1.5]     # q_0 swings the chain plane round while the links swing


def test_spatial_finger_energy_in_3d_motion():
    """Free of torque the stored energy K + P is conserved; under constant torques its change is
    the work the torques did (int q'.u dt, integrated by IDAS): Lagrange's equations are consistent."""
    free = run(spatial(base_joint=True, base_inertia=2e-6), [0.0] * 4, X3D, t_end=1.0, n=101,
               outputs=["f.P", "f.tip.r[3]"])
    assert np.ptp(free["f.q[1]"]) > 1.0 and np.ptp(free["f.tip.r[3]"]) > 0.02        # truly spatial
    assert np.ptp(free["E"]) < 2e-8 * np.ptp(free["f.P"])                           # measured 4.8e-9
    driven = run(spatial(base_joint=True, base_inertia=2e-6), [0.003, *U], X3D, t_end=1.0, n=101,
                 outputs=["f.P", "p0"])
    work = driven["work_in"]
    assert np.ptp(work) > 10 * np.ptp(driven["E"] - work)
    assert np.max(np.abs(driven["E"] - driven["E"][0] - work)) < 1e-8 * np.ptp(work)   # measured 4.1e-10
    # gravity and the planar joints' torques have no moment about the vertical axis: the chain's
    # angular momentum about it, p_0 = dK/dq_0', changes at the base torque's rate only
    p0 = driven["p0"]
    assert np.ptp(p0) > 0.9 * 0.003 * 1.0                 # the base torque over 1 s
    assert np.max(np.abs(p0 - p0[0] - 0.003 * driven.time)) < 1e-9 * np.ptp(p0)


def test_spatial_finger_tip_wrench_does_the_work_it_should():
    """A constant spatial force and moment on the tip frame (out of the chain plane too) change the
    finger's energy by int (f.v + t.w) dt of the tip frame's own v and w: the generalised force
    J_v^T f + J_w^T t and the port's kinematics are one and the same Jacobian."""
    s = System()
    s.add(spatial(base_joint=True, base_inertia=2e-6))
    s.add(ConstantTorque("u", [0.0] * 4))
    s.add(Wrench("end", [0.02, -0.03, 0.04], [1e-4, -2e-4, 1.5e-4]))
    s.connect("u.torque", "f.torque")
    s.connect("f.tip", "end.frame")
    flat = s.flatten()
    tip = {v: ca.vertcat(*[flat.expr(f"f.tip.{v}[{k}]") for k in (1, 2, 3)]) for v in ("v", "w", "f", "t")}
    power = {"force": ca.dot(tip["f"], tip["v"]), "moment": ca.dot(tip["t"], tip["w"])}
    x0 = np.asarray(X3D, float)
    r = Simulator(flat, SolverOptions(), {"E": flat.energy}, power).run(
        x0, algebraic_state(flat, x0, flat.p_values), flat.p_values, 0.5, 51)
    assert r.ok, r.message
    assert min(np.ptp(r["force"]), np.ptp(r["moment"])) > 1e-4            # both do work
    assert np.max(np.abs(r["E"] - r["E"][0] - r["force"] - r["moment"])) < 1e-8 * np.ptp(r["E"])   # 2.2e-9


def _derivative(y, h):
    """Fourth-order central differences of samples y (time along axis 0), interior points only."""
    return (-y[4:] + 8 * y[3:-1] - 8 * y[1:-3] + y[:-4]) / (12 * h)


def _frame_check(r, name, h):
    """The frame `name`'s v, w, a, dw equal finite differences of r, R (w from dR/dt R^T) and v, w."""
    col = lambda v, n: np.stack([r[f"{name}.{v}[{k + 1}]"] for k in range(n)], axis=1)
    pos, R, v, w, a, dw = col("r", 3), col("R", 9), col("v", 3), col("w", 3), col("a", 3), col("dw", 3)
    Rm = R.reshape(-1, 3, 3).transpose(0, 2, 1)             # columns X, Y, Z
    S = np.einsum("kij,klj->kil", _derivative(Rm, h), Rm[2:-2])       # dR/dt R^T = skew(w)
    w_fd = 0.5 * np.stack([S[:, 2, 1] - S[:, 1, 2], S[:, 0, 2] - S[:, 2, 0], S[:, 1, 0] - S[:, 0, 1]], axis=1)
    assert np.max(np.abs(S + S.transpose(0, 2, 1))) < 1e-6 * np.max(np.abs(w))     # antisymmetric
    for exact, fd in ((v, _derivative(pos, h)), (w, w_fd), (a, _derivative(v, h)), (dw, _derivative(w, h))):
        assert np.max(np.abs(exact[2:-2] - fd)) < 1e-7 * np.max(np.abs(exact))   # measured <= 3e-9
    assert np.max(np.abs(np.einsum("kij,kil->kjl", Rm, Rm) - np.eye(3))) < 1e-12     # R stays a rotation


FRAME_VARS = [f"{v}[{k + 1}]" for v, n in (("r", 3), ("R", 9), ("v", 3), ("w", 3), ("a", 3), ("dw", 3))
              for k in range(n)]


def test_spatial_finger_tip_kinematics_are_the_derivatives_of_its_pose():
    h = 2e-4
    r = run(spatial(handedness=-1, base_joint=True, base_inertia=2e-6), [0.003, *U], X3D, t_end=0.1,
            n=501, outputs=[f"f.tip.{v}" for v in FRAME_VARS])
    _frame_check(r, "f.tip", h)


def test_spatial_finger_refuses_bad_parameters_by_name():
    with pytest.raises(ModelError, match=r"component 'f' \(SpatialFinger\): parameter 'inertias' needs one "
                                         r"triple \[I_X, I_Y, I_Z\] per link \(3 links"):
        spatial(inertias=I_Z)
    with pytest.raises(ModelError, match=r"'f'.*parameter 'base_inertia' = 1e-06 needs base_joint: true"):
        spatial(base_joint=False, base_inertia=1e-6)
    with pytest.raises(ModelError, match=r"'f': parameter 'base' needs 3 values \(first joint centre \(x, y, z\)\)"):
        SpatialFinger("f", LENGTHS, MASSES, I_XYZ, base=BASE)          # a 2-D base
    with pytest.raises(ModelError, match=r"'f'.*parameter 'base_joint' must be true or false"):
        spatial(base_joint="yes")
    with pytest.raises(ModelError, match=r"component 'f': parameter 'inertias\[5\]' = -1.0 \[kg.m2\] is not physical"):
        spatial(inertias=[[1e-6, 1e-6, 1e-6], [1e-6, -1.0, 1e-6], [1e-6, 1e-6, 1e-6]])
    with pytest.raises(ModelError, match=r"'f' \(SpatialFinger\): parameter 'inertias' of link 2 = .* is not a rigid "
                                         r"body's: its Z moment exceeds the sum of the other two"):
        spatial(inertias=[I_XYZ[0], [1e-6, 1e-7, 2e-6], I_XYZ[2]])


# -- RigidObject3D ---------------------------------------------------------------------------------
# The paper's 5 mm plate (Table III: 6.667 g, h = 50 mm) with a depth of 30 mm: thin-plate moments.
M, L1, L2, H, DEPTH = 6.667e-3, 2.5e-3, 2.5e-3, 0.05, 0.03
W = L1 + L2
INERTIA = [M * (H ** 2 + DEPTH ** 2) / 12, M * (W ** 2 + DEPTH ** 2) / 12, M * (W ** 2 + H ** 2) / 12]
OBJ_OUT = ["obj.K", "obj.P", *[f"obj.L[{k}]" for k in (1, 2, 3)], "obj.quat_norm",
           *[f"obj.R[{k}]" for k in range(1, 10)]]


class Wrench(Component):
    """A constant force f and moment t (base frame) acting on a frame. Connector: frame."""

    type_name = "Wrench"

    def __init__(self, name, f, t, port=Frame3D):
        super().__init__(name)
        fr = self.port(port, "frame")
        self.define(fr.f, ca.DM(f))
        self.define(fr.t, ca.DM(t))


def obj_run(obj, ends, x0, t_end, n, outputs=(), spec=None):
    """The object with the components `ends` on surface1, surface2, from the state x0: Result."""
    s = System()
    s.add(obj)
    for k, end in enumerate(ends):
        s.add(end)
        s.connect(f"{obj.name}.surface{k + 1}", f"{end.name}.frame")
    flat = s.flatten()
    outs = {name: flat.expr(name) for name in outputs}
    outs["E"] = flat.energy
    r = Simulator(flat, SolverOptions(), outs).run(np.asarray(x0, float), algebraic_state(flat, x0, flat.p_values),
                                                   flat.p_values, t_end, n)
    assert r.ok, r.message
    return r


def plate():
    return RigidObject3D("obj", M, INERTIA, L1, L2, H, DEPTH)


def unit(q):
    return list(np.asarray(q, float) / np.linalg.norm(q))


Q_TILT = unit([0.9, 0.2, -0.3, 0.25])           # a generic attitude
W0 = [3.0, -2.0, 5.0]                            # tumbling: w not along a principal axis


def test_rigid_object3d_free_flight():
    """Torque-free flight: the mass centre falls at g, energy and the angular momentum about the
    mass centre (base frame) are conserved while w itself tumbles, |quat| stays 1."""
    x0 = [0.01, -0.02, 0.03, *Q_TILT, 0.3, -0.1, 0.2, *W0]
    r = obj_run(plate(), [FreeFrame3D("a"), FreeFrame3D("b")], x0, 2.0, 201,
                OBJ_OUT + ["obj.w[1]", "obj.w[2]", "obj.w[3]"])
    t = r.time
    assert np.max(np.abs(r["obj.x[2]"] - (-0.02 - 0.1 * t + 0.5 * 9.81 * t ** 2))) < 1e-9
    assert np.max(np.abs(r["obj.x[1]"] - (0.01 + 0.3 * t))) < 1e-10
    assert np.max(np.abs(r["obj.x[3]"] - (0.03 + 0.2 * t))) < 1e-10
    L = np.stack([r[f"obj.L[{k}]"] for k in (1, 2, 3)])
    w = np.stack([r[f"obj.w[{k}]"] for k in (1, 2, 3)])
    assert np.min(np.ptp(w, axis=1)) > 1.0                          # w changes: a real Euler motion
    assert np.max(np.abs(L - L[:, :1])) < 1e-8 * np.linalg.norm(L[:, 0])     # measured 2.4e-9
    assert np.ptp(r["E"]) < 1e-9 * np.ptp(r["obj.P"])
    assert np.max(np.abs(r["obj.quat_norm"] - 1)) < 1e-9


def test_rigid_object3d_surface_frames_are_the_derivatives_of_their_pose():
    """Under a constant force and moment on face 1 (the plate turns and accelerates) both surface
    frames' v, w, a, dw equal finite differences of their r and R."""
    x0 = [0.0, 0.0, 0.0, *Q_TILT, 0.1, 0.0, -0.1, *W0]
    outs = [f"obj.surface{i}.{v}" for i in (1, 2) for v in FRAME_VARS]
    r = obj_run(plate(), [Wrench("a", [0.02, -0.01, 0.03], [1e-5, -2e-5, 1e-5]), FreeFrame3D("b")],
                x0, 0.1, 501, outs)
    for i in (1, 2):
        _frame_check(r, f"obj.surface{i}", 2e-4)


def test_rigid_object3d_in_the_plane_is_rigid_object2d():
    """Forces in the plane z = 0 and moments about z, embedded ((f, 0), (0, 0, -m)), at the
    surfaces of an object turning about z: the trajectory is RigidObject2D's (theta0 = 0) with
    quat = (cos theta/2, 0, 0, -sin theta/2), and the surface frames are its, embedded."""
    f1, m1, f2, m2 = [0.03, -0.02], 2e-4, [-0.01, 0.05], -1e-4
    th0, w0 = 0.2, 1.5
    two = obj_run(RigidObject2D("obj", M, INERTIA[2], L1, L2, H),
                  [Wrench("a", f1, m1, Frame2D), Wrench("b", f2, m2, Frame2D)],
                  [0.01, 0.02, th0, 0.1, -0.2, w0], 0.5, 51,
                  [f"obj.surface{i}.{v}" for i in (1, 2) for v in ("r[1]", "r[2]", "phi")])
    three = obj_run(plate(), [Wrench("a", [*f1, 0], [0, 0, -m1]), Wrench("b", [*f2, 0], [0, 0, -m2])],
                    [0.01, 0.02, 0.0, np.cos(th0 / 2), 0, 0, -np.sin(th0 / 2), 0.1, -0.2, 0.0, 0, 0, -w0],
                    0.5, 51, [f"obj.surface{i}.{v}" for i in (1, 2) for v in ("r[1]", "r[2]", "r[3]", *R_NAMES)])
    theta = two["obj.theta"]
    assert np.ptp(theta) > 0.5                                        # it turns (and swings back)
    # the attitude differs by the solvers' error only: 5e-9 rad at reltol 1e-10, 5e-11 at 1e-12
    assert np.max(np.abs(-2 * np.arctan2(three["obj.quat[4]"], three["obj.quat[1]"]) - theta)) < 2e-8
    assert np.max(np.abs(three["obj.w[3]"] + two["obj.w"])) < 1e-7
    for k in (1, 2):
        assert np.max(np.abs(three[f"obj.x[{k}]"] - two[f"obj.x[{k}]"])) < 1e-12
        assert np.max(np.abs(three[f"obj.v[{k}]"] - two[f"obj.v[{k}]"])) < 1e-12
    for name in ("obj.x[3]", "obj.quat[2]", "obj.quat[3]", "obj.w[1]", "obj.w[2]"):
        assert np.max(np.abs(three[name])) < 1e-12, name
    for i in (1, 2):
        for k in (1, 2):
            assert np.max(np.abs(three[f"obj.surface{i}.r[{k}]"] - two[f"obj.surface{i}.r[{k}]"])) < 1e-10
        assert _embedding_error(three, f"obj.surface{i}", two[f"obj.surface{i}.phi"]) < 2e-8
    assert np.max(np.abs(three["E"] - two["E"])) < 1e-9 * np.ptp(two["E"])


def _object_accelerations(obj, wrenches):
    """(x, v, w-part of the state) -> (a, dw) of the object's Newton-Euler equations under the
    given surface forces and moments [(f, t) per surface]."""
    syms, vals = [], []
    for i, (f, t) in enumerate(wrenches):
        port = obj.ports[f"surface{i + 1}"]
        syms += [port.f, port.t]
        vals += [ca.DM(f), ca.DM(t)]
    res = ca.vertcat(*[obj.numeric(e) for e, _ in obj.equations])
    res = ca.substitute(res, ca.vertcat(*syms), ca.vertcat(*vals))
    z = ca.vertcat(*[v.symbol for v in obj.algebraics])
    x = ca.vertcat(*[v.symbol for v, _ in obj.states])
    return ca.Function("acc", [x], [-ca.solve(ca.jacobian(res, z), ca.substitute(res, z, ca.DM.zeros(z.numel())))])


def test_rigid_object3d_newton_euler_in_the_plane_is_exactly_2d():
    """At random planar states and wrenches the 3-D accelerations are the 2-D ones, to round-off."""
    rng = np.random.default_rng(5)
    two, three = RigidObject2D("obj", M, INERTIA[2], L1, L2, H), plate()
    for _ in range(5):
        f1, f2, m = rng.normal(size=2) * 0.05, rng.normal(size=2) * 0.05, rng.normal(size=2) * 1e-4
        pos, th, vel, w = rng.normal(size=2), rng.normal(), rng.normal(size=2), rng.normal() * 3
        a2 = np.array(_object_accelerations(two, [(f1, m[0]), (f2, m[1])])(np.r_[pos, th, vel, w])).ravel()
        x3 = np.r_[pos, 0, np.cos(th / 2), 0, 0, -np.sin(th / 2), vel, 0, 0, 0, -w]
        a3 = np.array(_object_accelerations(three, [(np.r_[f1, 0], [0, 0, -m[0]]),
                                                    (np.r_[f2, 0], [0, 0, -m[1]])])(x3)).ravel()
        assert np.allclose(a3[[0, 1]], a2[:2], rtol=1e-13, atol=1e-13)
        assert a3[5] == pytest.approx(-a2[2], rel=1e-12)
        assert np.max(np.abs(a3[[2, 3, 4]])) < 1e-12 * abs(a2[2])


def _object_problem(values):
    def build():
        s = System()
        s.add(plate())
        s.add(FreeFrame3D("a"))
        s.add(FreeFrame3D("b"))
        s.connect("obj.surface1", "a.frame")
        s.connect("obj.surface2", "b.frame")
        return s
    return Problem("plate", build, InitialSpec(values), SolverOptions(), 0.2, 0.01)


def test_rigid_object3d_initial_quaternion():
    """A scenario's quaternion initialises the orientation (a yaw of 10 deg about the vertical is
    (cos 5 deg, 0, sin 5 deg, 0)); a quaternion left unset (0) or not of unit length is refused by name."""
    c, s = np.cos(np.radians(5)), np.sin(np.radians(5))
    pr = prepare(_object_problem({"obj.quat[1]": c, "obj.quat[3]": s}))
    r = pr.simulate()
    yaw = np.radians(10)
    X = np.array([r[f"obj.R[{k}]"][-1] for k in (1, 2, 3)])
    assert np.allclose(X, [np.cos(yaw), 0, -np.sin(yaw)], atol=1e-12)   # rot_y: X turns from x towards -z
    assert np.allclose(r["obj.surface2.r[1]"], L2 * np.cos(yaw), atol=1e-12)
    for values in ({}, {"obj.quat[1]": 0.9962, "obj.quat[3]": 0.0872}):
        with pytest.raises(InitializationError, match=r"obj.unit_quat = .*orientation quaternion quat = "
                                                     r"\(w, x, y, z\) must have unit length"):
            prepare(_object_problem(values)).simulate()


def test_rigid_object3d_refuses_bad_parameters_by_name():
    with pytest.raises(ModelError, match=r"component 'obj' \(RigidObject3D\): parameter 'inertia' needs the "
                                         r"three principal moments"):
        RigidObject3D("obj", M, 1e-6, L1, L2, H, DEPTH)
    with pytest.raises(ModelError, match=r"component 'obj': parameter 'depth' = 0.0 \[m\] is not physical"):
        RigidObject3D("obj", M, INERTIA, L1, L2, H, 0.0)
    with pytest.raises(ModelError, match=r"component 'obj' \(RigidObject3D\): parameter 'inertia' = .* is not a "
                                         r"rigid body's: its X moment exceeds the sum of the other two"):
        RigidObject3D("obj", M, [3e-6, 1e-6, 1e-6], L1, L2, H, DEPTH)
    lamina = [INERTIA[1] + INERTIA[2], INERTIA[1], INERTIA[2]]          # the thin limit, I_X = I_Y + I_Z
    assert RigidObject3D("obj", M, [1.0005 * lamina[0], *lamina[1:]], L1, L2, H, DEPTH).value("inertia")[0] > 0


def test_spatial_finger_energies_do_not_depend_on_the_base_angle():
    """SpatialFinger evaluates K and P at q_0 = 0 (the symmetry about the vertical axis through the
    base); here they equal kinematics3d's K and P at random q_0, plus the base body's 1/2 I_0 q_0'^2."""
    from blindgrasp.components import kinematics3d as kin
    f = spatial(handedness=-1, base_joint=True, base_inertia=2e-6)
    q, qd = (v.symbol for v, _ in f.states[:2])
    K = kin.kinetic_energy(f.geometry, f.masses, f.inertias, q, qd) + 0.5 * 2e-6 * qd[0] ** 2
    P = kin.gravity_potential(f.geometry, f.masses, f.g, q)
    F = ca.Function("e", [q, qd], [f.numeric(f.observed["f.K"] - K), f.numeric(f.observed["f.P"] - P),
                                   f.numeric(K), f.numeric(P)])
    rng = np.random.default_rng(7)
    for _ in range(5):
        dK, dP, K_, P_ = (float(v) for v in F(rng.normal(size=4) * 2, rng.normal(size=4) * 3))
        assert abs(dK) < 1e-15 * abs(K_) + 1e-20 and abs(dP) < 1e-15 * abs(P_) + 1e-20


@pytest.mark.parametrize("handedness", [1, -1])
def test_spatial_finger_base_joint_turns_about_the_vertical_with_the_links_moments(handedness):
    """Turning only q_0 (at rate w_0) moves each link about the vertical through the base. Written
    here without kinematics3d: link j (along r_Y(phi_j) = (sin phi_j, cos phi_j) in its plane) has
    the angular velocity w_0 e_y = w_0 (-sin phi_j X_j + cos phi_j Y_j) in its own axes and its mass
    centre circles at the horizontal distance rho_j, so
        K = 1/2 w_0^2 (I_0 + sum_j I_X,j sin^2 phi_j + I_Y,j cos^2 phi_j + m_j rho_j^2);
    and q_0 > 0 turns the chain plane about +y as rot_y does (x towards -z, the object's yaw)."""
    I0 = 2e-6
    f = spatial(handedness=handedness, base_joint=True, base_inertia=I0)
    q, qd = (v.symbol for v, _ in f.states[:2])
    tip_r = next(e for v, e in f.definitions if v is f.ports["tip"].r)
    F = ca.Function("k", [q, qd], [f.numeric(f.observed["f.K"]), f.numeric(tip_r)])
    rng = np.random.default_rng(3)
    for _ in range(4):
        q0, w0, qp = rng.uniform(-2, 2), rng.uniform(-3, 3), rng.uniform(-1.5, 1.5, 3)
        phi = handedness * np.cumsum(qp)
        d = np.stack([np.sin(phi), np.cos(phi)], 1)                    # link directions in the plane
        joints = np.vstack([[0.0, 0.0], np.cumsum(np.array(LENGTHS)[:, None] * d, 0)])
        rho = joints[:-1, 0] + 0.5 * np.array(LENGTHS) * d[:, 0]      # mass centres' distance from the axis
        IX, IY = (np.array([t[k] for t in I_XYZ]) for k in (0, 1))
        K = 0.5 * w0 ** 2 * (I0 + np.sum(IX * np.sin(phi) ** 2 + IY * np.cos(phi) ** 2 + np.array(MASSES) * rho ** 2))
        K_, tip = F([q0, *qp], [w0, 0, 0, 0])
        assert abs(float(K_) - K) < 1e-12 * K
        c, s = np.cos(q0), np.sin(q0)
        Ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        expected = np.array([*BASE, 0.0]) + Ry @ np.array([*joints[-1], 0.0])
        assert np.allclose(np.asarray(tip).ravel(), expected, atol=1e-14)


# -- the bodies in a scenario file -----------------------------------------------------------------
SCENARIO = """
name: bodies3d
components:
  finger2: {type: SpatialFinger, lengths: [0.065, 0.065], masses: [0.045, 0.035],
            inertias: [[1.613e-5, 5.625e-7, 1.613e-5], [1.254e-5, 4.375e-7, 1.254e-5]],
            base: [0.063, 0.0, 0.0], handedness: -1, base_joint: true, base_inertia: 1.0e-6}
  u: {type: ConstantTorque, u: [0.0, 0.0, 0.0]}
  end: {type: FreeFrame3D}
  object: {type: RigidObject3D, M: 6.667e-3, inertia: [1.89e-6, 5.14e-7, 1.40e-6], l1: 2.5e-3, l2: 2.5e-3,
           h: 0.05, depth: 0.03}
  a: {type: FreeFrame3D}
  b: {type: FreeFrame3D}
connections: [[u.torque, finger2.torque], [finger2.tip, end.frame], [object.surface1, a.frame],
              [object.surface2, b.frame]]
initial:
  values:
    finger2.q: [10 deg, 20 deg, 30 deg]
    object.quat: [0.9961946980917455, 0.0, 0.08715574274765817, 0.0]    # yawed 10 deg
simulation: {stop_time: 0.05, output_interval: 0.01}
"""


def test_bodies_from_a_scenario_file(tmp_path):
    """A scenario gives a finger's inertias as one triple per link and base_joint as a switch; the
    schema accepts it, the loader builds it, and it writes itself back out to the same DAE."""
    import jsonschema
    import yaml

    from blindgrasp.catalog import schema_dict
    from blindgrasp.scenario import Scenario, ScenarioError

    path = tmp_path / "bodies3d.yaml"
    path.write_text(SCENARIO)
    jsonschema.Draft202012Validator(schema_dict()).validate(yaml.safe_load(SCENARIO))
    scenario = Scenario.load(path)
    flat = scenario.build().flatten()
    assert flat.x_names[:3] == ["finger2.q[1]", "finger2.q[2]", "finger2.q[3]"]
    assert flat.p_values[flat.p_names.index("finger2.inertias[5]")] == 4.375e-7
    again = Scenario.from_dict(scenario.problem().to_dict()).build().flatten()
    assert again.p_names == flat.p_names and again.p_values == flat.p_values and again.x_names == flat.x_names
    r = prepare(scenario.problem()).simulate()
    assert r.ok and abs(r["object.R[3]"][0] + np.sin(np.radians(10))) < 1e-15
    path.write_text(SCENARIO.replace("[[1.613e-5, 5.625e-7, 1.613e-5], ", "["))
    with pytest.raises(ScenarioError, match=r"bodies3d.yaml:5: components.finger2.inertias: component 'finger2' "
                                            r"\(SpatialFinger\): parameter 'inertias' needs one triple"):
        Scenario.load(path).build()
