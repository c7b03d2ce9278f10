"""What every soft-tip contact shares (SoftTip in 2-D, SoftTip3D): the normal force laws (eqs. 9-10),
the faces' edges, and the hybrid separation / re-contact / off-the-face (and Coulomb stick / slip)
modes of docs/contact-modes.md."""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from .errors import ModelError
from .frames import moment, omega, r_X, r_Y
from .parameters import non_negative, positive

LAWS = {"paper": (2.0, "N/m2"), "hertz": (1.5, "N/m1.5"), "linear": (1.0, "N/m")}   # exponent, unit of k
CONTACTS = ("rolling", "coulomb")
MODE_CODES = {"rolling": 0, "stick": 1, "slip": 2, "separated": 3}   # the column tipK.mode
_ZERO = 1e-12          # |dx| [m] below which a tip counts as just touching at t = 0
_SLIDING = 1e-9        # |slip| [m/s] above which initial velocities slide (the rolling invariant's tolerance)
_GRIP = 1e-12          # [N] the cone |lambda| <= mu_s f + _GRIP: at f = 0 a round-off lambda still sticks


def check_law(where: str, law: str):
    """ModelError naming the tip unless `law` is one of LAWS."""
    if law not in LAWS:
        raise ModelError(f"{where}: parameter 'law' = {law!r}: expected one of {', '.join(LAWS)}")


def check_contact(where: str, contact: str, mu_s, mu_k):
    """ModelError naming the tip unless `contact` is one of CONTACTS, with mu_s given for coulomb only."""
    if contact not in CONTACTS:
        raise ModelError(f"{where}: parameter 'contact' = {contact!r}: expected one of {', '.join(CONTACTS)}")
    if contact == "rolling" and (mu_s is not None or mu_k is not None):
        raise ModelError(f"{where}: parameters 'mu_s', 'mu_k' apply to contact: coulomb only "
                         "(rolling is the paper's no-slip contact)")
    if contact == "coulomb" and mu_s is None:
        raise ModelError(f"{where}: contact: coulomb needs parameter 'mu_s' (static friction coefficient)")


def normal_force(k, c, expo, dx, dxd, off):
    """(touching, elastic, f) of eqs. 9-10: f = max(0, k dx^n + c dx dx') while dx > 0 on the face,
    else 0 (off = 1: the tip has left the face over its edge, nothing to press on).
    The max: a viscous contact pushes, it never pulls."""
    touching = ca.logic_and(dx > 0, off < 0.5)
    dxp = ca.fmax(dx, 0)
    elastic = k * dxp ** expo
    f = ca.if_else(touching, ca.fmax(elastic + c * dxp * dxd, 0), 0)   # dx <= 0 whenever separated
    return touching, elastic, f


def stored_energy(k, expo, dx, touching):
    """The tip's elastic energy k dx^(n+1)/(n+1) while touching (the integral of k dx^n), else 0."""
    return ca.if_else(touching, k * ca.fmax(dx, 0) ** (expo + 1) / (expo + 1), 0)


@dataclass
class OnPlane:
    """The kinematics of a hemisphere of radius r (centre frame_a) on a flat surface (frame_b's origin
    on it, its X axis r_X(phi_b) the outward normal n, t = r_Y(phi_b)): SoftTip's and RigidTip's.
      rho = (r_a - r_b) . n, dx = r - rho (eq. 1), dxd = dx', the contact point c = r_a - rho n (eq. 2),
      the slip velocity s = [v_a + w_a OMEGA(c - r_a) - v_b - w_b OMEGA(c - r_b)] . t (rolling: s = 0)
    and rate(e), d/dt of an expression of the frames' positions and velocities."""

    a: object
    b: object
    r: ca.SX

    def __post_init__(self):
        a, b = self.a, self.b
        self.pos = ca.vertcat(a.position, b.position)
        self.vel = ca.vertcat(a.velocity, b.velocity)
        self.acc = ca.vertcat(a.acceleration, b.acceleration)
        self.n, self.t = r_X(b.phi), r_Y(b.phi)
        self.rho = ca.dot(a.r - b.r, self.n)
        self.dx = self.r - self.rho
        self.dxd = -self.rate(self.rho)
        self.cp = a.r - self.rho * self.n
        self.slip = ca.dot(a.v + a.w * omega(self.cp - a.r) - b.v - b.w * omega(self.cp - b.r), self.t)

    def rate(self, expr):
        return ca.jtimes(expr, self.pos, self.vel) + ca.jtimes(expr, self.vel, self.acc)

    def press(self, comp, f, lam):
        """The force on the finger F = f n + lambda t at c, the object's -F (comp defines the ports' flows) -> F."""
        a, b, cp = self.a, self.b, self.cp
        F = f * self.n + lam * self.t
        comp.define(a.f, -F)
        comp.define(a.t, -moment(cp - a.r, F))
        comp.define(b.f, F)
        comp.define(b.t, moment(cp - b.r, F))
        return F

    def observe(self, comp, f, F, elastic):
        """SoftTip's observed names (dx, dxd, f, slip, contact, normal, tangent, force, elastic_energy)."""
        for key, expr, unit in (("dx", self.dx, "m"), ("dxd", self.dxd, "m/s"), ("f", f, "N"),
                                ("slip", self.slip, "m/s"), ("contact", self.cp, "m"), ("normal", self.n, "1"),
                                ("tangent", self.t, "1"), ("force", F, "N"), ("elastic_energy", elastic, "J")):
            comp.observe(key, expr, unit)


def face_of(system, path: str):
    """The extent Parameters of the face connected to port `path`: its component's
    face_extent(port name) (RigidObject2D: (h_i,), RigidObject3D: (h, depth)); None if that
    component declares no face (a fixed plane, a free frame: no edges)."""
    for a, b in system.connections:
        for here, there in ((a, b), (b, a)):
            comp = system.components.get(there.component)
            if here.path == path and comp is not None:
                extent = getattr(comp, "face_extent", None)
                return extent(there.name) if extent is not None else None
    return None


def _norm(v) -> float:
    return math.sqrt(sum(x * x for x in v))


def _unit(v, sign=1.0) -> tuple:
    n = _norm(v)
    return tuple(sign * x / n for x in v)


def _shown(v) -> str:
    return f"{v[0]:.3g}" if len(v) == 1 else "(" + ", ".join(f"{x:.3g}" for x in v) + ")"


class ContactModes:
    """The discrete side of a soft tip (mixin of a Component with `contact` = rolling | coulomb and
    observed dx, dxd, f and the tangential force and slip velocity, a scalar in 2-D, two components
    in 3-D; coulomb: parameters mu_s, mu_k): separated when dx reaches 0, touching again when dx
    becomes > 0; a coulomb tip sticks, or slips along a unit direction d of its tangent plane (2-D:
    d = +-1, the sign of the slip; 3-D: a 2-vector along t_Y, t_Z), chosen at the switch into slip;
    off the face (separated for good) when the contact point crosses the face's edge.

    A tip class gives `_tangent(ctx, key)` (key lambda | slip -> a tuple over its tangent axes),
    `_modes(direction)` (the states that say stick (direction None) or slip along direction) and
    `_direction(ctx)` (the d it slips along, None while it sticks).

    Edges. The face's centre is the surface frame's origin (the objects put it at the foot of the
    normal from the mass centre); the face extends extent_k/2 either side of it along each tangent
    axis (2-D: Y along t; 3-D: Y, Z along t_Y, t_Z). The tip learns the extent as a parameter of its
    own, `extent`, bound (Parameter.bind, components/bindings.py) to the parameter the component on
    frame_b names for that face (`face_extent(port)`: object.h, object.h1, object.depth): one symbol
    in the DAE's p, so a sweep of object.h moves the edges, and the parameter table says
    "tip1.extent: bound to object.h". A port variable would do it too, but every Frame2D / Frame3D
    owner (finger tips, free frames) would then have to define an extent it does not have. A tip on a
    surface that names no face (a fixed plane) has no edge: no extent, no indicator (bind)."""

    contact = "rolling"
    _edged = False        # on a face with edges (bind)
    turn_speed = _SLIDING  # [m/s] at s . d = 0 a slip whose part across d is above this still slides

    def _face_states(self):
        """(off_face, edge_energy): the discrete states 'off the face for good' and the deformation
        energy the tip held when it left the face (set by the switch, constant between events).
        The normal force drops to 0 at the edge, so that energy leaves the motion; it stays in the
        tip's account so that W + the dissipated work is continuous across the edge event."""
        off = self.discrete("off_face", "1", "1 once the contact point has left the face over its edge, else 0")
        released = self.discrete("edge_energy", "J", "deformation energy the tip held when it left the face",
                                 integral=False)
        return off, released

    def _edges(self, coords, axes, sep):
        """The face coordinates of the contact point (observed), the tip's extent parameter and the
        edge indicators extent_k/2 - |coord_k| (> 0 on the face; 1 while separated), kept aside
        until bind() finds a face on frame_b."""
        for key, coord in zip(axes, coords):
            self.observe(key, coord, "m")
        size = len(axes) if len(axes) > 1 else None
        what = f"extent of the face it touches along {', '.join(axes)}, about the surface frame's origin"
        extent = self.parameter("extent", [1.0] * len(axes) if size else 1.0, "m", what, positive, size)
        params = self.parameters.pop("extent")
        for par in params:
            par.value = math.nan             # until bind() finds the face in the connections
        margins = [extent[k] / 2 - ca.fabs(coords[k]) for k in range(len(axes))]
        names = ["edge"] if size is None else [f"edge_{a}" for a in axes]
        crossings = [(f"{self.name}.{n}", (1 - sep) * m + sep, f"|{a}| reaches half the face's extent: "
                      "the contact point leaves the face") for n, m, a in zip(names, margins, axes)]
        margin = margins[0] if size is None else ca.fmin(*margins)
        self._edge = (params, crossings, {f"{self.name}.edge_margin": ca.SX(margin)})

    def bind(self, system):
        """extent: bound to the face extent of the component on frame_b; no face, no edge."""
        params, crossings, observed = self._edge
        names = {n for n, _, _ in crossings}
        self.zero_crossings = [z for z in self.zero_crossings if z[0] not in names]
        self.parameters.pop("extent", None)
        for key in observed:
            self.observed.pop(key, None)
        face = face_of(system, f"{self.name}.frame_b")
        self._edged = face is not None and len(face) == len(params)
        if self._edged:
            for par, target in zip(params, face):
                par.bind(target)
            self.parameters["extent"] = params
            self.zero_crossings += crossings
            self.observed.update(observed)
            self.observed_units.update({k: "m" for k in observed})

    def friction_parameters(self, mu_s, mu_k):
        """Declare mu_s, mu_k (mu_k defaults to mu_s), check them -> their symbols."""
        mu_k = mu_s if mu_k is None else mu_k
        mu_s = self.parameter("mu_s", mu_s, "1", "static friction coefficient", non_negative)
        mu_k = self.parameter("mu_k", mu_k, "1", "kinetic friction coefficient (<= mu_s)", non_negative)
        self.check_friction(self.value("mu_s"), self.value("mu_k"))
        return mu_s, mu_k

    def check_friction(self, mu_s, mu_k):
        """ModelError naming this tip unless 0 <= mu_k <= mu_s (checked again at every run's start)."""
        if not 0 <= mu_k <= mu_s:
            raise ModelError(f"component '{self.name}' ({self.type_name}): parameter 'mu_k' = {mu_k!r} must lie "
                             f"in [0, mu_s] (mu_s = {mu_s!r}): kinetic friction cannot exceed static friction")

    def mode_name(self, ctx) -> str:
        """rolling | stick | slip | separated, from the discrete states."""
        if ctx.discrete("separated") > 0.5:
            return "separated"
        if self.contact == "rolling":
            return "rolling"
        return "stick" if self._direction(ctx) is None else "slip"

    def _free(self) -> dict:
        """The discrete states of a separated tip."""
        return {"separated": 1} if self.contact == "rolling" else {"separated": 1, **self._modes(None)}

    def _slip(self, direction, why):
        return {"separated": 0, **self._modes(direction)}, why

    def _off_face(self, ctx, why):
        """Off the face for good: free, with the deformation energy it held kept in its account."""
        return {**self._free(), "off_face": 1, "edge_energy": ctx.value("elastic_energy")}, why

    def _sliding(self, ctx):
        """A coulomb tip's slip velocity in contact (a tuple), if it slides (|s| > _SLIDING); else None."""
        if self.contact != "coulomb":
            return None
        v = self._tangent(ctx.trial({"separated": 0, **self._modes(None)}), "slip")
        return v if _norm(v) > _SLIDING else None

    def _tangential(self, ctx, why_stick):
        """Stick if the constraint's force is inside the static cone, else slip against it (along
        -lambda/|lambda|: the direction the constraint force held the tip against)."""
        if self.contact == "rolling":
            return {"separated": 0}, why_stick
        stick = ctx.trial({"separated": 0, **self._modes(None)})
        lam, f, mu_s = self._tangent(stick, "lambda"), stick.value("f"), ctx.param("mu_s")
        if _norm(lam) <= mu_s * f + _GRIP:
            return {"separated": 0, **self._modes(None)}, why_stick
        return self._slip(self._onset(ctx, _unit(lam, -1.0)), f"sticking would need |lambda| = {_norm(lam):.3g} "
                                                               f"N > mu_s f = {mu_s * f:.3g} N")

    def _onset(self, ctx, direction):
        """The slip direction d to set where a slip starts from stick along `direction`
        (-lambda/|lambda|): that direction itself (2-D; SoftTip3D adjusts it)."""
        return direction

    def _turned(self, ctx, d):
        """At s . d = 0 in slip: the slip velocity if it has turned across d and still slides
        (its component across d above turn_speed), else None. Never in 2-D (there s is along d)."""
        v = self._tangent(ctx, "slip")
        along = sum(a * b for a, b in zip(v, d))
        across = [a - along * b for a, b in zip(v, d)]
        return v if _norm(across) > self.turn_speed else None

    def _starts_on_face(self, ctx):
        """ModelError if the contact point starts beyond its face's edge (a tip touching at t = 0)."""
        if self._edged and ctx.value("edge_margin") < 0:
            raise ModelError(f"component '{self.name}' ({self.type_name}): the contact point starts off its face, "
                             f"{-ctx.value('edge_margin') * 1e3:.4g} mm beyond the edge (the face extends "
                             f"extent/2 either side of the surface frame's origin, extent bound to "
                             f"{', '.join(p.binding for p in self._edge[0])}): start the tip on the face")

    def initial_modes(self, ctx):
        """Mode at t = 0: separated if dx < 0 (or 0 and opening); a coulomb tip slides if its initial
        velocities slide, sticks if the rolling constraint's force is inside the cone, else slips."""
        if self.contact == "coulomb":
            self.check_friction(ctx.param("mu_s"), ctx.param("mu_k"))
        dx, dxd = ctx.value("dx"), ctx.value("dxd")
        if dx < -_ZERO or (dx <= _ZERO and dxd < 0):
            return self._free(), "dx <= 0 and not approaching: the tip starts off the surface"
        self._starts_on_face(ctx)
        v = self._sliding(ctx)
        if v is not None:
            return self._slip(_unit(v), f"the initial velocities slide (slip velocity {_shown(v)} m/s)")
        return self._tangential(ctx, "in contact; the rolling constraint's force is inside the friction cone"
                                if self.contact == "coulomb" else "in contact, rolling (the paper's model)")

    def switch(self, event, ctx):
        """The next mode at a located crossing of `contact` (dx = 0), `friction` (the cone, or
        s . d = 0 in slip) or `edge` (the contact point leaves the face)."""
        if event.startswith("edge"):
            axis = event.partition("_")[2] or "Y"
            verb = "slid" if self.mode_name(ctx) == "slip" else "rolled"
            return self._off_face(ctx, f"{verb} off the face: the contact point reached the face's edge at "
                                  f"{axis} = {ctx.value(axis) * 1e3:+.6g} mm with f = {ctx.value('f'):.3g} N; "
                                  "free for the rest of the run")
        if event == "contact":
            if ctx.discrete("separated") < 0.5:
                return self._free(), "dx reached 0: the tip left the surface"
            if self._edged and ctx.value("edge_margin") < 0:
                return self._off_face(ctx, f"dx became > 0 {-ctx.value('edge_margin') * 1e3:.4g} mm beyond the "
                                      "face's edge: no face to touch there; free for the rest of the run")
            v = self._sliding(ctx)
            if v is not None:
                return self._slip(_unit(v), f"dx became > 0: the tip touched the surface again, sliding at "
                                            f"{_shown(v)} m/s")
            mode, why = self._tangential(ctx, "dx became > 0: the tip touched the surface again")
            return mode, why if why.startswith("dx") else f"dx became > 0: the tip touched again; {why}"
        if event == "friction":
            d = self._direction(ctx)
            if d is None:
                lam = self._tangent(ctx, "lambda")
                return self._slip(self._onset(ctx, _unit(lam, -1.0)), f"|lambda| reached mu_s f = {_norm(lam):.3g} "
                                                                       "N: the static friction limit")
            v = self._turned(ctx, d)
            if v is not None:
                return self._slip(_unit(v), f"the slip velocity {_shown(v)} m/s turned across the slip "
                                            f"direction {_shown(d)}: slipping on, d re-anchored along it")
            mode, why = self._tangential(ctx, "the slip velocity reached 0 with |lambda| <= mu_s f")
            return mode, why if why.startswith("the slip") else f"the slip velocity reached 0 but {why}"
        raise ModelError(f"component '{self.name}': unknown event {event!r}")
