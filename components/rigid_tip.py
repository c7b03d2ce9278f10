"""RigidTip: a rigid hemispherical finger end rolling on a flat surface, the limit k -> infinity of SoftTip."""
from __future__ import annotations

import casadi as ca

from .component import Component
from .contact import ContactModes, OnPlane
from .errors import ModelError
from .parameters import non_negative, positive
from .ports import Frame2D

__all__ = ["RigidTip"]


class RigidTip(ContactModes, Component):
    """Rigid hemisphere (centre frame_a) rolling on a flat surface (frame_b): a holonomic,
    unilateral contact, as in the rigid-contact blind-grasp papers (Arimoto et al.).

    SoftTip's geometry with k -> infinity: the deformation dx = r - rho, rho = (r_a - r_b) . n, is held at
    0, and the normal force f is the multiplier of that constraint, not a function of dx (a SoftTip
    presses with f = k dx^2, so dx ~ (f/k)^(1/2) -> 0 as k grows: tests/test_rigid_tip.py).
      normal constraint       dx = 0, index-reduced to acceleration level with Baumgarte:
                              dx'' + 2 alpha dx' + alpha^2 dx = 0.  Critically damped: the drift of the
                              position constraint decays as (c1 + c2 t) e^(-alpha t): the fastest decay
                              for poles of magnitude alpha without oscillating (a drift crosses dx = 0 at
                              most once, no ringing of the tip in and out of its surface), at the same
                              rate alpha as the rolling constraint's drift (one gain for both).
      rolling (eqs. 5-7)      s = 0 with s' + alpha s = 0, s the slip velocity as in SoftTip.
      force on the finger     F = f n + lambda t at the contact point c = r_a - rho n; the object gets -F.
    Energy: the tip stores nothing and, on the constraints, dissipates nothing (f dx' = 0 and lambda s = 0).
    Its `dissipation` is the constraint forces' power f dx' - lambda s (0 on the constraints; what the
    solver's drift leaves is kept in the account, so the passivity balance closes to round-off).

    Unilateral: a rigid contact only pushes. When the multiplier f reaches 0 (the constraint would have
    to pull) the tip separates (event `contact`), and when the contact point crosses the face's edge
    it leaves the face (ContactModes' `edge`). Either way it is free (f = 0, lambda = 0, no constraint)
    for the rest of the run: rigid bodies touching again need an impact law (a velocity jump), which
    the mode switches (discrete states only, velocities continuous) cannot give. A run judges it
    contact_lost (solver/outcome.py). At t = 0 the multiplier that the constraint needs must be > 0,
    else the tip starts free. The start must lie on the constraint: dx = 0 (give tipK.dx among the
    initial conditions, as the paper's start does), dx' = 0 and s = 0 (invariants, checked at t = 0).

    States:     separated [1] (discrete: 0 in contact, 1 free for good), off_face [1] (discrete: 1 once
                off the face), edge_energy [J] (always 0: nothing stored).
    Algebraic:  f [N] normal force (multiplier of dx = 0), lambda [N] tangential force on the finger
                along t (multiplier of s = 0).
    Connectors: frame_a (Frame2D, to the finger tip frame), frame_b (Frame2D, to an object surface).
    Parameters: r [m] radius, alpha [1/s] Baumgarte gain of both constraints; extent [m] of the face,
                bound to the object's (h, or h1 / h2) through frame_b (none without faces).
    Observed:   dx, dxd, f, slip, contact, normal, tangent, force, mode, friction_ratio, Y, edge_margin,
                elastic_energy (= 0): SoftTip's names, so that diagnostics, judgement and plots apply.
    """

    type_name = "RigidTip"
    contact = "rolling"

    def __init__(self, name, r, alpha=50.0):
        super().__init__(name)
        # parameters
        r = self.parameter("r", r, "m", "hemisphere radius", positive)
        alpha = self.parameter("alpha", alpha, "1/s", "Baumgarte gain of the normal and rolling constraints",
                               non_negative)
        # ports
        a = self.port(Frame2D, "frame_a", description="tip hemisphere centre (finger side)")
        b = self.port(Frame2D, "frame_b", description="surface frame, X axis = outward normal")
        # variables
        f = self.algebraic("f", 1, "N", "normal force on the finger along n (multiplier of dx = 0)")
        lam = self.algebraic("lambda", 1, "N", "tangential force on the finger along t (multiplier of s = 0)")
        sep = self.discrete("separated", "1", "1 once the tip has separated (for good), else 0")
        off, released = self._face_states()

        # equations
        geo = OnPlane(a, b, r)
        dx, dxd, slip = geo.dx, geo.dxd, geo.slip
        self._edges([ca.dot(geo.cp - b.r, geo.t)], ("Y",), sep)
        self.equation((1 - sep) * (geo.rate(dxd) + 2 * alpha * dxd + alpha ** 2 * dx) + sep * f,
                      "normal contact: dx = 0 (Baumgarte, critically damped) / free")
        self.equation((1 - sep) * (geo.rate(slip) + alpha * slip) + sep * lam,
                      "tangential contact: rolling (eqs. 5-7, CSM) / free")

        F = geo.press(self, f, lam)
        self.energy = off * released                 # 0: edge_energy is the (zero) elastic energy
        self.dissipation = (1 - sep) * (f * dxd - lam * slip)   # the constraint forces' power: 0 on them
        geo.observe(self, f, F, ca.SX(0))
        self.observe("mode", 3 * sep, "1")
        self.observe("friction_ratio", ca.if_else(f > 0, ca.fabs(lam) / f, float("nan")), "1")
        self.monitor("f", f, "contact lost")     # for callers that do not run the events (co-simulation)
        self.invariant("dx", dx, "a rigid tip starts on its surface (list it among the initial conditions)")
        self.invariant("dxd", dxd, "the initial velocities must keep a rigid tip on its surface")
        self.invariant("slip", slip, "the initial velocities must roll without slip")
        # events
        self.zero_crossing("contact", (1 - sep) * f + sep, "f reaches 0: the constraint would pull, the tip "
                           "separates for good")

    def initial_modes(self, ctx):
        """In contact if the constraint's multiplier f is > 0 at t = 0, else free for the whole run."""
        self._starts_on_face(ctx)
        f = ctx.value("f")
        if not f > 0:
            return self._free(), (f"the normal constraint needs f = {f:.3g} N <= 0 at t = 0 (it would pull): "
                                  "a rigid tip cannot, it starts free for the whole run")
        return {"separated": 0}, f"in contact, rolling (f = {f:.3g} N)"

    def switch(self, event, ctx):
        """`contact` (f = 0): separated for good; `edge`: off the face for good (ContactModes)."""
        if event == "contact":
            return self._free(), (f"f reached 0 (the rigid contact would have to pull): {self.name} separated; "
                                  "free for the rest of the run (re-contact of rigid bodies needs an impact law)")
        if event.startswith("edge"):
            return super().switch(event, ctx)
        raise ModelError(f"component '{self.name}': unknown event {event!r}")
