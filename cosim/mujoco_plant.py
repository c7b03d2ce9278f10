"""The plant of a 2-D scenario (fingers, tips, object) as a MuJoCo model, stepped as a co-simulation slave.

The blind-grasp law does not know its plant; this slave gives it one that is not ours, with a contact
model that is not ours (issue 18). The MJCF model is generated from the same components' parameters:

  world      our plane (x right, y DOWN, gravity +y), z = x cross y; every hinge turns about -z (a finger
             with handedness -1 about +z), so MuJoCo's hinge angle is our angle: a frame at angle phi
             has axes r_X(phi) = (cos phi, -sin phi), r_Y(phi) = (sin phi, cos phi) (components/frames.py)
  fingers    one body per link, chained at the link ends; link j along its body's +y (r_Y(phi_j)), a hinge
             named as our state (finger1.q[1], ...), mass at com_j l_j along it, inertia I_j about the mass
             centre (diaginertia I I I: only the axis normal to the plane moves), no joint damping (the
             PlanarFinger has none); a motor per joint (gear 1) takes the torque <finger>.u[k]
  tips       a sphere on the last link at the tip hemisphere centre x_0i
  object     one body with a planar joint: slides x, y (its mass centre, object.x[1], object.x[2]) and a
             hinge object.theta; mass M, inertia I; face i is a box whose outer side is surface i (distance
             l_i from the mass centre, normal r_X(pi - theta0) / r_X(theta0) at theta = 0, eqs. 40-41), its
             extent h_i along the face
  contact    one explicit pair per tip and its face (no other collisions), condim 3, elliptic cone

Soft contact tuned to the tip. Our tip's law is f = k dx^2 + c dx dx' (eqs. 9-10; `law` hertz / linear:
k dx^n). MuJoCo's soft constraint is linear in the penetration, so the law is linearised at the grasp
force f_d, the controller's internal force parameter (linearise_at="f_d", the default; paper_2d 1 N), or
(linearise_at="grasp") at the normal force the law balances at the initial pose, f_i - Delta f'_i of
eq. 42 (grasp_forces; paper_2d 2.14 N and 2.29 N, the grasp settles at 1.97 N and 2.12 N; docs/mujoco.md
compares the two): dx_d = (f_d/k)^(1/n),
    k_lin = n k dx_d^(n-1)   (= 2 sqrt(k f_d) for the paper's n = 2),   c_lin = c dx_d,
and MuJoCo's force is the tangent of our law there, f = f_d + k_lin (dx - dx_d) + c_lin dx'. That line is
zero at dx = dx_d (1 - 1/n), so the sphere's radius is r - dx_d (1 - 1/n) and the spring k_lin acts on its
penetration: at f_d the centre-to-face distance is ours, r - dx_d. MuJoCo's direct form
solref = (-stiffness, -damping) is an acceleration-level reference (aref = -b v - k imp r, force
(aref - a0)/(A + R), R = (1 - imp)/imp diagApprox): with a constant impedance imp = d (solimp d, d) the
static force per penetration is k imp / R and the damping b (1 - d) / R, so the pair's solref is set from
the model's own R (read once at build time) to give k_lin and c_lin in N/m and N.s/m. d = 0.01: the
contact then acts as a spring-damper on the bodies (a larger d adds d/(1 - d) of the normal-direction
effective mass: MuJoCo's constraint "mixing").

Friction. Our tips roll without slip (the paper's rolling constraint, eqs. 5-7; a coulomb tip sticks up to
mu_s f). A sphere fixed to the last link rolls on the face when its contact point sticks: tangential
friction mu (the tip's mu_s for coulomb tips, else the scenario's judgement friction_limit, 1.0), in an
elliptic cone (condim 3: the planar tangent and the one out of the plane, which carries nothing). No
torsional friction (it acts about the normal, out of the plane's motion) and no rolling friction: our
tip rolls freely, a rolling resistance would be a torque our model does not have. MuJoCo's friction is
soft too: below the cone a tangential force lambda creeps at v = lambda R_f / b_f (R_f the friction rows'
regulariser, R / impratio for an elliptic cone; b_f from solreffriction). impratio = 1e7 and
b_f = 5000 1/s (b_f dt = 0.25 at the default step) keep that creep to ~4e-8 m/s at the grasp (1e5: 4e-6
m/s, and theta drifts over the horizon): this and the slip of the first milliseconds, where the tips load
at the cone's edge, are the slip MuJoCo shows (results.csv tipK.slip: at MuJoCo's contact point).

Time step: MuJoCo steps with dt = h / n, n = ceil(h / max_step) substeps per communication step h
(max_step default 5e-5 s; keep it below ~1 / b_f = 2e-4 s), integrator implicitfast, the torques held over the step (a zero-order hold).

Outputs: every state of our plant (its names; the tips' discrete states 0: in contact, on the face), so
the co-simulation's results are evaluated as ours, and tipK.f, tipK.lambda: MuJoCo's contact force
(mj_contactForce in the contact frame) as the normal force on finger i along the face normal n and the
tangential force along the face's tangent t = r_Y(phi_b) (tipK.lambda's sign in our model).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

import numpy as np

from blindgrasp.components import ModelError, PlanarFinger, RigidObject2D, SoftTip
from blindgrasp.components.contact import LAWS
from blindgrasp.solver import Problem
from blindgrasp.solver.initialize import consistent_state

from .plant_slave import plant_system
from .slave import ContactLost, CosimError, Slave, SlaveError

MEASURED = ("f", "lambda", "slip")   # per tip, from MuJoCo's contact (see MujocoSlave)
IMPEDANCE = 0.01        # solimp d = dmin = dmax: the contact acts as a spring-damper (see the module docstring)
IMPRATIO = 1.0e7        # friction rows' regulariser R / impratio: stiff friction, little creep
FRICTION_RATE = 5.0e3   # [1/s] b_f of the friction rows' reference: one model for every MuJoCo step
                        # (b_f dt = 0.25 at the default step; above ~1 MuJoCo's explicit reference overshoots)
MAX_STEP = 5.0e-5       # [s] longest MuJoCo step (substeps per communication step: ceil(h / max_step))


def _mujoco():
    try:
        import mujoco
    except ImportError as err:                 # an optional dependency (pip install 'blindgrasp[mujoco]')
        raise CosimError(f"the MuJoCo plant needs the package 'mujoco' (or 'mujoco-core'): {err}") from None
    return mujoco


@dataclass
class TipContact:
    """One tip, the finger it sits on and the object's face it presses, with MuJoCo's tuning."""

    tip: str
    finger: str
    face: int                  # 1 or 2 (object.surface<face>)
    r: float                   # our hemisphere radius [m]
    radius: float              # MuJoCo's sphere radius [m]: r - dx_d (1 - 1/n)
    f_grasp: float             # [N] the force the law is linearised at (f_d, or grasp_forces)
    dx_d: float                # deformation at the grasp force [m]
    k_lin: float               # [N/m] slope of our law at f_d
    c_lin: float               # [N.s/m] its viscous term at dx_d
    mu: float                  # tangential friction coefficient
    solref: tuple = (0.0, 0.0)
    solreffriction: tuple = (0.0, 0.0)


@dataclass
class MujocoPlant:
    """The MJCF model of a problem's plant and how its states map to ours (built by `mujoco_plant`)."""

    xml: str
    fingers: dict               # finger name -> number of joints
    tips: list                  # [TipContact]
    object: str
    face_angle0: tuple          # surface frame angle at theta = 0: (pi - theta0, theta0)
    x_names: list               # our plant's differential states
    x0: np.ndarray              # its consistent initial state
    timestep: float
    substeps: int
    h: float
    notes: list = field(default_factory=list)


def _value(flat, p, name):
    return float(p[flat.p_index(name)])


def _f_d(problem: Problem) -> float:
    from blindgrasp.fmu.controller import controller_of

    ctrl = controller_of(problem.build())
    values = dict(zip([q.name for q in ctrl.parameter_list()], ctrl.parameter_vector()))
    return float(values[f"{ctrl.name}.f_d"])


def grasp_forces(problem: Problem) -> dict[str, float]:
    """tip -> the normal force the law balances, f_i - Delta f'_i (eq. 42), at the initial pose: the
    component along n_i of the law's pinch f_d (x_01 - x_02) / (r_1 + r_2) and its share of the weight
    (Delta f'_i -> 0: the grasp settles near it). paper_2d: 2.14 N and 2.29 N at t = 0, 1.97 N and
    2.12 N at rest, against f_d = 1 N."""
    from blindgrasp.solver.diagnostics import GraspRoles, grasp_diagnostics

    system = problem.build()
    flat = system.flatten()
    roles = GraspRoles.infer(system)
    x0, z0, p = consistent_state(flat, np.array(flat.p_values, dtype=float), problem.initial)
    diag = grasp_diagnostics(flat, roles)
    exprs = [diag[f"f{k}"] - diag[f"delta_f{k}"] for k in (1, 2)]
    values = np.array(flat.function("grasp_forces", exprs)(x0, z0, p)).ravel()
    return {tip: float(v) for tip, v in zip(roles.tips, values)}


def _fmt(*v) -> str:
    return " ".join(f"{float(a):.17g}" for a in v)


def mujoco_plant(problem: Problem, h: float, max_step: float = MAX_STEP, linearise_at: str = "f_d") -> MujocoPlant:
    """The MJCF model of `problem`'s plant for communication step h [s] (MuJoCo step h / ceil(h / max_step)),
    the tips' law linearised at the controller's f_d or ("grasp") at grasp_forces (module docstring)."""
    if linearise_at not in ("f_d", "grasp"):
        raise CosimError(f"MuJoCo plant: linearise_at={linearise_at!r}: expected 'f_d' or 'grasp'")
    if not (h > 0 and max_step > 0):
        raise CosimError(f"MuJoCo plant: communication step h = {h!r} s and max_step = {max_step!r} s: expected > 0")
    system, inputs = plant_system(problem)
    flat = system.flatten()
    x0, _, p = consistent_state(flat, np.array(flat.p_values, dtype=float), problem.initial)
    comps = system.components
    fingers = {n: c for n, c in comps.items() if isinstance(c, PlanarFinger)}
    tips = {n: c for n, c in comps.items() if isinstance(c, SoftTip)}
    objects = {n: c for n, c in comps.items() if isinstance(c, RigidObject2D)}
    sources = {v.split(".")[0] for v in inputs.values()}
    other = [f"{n} ({c.type_name})" for n, c in comps.items()
             if n not in fingers and n not in tips and n not in objects and n not in sources]
    if other or len(objects) != 1 or len(tips) != 2 or len(fingers) != 2:
        raise CosimError(f"{problem.source}: the MuJoCo plant is built for the 2-D pinch: two PlanarFinger, two "
                         f"SoftTip, one RigidObject2D; this plant has {len(fingers)} finger(s), {len(tips)} tip(s), "
                         f"{len(objects)} object(s)" + (f" and {', '.join(other)}" if other else ""))
    (oname, obj), = objects.items()
    peer = {}
    for a, b in system.connections:
        peer[a.path], peer[b.path] = b, a
    if linearise_at == "grasp":
        try:
            f_grasp = grasp_forces(problem)
        except ModelError as err:
            raise CosimError(f"{problem.source}: the MuJoCo plant's contact tuning needs the grasp force: {err}") from None
    else:
        f_grasp = dict.fromkeys(tips, _f_d(problem))
    limit = problem.judgement.friction_limit if hasattr(problem, "judgement") else None
    contacts = []
    for tname, tip in tips.items():
        fa, fb = peer.get(f"{tname}.frame_a"), peer.get(f"{tname}.frame_b")
        if fa is None or fb is None or fa.component not in fingers or fa.name != "tip" or \
                fb.component != oname or fb.name not in ("surface1", "surface2"):
            raise CosimError(f"{problem.source}: component '{tname}' (SoftTip): the MuJoCo plant needs frame_a on a "
                             f"finger's tip and frame_b on {oname}.surface1 or surface2")
        expo = LAWS[tip.law][0]
        r, k, c = (_value(flat, p, f"{tname}.{q}") for q in ("r", "k", "c"))
        f_d = f_grasp[tname]
        if not f_d > 0:
            raise CosimError(f"{problem.source}: component '{tname}' (SoftTip): the law balances a normal force "
                             f"{f_d:.3g} N <= 0 at the initial pose: no grasp force to tune the contact to")
        dx_d = (f_d / k) ** (1.0 / expo)
        if tip.contact == "coulomb":
            mu = _value(flat, p, f"{tname}.mu_s")
        else:
            mu = float(limit) if isinstance(limit, (int, float)) else 1.0
        radius = r - dx_d * (1.0 - 1.0 / expo)
        if not radius > 0:
            raise CosimError(f"{problem.source}: component '{tname}' (SoftTip): deformation {dx_d:.3g} m at the grasp "
                             f"force f_d = {f_d:g} N exceeds the radius r = {r:g} m")
        contacts.append(TipContact(tname, fa.component, int(fb.name[-1]), r, radius, f_d, dx_d,
                                   expo * k * dx_d ** (expo - 1), c * dx_d, mu))
    contacts.sort(key=lambda t: t.face)
    n_sub = max(1, math.ceil(h / max_step * (1 - 1e-12)))
    dt = h / n_sub
    g = _value(flat, p, f"{oname}.g")
    for fname in fingers:
        if abs(_value(flat, p, f"{fname}.g") - g) > 1e-12 * max(1.0, g):
            raise CosimError(f"{problem.source}: component '{fname}' (PlanarFinger): g differs from {oname}'s; "
                             "MuJoCo has one gravity")
    th0 = _value(flat, p, f"{oname}.theta0")
    angles = (math.pi - th0, th0)
    plant = MujocoPlant("", {n: f.n for n, f in fingers.items()}, contacts, oname, angles, list(flat.x_names),
                        np.asarray(x0, dtype=float), dt, n_sub, float(h))
    plant.xml = _xml(problem, flat, p, fingers, obj, oname, contacts, angles, g, dt)
    _tune(plant)
    plant.xml = _xml(problem, flat, p, fingers, obj, oname, contacts, angles, g, dt)
    return plant


def _xml(problem, flat, p, fingers, obj, oname, contacts, angles, g, dt) -> str:
    v = lambda n: _value(flat, p, n)
    lines = [f"<mujoco model={quoteattr(problem.name + '_mujoco')}>",
             '  <compiler angle="radian" autolimits="true" boundmass="0" boundinertia="0"/>',
             f'  <option timestep="{dt:.17g}" gravity="0 {g:.17g} 0" integrator="implicitfast" cone="elliptic" '
             f'impratio="{IMPRATIO:g}" jacobian="dense"/>',
             "  <worldbody>"]
    on_finger = {t.finger: t for t in contacts}
    for fname, fg in fingers.items():
        hand = fg.geometry.handedness
        axis = f"0 0 {-hand}"
        n = fg.n
        base = (v(f"{fname}.base[1]"), v(f"{fname}.base[2]"))
        indent = "    "
        for j in range(1, n + 1):
            l, m, I, c = (v(f"{fname}.{q}[{j}]") for q in ("lengths", "masses", "inertias", "com"))
            pos = _fmt(base[0], base[1], 0) if j == 1 else _fmt(0, v(f"{fname}.lengths[{j - 1}]"), 0)
            lines += [f'{indent}<body name="{fname}.link{j}" pos="{pos}">',
                      f'{indent}  <joint name="{fname}.q[{j}]" type="hinge" axis="{axis}"/>',
                      f'{indent}  <inertial pos="{_fmt(0, c * l, 0)}" mass="{m:.17g}" diaginertia="{_fmt(I, I, I)}"/>']
            if j == n and fname in on_finger:
                t = on_finger[fname]
                lines.append(f'{indent}  <geom name="{t.tip}" type="sphere" size="{t.radius:.17g}" pos="{_fmt(0, l, 0)}" '
                             'contype="0" conaffinity="0" mass="0"/>')
            indent += "  "
        for j in range(n, 0, -1):
            indent = indent[:-2]
            lines.append(f"{indent}</body>")
    M, I = v(f"{oname}.M"), v(f"{oname}.I")
    lines += [f'    <body name="{oname}">',
              f'      <joint name="{oname}.x[1]" type="slide" axis="1 0 0"/>',
              f'      <joint name="{oname}.x[2]" type="slide" axis="0 1 0"/>',
              f'      <joint name="{oname}.theta" type="hinge" axis="0 0 -1"/>',
              f'      <inertial pos="0 0 0" mass="{M:.17g}" diaginertia="{_fmt(I, I, I)}"/>']
    for t in contacts:
        l = v(f"{oname}.l{t.face}")
        extent = v(obj.face_extent(f"surface{t.face}")[0].name)       # h, or h1 / h2
        phi = angles[t.face - 1]
        centre = (0.5 * l * math.cos(phi), -0.5 * l * math.sin(phi))      # (l/2) r_X(phi)
        depth = 4 * max(c.r for c in contacts)
        lines.append(f'      <geom name="{oname}.face{t.face}" type="box" size="{_fmt(0.5 * l, 0.5 * extent, depth)}" '
                     f'pos="{_fmt(centre[0], centre[1], 0)}" euler="0 0 {-phi:.17g}" contype="0" conaffinity="0" '
                     'mass="0"/>')
    lines += ["    </body>", "  </worldbody>", "  <contact>"]
    for t in contacts:
        d = IMPEDANCE
        lines.append(f'    <pair name="{t.tip}" geom1="{t.tip}" geom2="{oname}.face{t.face}" condim="3" '
                     f'friction="{_fmt(t.mu, t.mu, 0, 0, 0)}" solref="{_fmt(*t.solref)}" '
                     f'solreffriction="{_fmt(*t.solreffriction)}" solimp="{_fmt(d, d, 0.001, 0.5, 2)}"/>')
    lines += ["  </contact>", "  <actuator>"]
    for fname, fg in fingers.items():
        lines += [f'    <motor name="{fname}.u[{j}]" joint="{fname}.q[{j}]" gear="1"/>' for j in range(1, fg.n + 1)]
    lines += ["  </actuator>", "</mujoco>"]
    return "\n".join(lines) + "\n"


def _tune(plant: MujocoPlant):
    """solref / solreffriction of each pair from the model's own regulariser R of its normal row: the
    static stiffness k imp / R = k_lin and the damping b (1 - imp) / R = c_lin (module docstring)."""
    mujoco = _mujoco()
    for t in plant.tips:
        t.solref, t.solreffriction = (-1.0, -1.0), (-1.0, -1.0)
    model = mujoco.MjModel.from_xml_string(plant.xml)
    data = mujoco.MjData(model)
    d = IMPEDANCE
    for t in plant.tips:
        # R = (1 - d) / d diagApprox does not depend on the pose (diagApprox: the bodies' weights at qpos0)
        R = _normal_R(model, data, plant, t)
        stiffness = t.k_lin * R / d          # k: aref = -b v - k d r, static force k d r / R
        damping = t.c_lin * R / (1 - d)
        t.solref = (-stiffness * d * d, -damping * d)          # direct form: k = -solref[0] / dmax^2, b = -solref[1] / dmax
        b_f = FRICTION_RATE
        t.solreffriction = (-1.0, -b_f * d)


def _normal_R(model, data, plant, tip) -> float:
    """R of the pair's normal row, the tip pressed dx_d into its face (data is left in that state)."""
    mujoco = _mujoco()
    set_state(model, data, plant, plant.x0)
    # press this tip into its face by a small penetration along the face normal (move the object)
    phi = plant.face_angle0[tip.face - 1]
    th = data.qpos[model.joint(f"{plant.object}.theta").qposadr[0]]
    n = np.array([math.cos(phi + th), -math.sin(phi + th)])
    for k, name in enumerate(("x[1]", "x[2]")):
        data.qpos[model.joint(f"{plant.object}.{name}").qposadr[0]] += n[k] * tip.dx_d
    mujoco.mj_forward(model, data)
    g1, g2 = model.geom(tip.tip).id, model.geom(f"{plant.object}.face{tip.face}").id
    for i in range(data.ncon):
        con = data.contact[i]
        if {con.geom1, con.geom2} == {g1, g2} and con.efc_address >= 0:
            return float(data.efc_R[con.efc_address])
    raise CosimError(f"MuJoCo plant: could not place {tip.tip} on its face to read the contact's regulariser "
                     f"(pair {tip.tip!r})")


def joint_addresses(model, plant: MujocoPlant) -> tuple[dict, dict]:
    """Our state name -> index into qpos, and -> index into qvel (positions and their velocities)."""
    pos, vel = {}, {}
    for fname, n in plant.fingers.items():
        for j in range(1, n + 1):
            jt = model.joint(f"{fname}.q[{j}]")
            pos[f"{fname}.q[{j}]"], vel[f"{fname}.qd[{j}]"] = int(jt.qposadr[0]), int(jt.dofadr[0])
    o = plant.object
    for q, w in (("x[1]", "v[1]"), ("x[2]", "v[2]"), ("theta", "w")):
        jt = model.joint(f"{o}.{q}")
        pos[f"{o}.{q}"], vel[f"{o}.{w}"] = int(jt.qposadr[0]), int(jt.dofadr[0])
    return pos, vel


def set_state(model, data, plant: MujocoPlant, x: np.ndarray):
    """qpos, qvel from our state vector x (names plant.x_names)."""
    pos, vel = joint_addresses(model, plant)
    for k, n in enumerate(plant.x_names):
        if n in pos:
            data.qpos[pos[n]] = x[k]
        elif n in vel:
            data.qvel[vel[n]] = x[k]


class MujocoSlave(Slave):
    """A problem's plant simulated by MuJoCo (see the module docstring), under the controller FMU's names.

    problem          the Problem whose plant this is (a 2-D pinch: two PlanarFinger, two SoftTip, a RigidObject2D)
    h                the communication step [s] the master will use (MuJoCo steps h / substeps)
    max_step         longest MuJoCo step [s] (default 5e-5)
    linearise_at     "f_d" (default) or "grasp": where the tips' law is linearised (module docstring)
    start            our plant state to start from (default: the scenario's consistent initial state)
    on_contact_loss  "stop" (ContactLost at the first communication point after a tip first touched where its
                     pair has no contact force) or "continue"; default: the scenario's setting

    Inputs: <finger>.u[k] [N.m]. Outputs: our plant's states (the names of cosim.PlantSlave's) and
    tipK.f, tipK.lambda [N] (MuJoCo's contact forces on finger K, normal and along the face's tangent) and
    tipK.slip [m/s] (the tip's velocity against the face's at MuJoCo's contact point, along the tangent).
    """

    def __init__(self, problem: Problem, h: float, name: str = "plant", max_step: float = MAX_STEP,
                 on_contact_loss: str | None = None, start: np.ndarray | None = None, linearise_at: str = "f_d"):
        super().__init__(name)
        mujoco = self._mj = _mujoco()
        self.problem = problem
        self.plant = mujoco_plant(problem, h, max_step, linearise_at)
        try:
            self.model = mujoco.MjModel.from_xml_string(self.plant.xml)
        except ValueError as err:
            raise CosimError(f"{problem.source}: MuJoCo refuses the generated model: {err}") from None
        self.data = mujoco.MjData(self.model)
        self.start = self.plant.x0 if start is None else np.asarray(start, dtype=float)
        self.max_step = float(max_step)
        self.on_contact_loss = on_contact_loss or problem.on_contact_loss
        if self.on_contact_loss not in ("stop", "continue"):
            raise CosimError(f"on_contact_loss: expected 'stop' or 'continue', got {self.on_contact_loss!r}")
        m = self.model
        self._inputs = [m.actuator(i).name for i in range(m.nu)]
        self._input_index = {n: i for i, n in enumerate(self._inputs)}
        forces = [f"{t.tip}.{q}" for t in self.plant.tips for q in MEASURED]
        self._outputs = list(self.plant.x_names) + forces
        self._pos, self._vel = joint_addresses(m, self.plant)
        names = self.plant.x_names
        self._x_pos = np.array([k for k, n in enumerate(names) if n in self._pos], dtype=int)
        self._qpos_adr = np.array([self._pos[names[k]] for k in self._x_pos], dtype=int)
        self._x_vel = np.array([k for k, n in enumerate(names) if n in self._vel], dtype=int)
        self._dof_adr = np.array([self._vel[names[k]] for k in self._x_vel], dtype=int)
        self._plans: dict = {}
        self._geoms = [(m.geom(t.tip).id, m.geom(f"{self.plant.object}.face{t.face}").id) for t in self.plant.tips]
        self._touched = [False] * len(self.plant.tips)
        self._forces = np.zeros(len(forces))
        self._theta_adr = self._pos[f"{self.plant.object}.theta"]
        self._face0 = [self.plant.face_angle0[t.face - 1] for t in self.plant.tips]
        self._pair_index = {(int(a), int(b)): i for i, (a, b) in enumerate(self._geoms)}
        self.t = float("nan")
        self.contact_note = ""

    @property
    def h(self) -> float:
        return self.plant.h

    def setup(self, t0: float):
        mj, m, d = self._mj, self.model, self.data
        mj.mj_resetData(m, d)
        set_state(m, d, self.plant, self.start)
        d.time = float(t0)
        mj.mj_forward(m, d)
        self.t = float(t0)
        self._touched = [False] * len(self.plant.tips)
        self.contact_note = ""
        self._read_forces()

    def set(self, values: Mapping[str, float]):
        for k, v in self._checked_inputs(values, self._input_index):
            self.data.ctrl[k] = v

    def get(self, names: Sequence[str]) -> np.ndarray:
        key = tuple(names)
        rows = self._plans.get(key)
        if rows is None:
            self._check_names(names, self._outputs, "output")
            index = {n: k for k, n in enumerate(self._outputs)}
            rows = self._plans[key] = np.array([index[n] for n in names], dtype=int)
        return np.concatenate([self.state(), self._forces])[rows]

    def feedthrough(self) -> dict[str, set[str]]:
        """MuJoCo's state integrates the torques; the contact forces are those of the last step."""
        return {o: set() for o in self._outputs}

    def state(self) -> np.ndarray:
        """Our plant's state vector (plant.x_names) from MuJoCo's qpos, qvel (discrete tip states 0)."""
        d = self.data
        x = np.zeros(len(self.plant.x_names))
        x[self._x_pos] = d.qpos[self._qpos_adr]
        x[self._x_vel] = d.qvel[self._dof_adr]
        return x

    def do_step(self, t: float, h: float):
        self._check_step_start(t)
        mj, m, d = self._mj, self.model, self.data
        if abs(h - self.plant.h) <= 1e-6 * self.plant.h:
            n, m.opt.timestep = self.plant.substeps, self.plant.timestep
        else:                           # the master's last, shorter step (or another h): the same rule
            n = max(1, math.ceil(h / self.max_step * (1 - 1e-9)))
            m.opt.timestep = h / n
        mj.mj_step(m, d, n)
        mj.mj_forward(m, d)             # contacts and their forces at the step's end (torques of the step)
        # a sum is finite unless a term is not (or it overflows: then the exact test decides)
        if not math.isfinite(float(d.qpos.sum() + d.qvel.sum())) and \
                not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            raise SlaveError(f"{self.name}: MuJoCo's state is not finite at t = {t + h:.6g} s")
        self.t = t + h
        self._read_forces()
        for i, t_ in enumerate(self.plant.tips):
            f = self._forces[len(MEASURED) * i]
            if f > 0:
                self._touched[i] = True
            elif self._touched[i]:
                note = f"contact lost at t = {self.t:.6g} s ({t_.tip}.f = {f:.3e})"   # PlantSlave's words
                if self.on_contact_loss == "stop":
                    raise ContactLost(f"{self.name}: {note}")
                self.contact_note = self.contact_note or note + ", run continued as asked"

    def _read_forces(self):
        """tipK.f, tipK.lambda: MuJoCo's contact force (efc_force of the pair's rows, in the contact frame:
        what mj_contactForce returns for an elliptic cone), on finger K = -(force of geom1, the tip, on
        geom2), along the face's normal n and tangent t; tipK.slip: the tip's material point at MuJoCo's
        contact point against the face's, along t (efc_vel: the relative velocity of geom2 against geom1
        in the contact frame, sign turned). Of the state MuJoCo holds (mj_forward after the step)."""
        d, k_of, out = self.data, len(MEASURED), self._forces
        out[:] = 0.0
        n_con = d.ncon
        if not n_con:
            return
        c = d.contact                   # plain Python over the few contacts: numpy's per-call cost dominates
        pairs = list(zip(c.geom1[:n_con].tolist(), c.geom2[:n_con].tolist(), c.efc_address[:n_con].tolist()))
        th = float(d.qpos[self._theta_adr])
        frames, force, vel = None, None, None
        for j, (a, b, e) in enumerate(pairs):
            i = self._pair_index.get((a, b))
            if i is None or e < 0:
                continue
            if frames is None:
                frames, force, vel = c.frame[:n_con], d.efc_force, d.efc_vel
            # rows of the frame: normal (geom1 -> geom2), tangents; forces and velocities in that frame
            (n0, n1, _, t0, t1, _, s0, s1, _), (fn, f1, f2), (vn, v1, v2) = \
                frames[j].tolist(), force[e: e + 3].tolist(), vel[e: e + 3].tolist()
            Fx, Fy = -(n0 * fn + t0 * f1 + s0 * f2), -(n1 * fn + t1 * f1 + s1 * f2)   # on the tip, world
            vx, vy = -(n0 * vn + t0 * v1 + s0 * v2), -(n1 * vn + t1 * v1 + s1 * v2)   # tip against face
            phi = self._face0[i] + th
            cs, sn = math.cos(phi), math.sin(phi)
            k = k_of * i
            out[k] += Fx * cs - Fy * sn             # . n = r_X(phi)
            out[k + 1] += Fx * sn + Fy * cs         # . t = r_Y(phi)
            out[k + 2] = vx * sn + vy * cs
