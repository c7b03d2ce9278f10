"""Small test systems for the contact modes: a non-rotating block with a soft tip on a fixed plane."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from blindgrasp.components import SoftTip, System
from blindgrasp.components.component import Component
from blindgrasp.components.frames import r_X, r_Y
from blindgrasp.components.parameters import positive
from blindgrasp.components.ports import Frame2D
from blindgrasp.solver import InitialSpec, Problem, SolverOptions, prepare

G = 9.81


class SlidingBlock(Component):
    """A point mass whose orientation a frictionless guide holds fixed (it translates only).
    States x, v (2 each); algebraic a; connector frame (the tip centre); gravity along +y."""

    type_name = "SlidingBlock"

    def __init__(self, name, m, g=G):
        super().__init__(name)
        m = self.parameter("m", m, "kg", "mass", positive)
        fr = self.port(Frame2D, "frame")
        x = self.state("x", 2, "m", "position")
        v = self.state("v", 2, "m/s", "velocity")
        a = self.algebraic("a", 2, "m/s2", "acceleration")
        self.der(x, v)
        self.der(v, a)
        for var, expr in ((fr.r, x), (fr.phi, 0), (fr.v, v), (fr.w, 0), (fr.a, a), (fr.dw, 0)):
            self.define(var, expr)
        self.equation(m * a - m * g * ca.vertcat(0, 1) - fr.f, "Newton")
        self.energy = 0.5 * m * ca.dot(v, v) - m * g * x[1]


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
            dx0=None, stop_time=0.2, dt=0.001, on_contact_loss="continue", **contact):
    """The block on a plane inclined by alpha (alpha = 0: a floor), resting at the normal equilibrium
    (or at deformation dx0), displaced x_along and moving v_along along the uphill tangent t and
    v_normal along the outward normal n. -> Prepared."""
    phi = math.pi / 2 + alpha                       # r_X(phi) = (-sin a, -cos a) points up off the plane
    n, t = np.array(r_X(phi)).ravel(), np.array(r_Y(phi)).ravel()
    expo = {"paper": 2.0, "hertz": 1.5, "linear": 1.0}[law]
    if dx0 is None:
        dx0 = (m * G * math.cos(alpha) / k) ** (1 / expo)
    centre = (r - dx0) * n + x_along * t
    vel = v_along * t + v_normal * n

    def build():
        s = System("incline")
        s.add(SlidingBlock("blk", m))
        s.add(SoftTip("tip", r=r, k=k, c=c, law=law, **contact))
        s.add(FixedPlane("plane", phi))
        s.connect("blk.frame", "tip.frame_a")
        s.connect("tip.frame_b", "plane.frame")
        return s

    values = {"blk.x[1]": centre[0], "blk.x[2]": centre[1], "blk.v[1]": vel[0], "blk.v[2]": vel[1]}
    pr = Problem("incline", build, InitialSpec(values), SolverOptions(), stop_time, dt, on_contact_loss)
    return prepare(pr), n, t


def bisect(prepared, result, k, indicator, tol=1e-13):
    """Independent location: from sample k, a plain time-scaled IDAS run of the same DAE (modes as
    at sample k), bisected on `indicator` (an observed name, or an expression of the flattened
    system's x, z, p) until the bracket is below tol."""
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

    lo, hi = 0.0, result.time[1] - result.time[0]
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
