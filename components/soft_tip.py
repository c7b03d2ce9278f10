"""SoftTip: the lumped visco-elastic contact of a soft hemispherical finger tip on a flat surface."""
from __future__ import annotations

import casadi as ca

from .component import Component
from .contact import (_GRIP, _SLIDING, _ZERO, CONTACTS, LAWS, MODE_CODES, ContactModes, OnPlane, check_contact,
                      check_law, normal_force, stored_energy)
from .errors import ModelError
from .parameters import non_negative, positive
from .ports import Frame2D

__all__ = ["CONTACTS", "LAWS", "MODE_CODES", "SoftTip"]


class SoftTip(ContactModes, Component):
    """Soft hemisphere (centre frame_a) pressed on a flat surface (frame_b): a hybrid contact.

    frame_b's origin lies on the surface and its X axis r_X(phi_b) is the outward normal n.
      distance of the centre from the surface  rho = (r_a - r_b) . n
      deformation (eq. 1)                      dx = r - rho
      normal force (eqs. 9-10)                 f = max(0, k dx^n + xi(dx) dx'), xi = c dx, f = 0 for dx <= 0
                                               n = 2 (law: paper, the default), 1.5 (hertz), 1 (linear);
                                               the max: a viscous contact pushes, it never pulls
      contact point (eq. 2)                    c = r_a - rho n
      slip velocity                            s = [v_a + w_a OMEGA(c - r_a) - v_b - w_b OMEGA(c - r_b)] . t,
                                               t = r_Y(phi_b): the tip's material point at c against the
                                               surface's (rolling, eqs. 5-7, is s = 0)
    The force on the finger at c is F = f n + lambda t; the object gets -F. The tip stores
    k dx^(n+1)/(n+1) and dissipates (f - k dx^n) dx' - lambda s >= 0 (viscous + friction).

    Contact modes (docs/contact-modes.md), switched at zero crossings located by the solver:
      rolling    contact: rolling (default, the paper's): s' + alpha s = 0 (Baumgarte, CSM) in contact;
      stick      contact: coulomb, the same constraint while |lambda| <= mu_s f;
      slip       contact: coulomb, lambda = -mu_k f sign(s) when the constraint would need |lambda| > mu_s f;
                 back to stick when s returns to 0 with |lambda| <= mu_s f, else slip the other way;
      separated  both: when dx reaches 0 the tip is free (f = 0, lambda = 0, no constraint); re-contact
                 when dx becomes > 0 again. Velocities stay continuous at re-contact: the normal force
                 is 0 at dx = 0, so there is no impulse; the tangential mode is chosen afresh.
      off the face  both: when the contact point's face coordinate Y = (c - r_b) . t reaches half the
                 face's extent (an edge of the object's face, ContactModes), or dx becomes > 0 beyond
                 it, the tip is separated for the rest of the run, whatever dx.
    At t = 0 a coulomb tip sticks if the rolling constraint needs |lambda| <= mu_s f, else it slips:
    the paper's start (dx = 0, f = 0, lambda != 0) therefore starts in slip.

    States:     separated [1] (discrete: 0 in contact, 1 free), off_face [1] (discrete: 1 once off the
                face), edge_energy [J] (the deformation energy held when it left the face); coulomb only:
                slip_dir [1] (discrete: 0 stick, +-1 slipping along +-t), slip_distance [m],
                friction_work [J] (>= 0).
    Algebraic:  lambda [N] tangential force on the finger along t.
    Connectors: frame_a (Frame2D, to the finger tip frame), frame_b (Frame2D, to an object surface).
    Parameters: r [m] radius, k [N/m^n] stiffness, c [N.s/m2] viscosity c_Delta,
                alpha [1/s] Baumgarte gain of the rolling constraint; coulomb: mu_s, mu_k [1]
                static and kinetic friction coefficients (0 <= mu_k <= mu_s; mu_k defaults to mu_s);
                extent [m] of the face, bound to the object's (h, or h1 / h2) through frame_b (none on
                a surface without faces: no edge).
    Observed:   dx, dxd, f, slip, contact, normal, tangent, force, mode, friction_ratio, Y [m] the contact
                point along the face from its centre, edge_margin [m] extent/2 - |Y|, elastic_energy [J].
    Structural: law (paper | hertz | linear), contact (rolling | coulomb).
    """

    type_name = "SoftTip"
    structural = ("law", "contact")        # words, not numbers: they change the equations

    def __init__(self, name, r, k, c, alpha=50.0, law="paper", contact="rolling", mu_s=None, mu_k=None):
        super().__init__(name)
        where = f"component '{name}' (SoftTip)"
        check_law(where, law)
        check_contact(where, contact, mu_s, mu_k)
        self.law, self.contact = law, contact
        expo, k_unit = LAWS[law]
        # parameters
        r = self.parameter("r", r, "m", "hemisphere radius", positive)
        k = self.parameter("k", k, k_unit, f"stiffness of the tip material, f = k dx^{expo:g} (eq. 9)", positive)
        c = self.parameter("c", c, "N.s/m2", "viscosity c_Delta, xi = c dx (eq. 10)", non_negative)
        alpha = self.parameter("alpha", alpha, "1/s", "Baumgarte gain of the rolling constraint",
                               non_negative)
        if contact == "coulomb":
            mu_s, mu_k = self.friction_parameters(mu_s, mu_k)
        # ports
        a = self.port(Frame2D, "frame_a", description="tip hemisphere centre (finger side)")
        b = self.port(Frame2D, "frame_b", description="surface frame, X axis = outward normal")
        # variables
        lam = self.algebraic("lambda", 1, "N", "tangential force on the finger along t")
        sep = self.discrete("separated", "1", "1 while the tip is off the surface, else 0")
        off, released = self._face_states()
        if contact == "coulomb":
            sdir = self.discrete("slip_dir", "1", "0 sticking, +1/-1 slipping along +t/-t")
            dist = self.state("slip_distance", 1, "m", "distance slipped along the surface")
            work = self.state("friction_work", 1, "J", "work dissipated by friction")

        # equations
        geo = OnPlane(a, b, r)
        dx, dxd, slip = geo.dx, geo.dxd, geo.slip
        touching, elastic, f = normal_force(k, c, expo, dx, dxd, off)
        self._edges([ca.dot(geo.cp - b.r, geo.t)], ("Y",), sep)
        rolling = geo.rate(slip) + alpha * slip
        if contact == "rolling":
            tangential = rolling
        else:
            sticking = 1 - sdir ** 2
            tangential = sticking * rolling + sdir ** 2 * (lam + mu_k * f * sdir)   # Coulomb in slip
        self.equation((1 - sep) * tangential + sep * lam,
                      "tangential contact: rolling (eqs. 5-7, CSM) / Coulomb slip / free")

        F = geo.press(self, f, lam)
        deformation = stored_energy(k, expo, dx, touching)
        self.energy = deformation + off * released
        friction_power = -lam * slip
        self.dissipation = ca.if_else(touching, (f - elastic) * dxd, 0) + friction_power
        geo.observe(self, f, F, deformation)
        self.monitor("f", f, "contact lost")     # for callers that do not run the events (co-simulation)
        if contact == "rolling":
            self.invariant("slip", slip, "the initial velocities must roll without slip")
            self.observe("mode", 3 * sep, "1")
        else:
            self.der(dist, (1 - sep) * sdir * slip)
            self.der(work, (1 - sep) * friction_power)
            self.observe("mode", (1 - sep) * (1 + sdir ** 2) + 3 * sep, "1")   # MODE_CODES
        self.observe("friction_ratio", ca.if_else(f > 0, ca.fabs(lam) / f, float("nan")), "1")  # friction coefficient needed
        # events
        self.zero_crossing("contact", (1 - off) * (1 - 2 * sep) * dx + off, "dx reaches 0: separation or re-contact")
        if contact == "coulomb":
            self.frequent_events = True
            stick_margin = mu_s * f + _GRIP - ca.fabs(lam)
            self.zero_crossing("friction", (1 - sep) * (sticking * stick_margin + sdir ** 2 * sdir * slip) + sep,
                               "|lambda| reaches mu_s f (stick -> slip), or the slip velocity reaches 0")

    # ContactModes' tangent plane is the line along t here: a slip's direction is slip_dir = +-1
    def _tangent(self, ctx, key):
        return (ctx.value(key),)

    def _modes(self, direction):
        return {"slip_dir": 0 if direction is None else direction[0]}

    def _direction(self, ctx):
        sdir = ctx.discrete("slip_dir")
        return None if sdir == 0 else (sdir,)

    # -- ContactModes' rules as expressions: the plant FMU's discrete-state update, in generated C
    # (fmu/plant.py; the 2-D tip's: slip_dir = +-1). They mirror initial_modes / switch
    # (tests/test_plant_fmu_coulomb.py checks them equal to Hybrid.initial / Hybrid.switch).
    def _rule_keys(self) -> tuple[str, ...]:
        return ("separated", "off_face", "edge_energy") + (("slip_dir",) if self.contact == "coulomb" else ())

    def _select(self, cond, a: dict, b: dict) -> dict:
        return {k: ca.if_else(cond, a[k], b[k]) for k in a}

    def _full(self, ctx, assign: dict) -> dict:
        """Every discrete state (and edge_energy) of the rule: assigned, else as now."""
        return {k: ca.SX(assign[k]) if k in assign else ctx.discrete(k) for k in self._rule_keys()}

    def _tangential_expr(self, ctx) -> dict:
        if self.contact == "rolling":
            return self._full(ctx, {"separated": 0})
        stick = ctx.trial({"separated": 0, "slip_dir": 0})
        lam, f = stick.value("lambda"), stick.value("f")
        holds = ca.fabs(lam) <= ctx.param("mu_s") * f + _GRIP
        return self._full(ctx, {"separated": 0, "slip_dir": ca.if_else(holds, 0, ca.if_else(lam > 0, -1, 1))})

    def _touch_expr(self, ctx) -> dict:
        """Touching (again / at the start): slide if the velocities slide, else _tangential."""
        rest = self._tangential_expr(ctx)
        if self.contact != "coulomb":
            return rest
        v = ctx.trial({"separated": 0, "slip_dir": 0}).value("slip")
        slide = self._full(ctx, {"separated": 0, "slip_dir": ca.if_else(v > 0, 1, -1)})
        return self._select(ca.fabs(v) > _SLIDING, slide, rest)

    def _off_expr(self, ctx) -> dict:
        free = {"separated": 1, "slip_dir": 0} if self.contact == "coulomb" else {"separated": 1}
        return self._full(ctx, {**free, "off_face": 1, "edge_energy": ctx.value("elastic_energy")})

    def switch_expr(self, event, ctx) -> dict:
        """`switch` as expressions of a symbolic context (fmu/plant.py): discrete state (and
        edge_energy) -> its value after the crossing of `event`, without the reasons."""
        free = self._full(ctx, {"separated": 1, "slip_dir": 0} if self.contact == "coulomb" else {"separated": 1})
        if event.startswith("edge"):
            return self._off_expr(ctx)
        if event == "contact":
            again = self._touch_expr(ctx)
            if self._edged:
                again = self._select(ctx.value("edge_margin") < 0, self._off_expr(ctx), again)
            return self._select(ctx.discrete("separated") < 0.5, free, again)
        if event == "friction":
            lam = ctx.value("lambda")
            start = self._full(ctx, {"separated": 0, "slip_dir": ca.if_else(lam > 0, -1, 1)})
            return self._select(ctx.discrete("slip_dir") == 0, start, self._tangential_expr(ctx))
        raise ModelError(f"component '{self.name}': unknown event {event!r}")

    def initial_expr(self, ctx) -> dict:
        """`initial_modes` as expressions (a contact starting off its face is refused at export)."""
        dx, dxd = ctx.value("dx"), ctx.value("dxd")
        free = self._full(ctx, {"separated": 1, "slip_dir": 0} if self.contact == "coulomb" else {"separated": 1})
        opening = ca.logic_or(dx < -_ZERO, ca.logic_and(dx <= _ZERO, dxd < 0))
        return self._select(opening, free, self._touch_expr(ctx))
