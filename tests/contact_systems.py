"""Small test systems for the contact modes: a non-rotating block with a soft tip on a fixed plane
(SoftTip), and the same in space (SoftTip3D); the block may carry a shaker (a mass on a spring
inside it) whose push drives the tip in and out of stick."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from blindgrasp.components import SoftTip, SoftTip3D, System
from blindgrasp.components.component import Component
from blindgrasp.components.frames import r_X, r_Y
from blindgrasp.components.frames3d import planar
from blindgrasp.components.parameters import positive
from blindgrasp.components.ports import Frame2D, Frame3D
from blindgrasp.solver import InitialSpec, Problem, SolverOptions, prepare

G = 9.81


def translating(comp, frame_type, dim, m, g, shaker):
    """A block that translates only: its port `frame`, states x, v (dim each), algebraic a, and
    Newton's law under gravity g along +y -> (frame, x, v, a). shaker (m2, k2, u): a mass m2 inside
    the block that moves along the unit vector u on a spring k2 (states y, yd; algebraic ydd; the
    block feels k2 y u and carries m2's weight across u); without it the block alone."""
    fr = comp.port(frame_type, "frame")
    x = comp.state("x", dim, "m", "position")
    v = comp.state("v", dim, "m/s", "velocity")
    a = comp.algebraic("a", dim, "m/s2", "acceleration")
    comp.der(x, v)
    comp.der(v, a)
    down = ca.DM.zeros(dim)
    down[1] = 1
    m = comp.parameter("m", m, "kg", "mass", positive)
    if shaker is None:
        comp.equation(m * a - m * g * down - fr.f, "Newton")
        comp.energy = 0.5 * m * ca.dot(v, v) - m * g * ca.dot(x, down)
        return fr, x, v, a
    m2, k2, u = shaker
    m2 = comp.parameter("m2", m2, "kg", "shaker mass", positive)
    k2 = comp.parameter("k2", k2, "N/m", "shaker spring", positive)
    u = ca.DM(u)
    y = comp.state("y", 1, "m", "shaker displacement along u")
    yd = comp.state("yd", 1, "m/s", "shaker velocity along u")
    ydd = comp.algebraic("ydd", 1, "m/s2", "shaker acceleration along u")
    comp.der(y, yd)
    comp.der(yd, ydd)
    comp.equation((m + m2) * a + m2 * ydd * u - (m + m2) * g * down - fr.f, "Newton, block and shaker")
    comp.equation(m2 * (ca.dot(a, u) + ydd) - m2 * g * ca.dot(down, u) + k2 * y, "Newton, shaker along u")
    w = v + yd * u
    comp.energy = (0.5 * m * ca.dot(v, v) + 0.5 * m2 * ca.dot(w, w) + 0.5 * k2 * y ** 2
                   - g * ca.dot((m + m2) * x + m2 * y * u, down))
    return fr, x, v, a


class SlidingBlock(Component):
    """A point mass whose orientation a frictionless guide holds fixed (it translates only).
    States x, v (2 each); algebraic a; connector frame (the tip centre); gravity along +y;
    shaker (m2, k2, u): translating()."""

    type_name = "SlidingBlock"

    def __init__(self, name, m, g=G, shaker=None):
        super().__init__(name)
        fr, x, v, a = translating(self, Frame2D, 2, m, g, shaker)
        for var, expr in ((fr.r, x), (fr.phi, 0), (fr.v, v), (fr.w, 0), (fr.a, a), (fr.dw, 0)):
            self.define(var, expr)


class FixedPlane(Component):
    """A fixed plane through the origin; frame X axis (outward normal) r_X(phi)."""

    type_name = "FixedPlane"

    def __init__(self, name, phi):
        super().__init__(name)
        fr = self.port(Frame2D, "frame")
        for var, expr in ((fr.r, ca.DM.zeros(2)), (fr.phi, phi), (fr.v, ca.DM.zeros(2)), (fr.w, 0),
                          (fr.a, ca.DM.zeros(2)), (fr.dw, 0)):
            self.define(var, expr)


def incline(alpha, m=0.1, r=0.01, k=3e5, c=0.0, law="paper", x_along=0.0, v_along=0.0, v_normal=0.0,
            dx0=None, stop_time=0.2, dt=0.001, on_contact_loss="continue", shaker=None, space=False,
            options=None, **contact):
    """The block on a plane inclined by alpha (alpha = 0: a floor), resting at the normal equilibrium
    (or at deformation dx0), displaced x_along and moving v_along along the uphill tangent t and
    v_normal along the outward normal n. shaker (m2, k2, y0): a shaker along t, started at y0.
    space: the same in z = 0 with SlidingBlock3D, SoftTip3D and FixedPlane3D (frames3d.planar);
    options: SolverOptions (default: its defaults). -> Prepared, n, t."""
    phi = math.pi / 2 + alpha                       # r_X(phi) = (-sin a, -cos a) points up off the plane
    n, t = np.array(r_X(phi)).ravel(), np.array(r_Y(phi)).ravel()
    expo = {"paper": 2.0, "hertz": 1.5, "linear": 1.0}[law]
    weight = m + (shaker[0] if shaker else 0.0)
    if dx0 is None:
        dx0 = (weight * G * math.cos(alpha) / k) ** (1 / expo)
    centre = (r - dx0) * n + x_along * t
    vel = v_along * t + v_normal * n
    shake = None if shaker is None else (shaker[0], shaker[1], [*t, 0.0] if space else t)

    def build():
        s = System("incline")
        if space:
            R = np.array(ca.DM(planar(phi)))
            s.add(SlidingBlock3D("blk", m, shaker=shake))
            s.add(SoftTip3D("tip", r=r, k=k, c=c, law=law, **contact))
            s.add(FixedPlane3D("plane", R))
        else:
            s.add(SlidingBlock("blk", m, shaker=shake))
            s.add(SoftTip("tip", r=r, k=k, c=c, law=law, **contact))
            s.add(FixedPlane("plane", phi))
        s.connect("blk.frame", "tip.frame_a")
        s.connect("tip.frame_b", "plane.frame")
        return s

    values = {"blk.x[1]": centre[0], "blk.x[2]": centre[1], "blk.v[1]": vel[0], "blk.v[2]": vel[1]}
    if space:
        values.update({"blk.x[3]": 0.0, "blk.v[3]": 0.0})
    if shaker is not None:
        values.update({"blk.y": shaker[2], "blk.yd": 0.0})
    pr = Problem("incline", build, InitialSpec(values), options or SolverOptions(), stop_time, dt, on_contact_loss)
    return prepare(pr), n, t


# ---------------------------------------------------------------------- the same in space (SoftTip3D)

def axis_rotation(axis_angle) -> np.ndarray:
    """exp(skew(axis_angle)) (Rodrigues)."""
    th = np.linalg.norm(axis_angle)
    k = np.asarray(axis_angle, float) / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * K @ K


class SlidingBlock3D(Component):
    """SlidingBlock in space: translates only (R = I, w = 0) under its weight m g along +y.
    States x, v (3 each); algebraic a; shaker (m2, k2, u): translating()."""

    type_name = "SlidingBlock3D"

    def __init__(self, name, m, g=G, shaker=None):
        super().__init__(name)
        fr, x, v, a = translating(self, Frame3D, 3, m, g, shaker)
        zero = ca.DM.zeros(3)
        for var, expr in ((fr.r, x), (fr.R, ca.DM(np.eye(3).ravel())), (fr.v, v), (fr.w, zero), (fr.a, a),
                          (fr.dw, zero)):
            self.define(var, expr)


class FixedPlane3D(Component):
    """A fixed plane through the origin with axes R (columns: outward normal, t_Y, t_Z)."""

    type_name = "FixedPlane3D"

    def __init__(self, name, R):
        super().__init__(name)
        fr = self.port(Frame3D, "frame")
        zero = ca.DM.zeros(3)
        for var, expr in ((fr.r, zero), (fr.R, ca.DM(np.asarray(R, float).T.ravel())), (fr.v, zero),
                          (fr.w, zero), (fr.a, zero), (fr.dw, zero)):
            self.define(var, expr)


def incline3d(alpha, azimuth=0.6, twist=0.8, m=0.1, r=0.01, k=3e5, stop_time=0.2, dt=0.001, v_down=0.0,
              v_across=0.0, options=None, **contact):
    """The block on a plane tilted by alpha about the horizontal axis (cos azimuth, 0, sin azimuth),
    its tangents t_Y, t_Z turned by `twist` about the normal (the downhill direction lies along
    neither), resting at the normal equilibrium, sliding at v_down downhill and v_across along the
    horizontal n x downhill; options: SolverOptions (default: its defaults).
    -> (Prepared, R: the plane's axes (n, t_Y, t_Z) as columns, the downhill unit vector in space)."""
    floor = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])   # n = -y (up), t_Y = +x, t_Z = +z
    R = axis_rotation(alpha * np.array([math.cos(azimuth), 0.0, math.sin(azimuth)])) @ floor \
        @ axis_rotation([twist, 0.0, 0.0])
    n = R[:, 0]
    down = np.array([0.0, 1.0, 0.0]) - n[1] * n          # gravity's part along the plane
    down /= np.linalg.norm(down)
    dx0 = (m * G * math.cos(alpha) / k) ** 0.5
    centre, vel = (r - dx0) * n, v_down * down + v_across * np.cross(n, down)

    def build():
        s = System("incline3d")
        s.add(SlidingBlock3D("blk", m))
        s.add(SoftTip3D("tip", r=r, k=k, c=0.0, **contact))
        s.add(FixedPlane3D("plane", R))
        s.connect("blk.frame", "tip.frame_a")
        s.connect("tip.frame_b", "plane.frame")
        return s

    values = {f"blk.{q}[{j + 1}]": val[j] for q, val in (("x", centre), ("v", vel)) for j in range(3)}
    pr = Problem("incline3d", build, InitialSpec(values), options or SolverOptions(), stop_time, dt, "continue")
    return prepare(pr), R, down


def bisect(prepared, result, k, indicator, tol=1e-13, past=None):
    """Independent location: from sample k, a plain time-scaled IDAS run of the same DAE (modes as
    at sample k), bisected on `indicator` (an observed name, or an expression of the flattened
    system's x, z, p) until the bracket is below tol. The bracket starts at [t_k, t_k + dt], doubled
    until the sign changes; past (a time): at [t_k, past] instead, for a mode that cannot be
    continued far beyond its end (a 3-D slip past its stop, soft_tip3d._heading)."""
    flat = prepared.flat
    T = ca.SX.sym("T")
    dae = {"x": flat.x, "z": flat.z, "p": ca.vertcat(flat.p, T), "ode": T * flat.ode, "alg": flat.alg}
    F = ca.integrator("bisect", "idas", dae, 0.0, 1.0, {"abstol": 1e-12, "reltol": 1e-10, "calc_ic": True,
                                                         "abstolv": [1e-12] * flat.x.numel() + [1e-8] * flat.z.numel()})
    g = flat.function("g", [flat.expr(indicator) if isinstance(indicator, str) else indicator])
    x0 = np.array([result[n][k] for n in flat.x_names])
    z0 = np.array([result[n][k] for n in flat.z_names])
    p = result.p

    def value(tau):
        s = F(x0=x0, z0=z0, p=np.r_[p, tau])
        return float(g(s["xf"], s["zf"], p))

    lo, hi = 0.0, result.time[1] - result.time[0] if past is None else past - result.time[k]
    while value(hi) * value(lo) > 0:
        hi *= 2
    s_lo = np.sign(value(lo))
    while hi - lo > tol:
        mid = (lo + hi) / 2
        if np.sign(value(mid)) == s_lo:
            lo = mid
        else:
            hi = mid
    return result.time[k] + hi
