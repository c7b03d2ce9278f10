"""SoftTip3D: the soft hemispherical finger tip on a flat surface in space (Sec. VI), SoftTip extended."""
from __future__ import annotations

import math

import casadi as ca

from .component import Component
from .contact import _GRIP, LAWS, ContactModes, check_contact, check_law, normal_force, stored_energy
from .errors import ModelError
from .frames3d import flat, skew, unflat
from .parameters import non_negative, positive
from .ports import Frame3D

__all__ = ["SPINS", "SoftTip3D"]

SPINS = ("viscous", "free", "locked")    # the first is the default
_HEADING = 1e-7                 # [m/s] eps of the slip direction's guard (_heading)


class SoftTip3D(ContactModes, Component):
    """Soft hemisphere (centre frame_a) pressed on a flat surface (frame_b) in space: a hybrid contact.

    frame_b's origin lies on the surface; its axes are X = n (the outward normal) and Y, Z = t_Y, t_Z
    (spanning the surface plane). As SoftTip (components/soft_tip.py), in space:
      distance of the centre from the surface  rho = (r_a - r_b) . n
      deformation (eq. 1)                      dx = r - rho
      normal force (eqs. 9-10)                 f = max(0, k dx^n + c dx dx') for dx > 0, else 0
                                               (law: paper n = 2, hertz 1.5, linear 1)
      contact centre (eq. 2)                   c = r_a - rho n
      slip velocity (2)                        s = [v_a + w_a x (c - r_a) - v_b - w_b x (c - r_b)] . (t_Y, t_Z)
      rolling (eq. 51's two multipliers)       s' + alpha s = 0 (Baumgarte, CSM), lambda = (lambda_Y, lambda_Z)
      spin about the normal                    omega_n = (w_a - w_b) . n, the moment on the finger
                                               about n is m_n (below)
    The force on the finger at c is F = f n + lambda_Y t_Y + lambda_Z t_Z, with the couple m_n n; the
    surface gets -F and -m_n n. In planar motion (frames in z = 0, components/frames3d.py) every
    quantity is SoftTip's embedded: lambda_Y = its lambda, lambda_Z = 0, omega_n = 0.

    Spin (eq. 51 has no multiplier for it; docs/soft-tip-3d.md weighs the choices):
      viscous (default)  m_n = -xi_n omega_n, xi_n = c_spin r dx^2: the torsional part of the same
                         viscous bed that gives eq. 10 (contact disc a^2 = 2 r dx, shear traction
                         c_spin/(2 pi r) per unit sliding speed, as the normal one is c/(2 pi r));
      free               m_n = 0, eq. 51 literally (a plate held at two tips may swing about the
                         line through them without loss);
      locked             omega_n' + alpha omega_n = 0 with its multiplier m_n (the soft-finger
                         contact without torsional slip).
    The tip stores k dx^(n+1)/(n+1) and dissipates (f - k dx^n) dx' - lambda . s - m_n omega_n >= 0
    (viscous normal + viscous spin; the constraints' Baumgarte residue).

    Contact modes (docs/contact-modes.md): rolling while dx > 0; separated (f = 0, lambda = 0,
    m_n = 0, no constraint) from dx = 0 until dx > 0 again; velocities continuous across both; off
    the face (separated for good) once the contact centre's face coordinates (Y, Z) = (c - r_b) .
    (t_Y, t_Z) leave the face, |Y| > extent[1]/2 or |Z| > extent[2]/2 (the plate's h, depth: ContactModes).

    contact: coulomb, the isotropic cone |lambda| <= mu_s f (docs/contact-modes.md, 3-D cone):
      stick  the rolling rows above while |lambda| <= mu_s f; when |lambda| reaches mu_s f the tip
             slips along d = -lambda/|lambda| (the direction the constraint force held it against);
      slip   lambda = -mu_k f s/|s|, against the current slip velocity (Coulomb's isotropic law, continuous
             in time; guarded at |s| -> 0 by _heading). The unit 2-vector slip_dir d is only the event's
             reference: set at the switch (from stick: such that the friction starts along -lambda/|lambda|,
             _onset; s/|s| when the tip touches down or starts sliding), the episode ends when s . d reaches 0: at rest (|s| ~ 0) it sticks if the
             cone holds, else slips along the new -lambda/|lambda|; still sliding (s has turned 90 deg
             from d) d is re-anchored to s/|s| (bookkeeping: the force does not change). In planar motion
             (d = (+-1, 0), s along d) this is SoftTip's coulomb exactly.

    States:     separated [1] (discrete: 0 in contact, 1 free), off_face [1] (discrete: 1 once off the
                face), edge_energy [J] (the deformation energy held when it left the face); coulomb only:
                slipping [1] (discrete: 0 stick, 1 slip), slip_dir [1] (2, discrete, real-valued: d along
                t_Y, t_Z while slipping, 0 sticking; set at the switches), slip_distance [m] (the path
                slipped, the integral of |s| over the slip episodes), friction_work [J].
    Algebraic:  lambda [N] (2) tangential force on the finger along t_Y, t_Z; spin: locked only,
                lambda_spin [N.m] the moment on the finger about n.
    Connectors: frame_a (Frame3D, to the finger tip frame: the hemisphere centre x_0),
                frame_b (Frame3D, to an object surface: X axis = outward normal).
    Parameters: r [m] radius, k [N/m^n] stiffness, c [N.s/m2] viscosity c_Delta, alpha [1/s] Baumgarte
                gain of the rolling (and locked-spin) constraint; viscous spin: c_spin [N.s/m2]
                (default c: the same material); extent [m] (2) of the face along t_Y, t_Z, bound to the
                plate's (h, depth) through frame_b; coulomb: mu_s, mu_k [1] (0 <= mu_k <= mu_s; mu_k
                defaults to mu_s).
    Structural: law (paper | hertz | linear), contact (rolling | coulomb), spin (viscous | free | locked).
    """

    type_name = "SoftTip3D"
    turn_speed = 100 * _HEADING   # at s . d = 0 slower slips are at rest: below it the guard holds d (_heading)
    structural = ("law", "contact", "spin")     # words, not numbers: they change the equations

    def __init__(self, name, r, k, c, alpha=50.0, law="paper", contact="rolling", spin="viscous", c_spin=None,
                 mu_s=None, mu_k=None):
        super().__init__(name)
        where = f"component '{name}' (SoftTip3D)"
        check_law(where, law)
        check_contact(where, contact, mu_s, mu_k)
        if spin not in SPINS:
            raise ModelError(f"{where}: parameter 'spin' = {spin!r}: expected one of {', '.join(SPINS)} "
                             "(the moment about the contact normal)")
        if c_spin is not None and spin != "viscous":
            raise ModelError(f"{where}: parameter 'c_spin' applies to spin: viscous only (spin: {spin})")
        self.law, self.contact, self.spin = law, contact, spin
        expo, k_unit = LAWS[law]
        # parameters
        r = self.parameter("r", r, "m", "hemisphere radius", positive)
        k = self.parameter("k", k, k_unit, f"stiffness of the tip material, f = k dx^{expo:g} (eq. 9)", positive)
        c = self.parameter("c", c, "N.s/m2", "viscosity c_Delta, xi = c dx (eq. 10)", non_negative)
        alpha = self.parameter("alpha", alpha, "1/s", "Baumgarte gain of the rolling constraint", non_negative)
        if spin == "viscous":
            c_spin = self.value("c") if c_spin is None else c_spin
            c_spin = self.parameter("c_spin", c_spin, "N.s/m2",
                                    "torsional viscosity: spin moment c_spin r dx^2 omega_n", non_negative)
        if contact == "coulomb":
            mu_s, mu_k = self.friction_parameters(mu_s, mu_k)
        # ports
        a = self.port(Frame3D, "frame_a", description="tip hemisphere centre (finger side)")
        b = self.port(Frame3D, "frame_b", description="surface frame, X axis = outward normal")
        # variables
        lam = self.algebraic("lambda", 2, "N", "tangential force on the finger along t_Y, t_Z")
        if spin == "locked":
            lam_n = self.algebraic("lambda_spin", 1, "N.m", "moment on the finger about the normal")
        sep = self.discrete("separated", "1", "1 while the tip is off the surface, else 0")
        off, released = self._face_states()
        if contact == "coulomb":
            slipping = self.discrete("slipping", "1", "0 sticking, 1 slipping along slip_dir")
            d = self.discrete("slip_dir", "1", "unit slip direction along t_Y, t_Z while slipping (0 sticking)",
                              integral=False, size=2)
            dist = self.state("slip_distance", 1, "m", "path slipped (the integral of |s| in slip)")
            work = self.state("friction_work", 1, "J", "work dissipated by friction")

        # equations
        rate = _rate(a, b)
        Rb = unflat(b.R)
        n, t_Y, t_Z = Rb[:, 0], Rb[:, 1], Rb[:, 2]
        T = ca.horzcat(t_Y, t_Z)
        rho = ca.dot(a.r - b.r, n)
        dx = r - rho
        dxd = -rate(rho)
        touching, elastic, f = normal_force(k, c, expo, dx, dxd, off)
        cp = a.r - rho * n
        slip = T.T @ (a.v + ca.cross(a.w, cp - a.r) - b.v - ca.cross(b.w, cp - b.r))
        self._edges(ca.vertsplit(T.T @ (cp - b.r)), ("Y", "Z"), sep)
        rolling = rate(slip) + alpha * slip
        if contact == "rolling":
            tangential = rolling
        else:
            heading = _heading(slip, d, slipping)
            tangential = (1 - slipping) * rolling + slipping * (lam + mu_k * f * heading)   # Coulomb in slip
        self.equation((1 - sep) * tangential + sep * lam,
                      "tangential contact: rolling of the contact centre along t_Y, t_Z (eq. 51, CSM) / "
                      "Coulomb slip / free")
        spin_rate = ca.dot(a.w - b.w, n)
        if spin == "viscous":
            m_n = -ca.if_else(touching, c_spin * r * ca.fmax(dx, 0) ** 2, 0) * spin_rate
        elif spin == "locked":
            m_n = lam_n
            self.equation((1 - sep) * (rate(spin_rate) + alpha * spin_rate) + sep * lam_n,
                          "no spin about the contact normal (soft-finger contact, CSM) / free")
        else:
            m_n = ca.SX(0)

        F = f * n + T @ lam
        self.define(a.f, -F)
        self.define(a.t, -(ca.cross(cp - a.r, F) + m_n * n))
        self.define(b.f, F)
        self.define(b.t, ca.cross(cp - b.r, F) + m_n * n)
        deformation = stored_energy(k, expo, dx, touching)
        self.energy = deformation + off * released
        friction_power = -ca.dot(lam, slip)
        self.dissipation = ca.if_else(touching, (f - elastic) * dxd, 0) + friction_power - m_n * spin_rate
        ratio = ca.if_else(f > 0, ca.norm_2(lam) / f, float("nan"))      # friction coefficient needed
        mode = 3 * sep if contact == "rolling" else (1 - sep) * (1 + slipping) + 3 * sep   # MODE_CODES
        for key, expr, unit in (("dx", dx, "m"), ("dxd", dxd, "m/s"), ("f", f, "N"), ("slip", slip, "m/s"),
                                ("slip_Y", slip[0], "m/s"), ("slip_Z", slip[1], "m/s"),
                                ("contact", cp, "m"), ("normal", n, "1"), ("tangent_Y", t_Y, "1"),
                                ("tangent_Z", t_Z, "1"), ("force", F, "N"),
                                ("lambda_Y", lam[0], "N"), ("lambda_Z", lam[1], "N"),
                                ("spin", spin_rate, "rad/s"), ("spin_moment", m_n, "N.m"),
                                ("friction_ratio", ratio, "1"), ("mode", mode, "1"),
                                ("elastic_energy", deformation, "J")):
            self.observe(key, expr, unit)
        self.monitor("f", f, "contact lost")     # for callers that do not run the events (co-simulation)
        if contact == "rolling":
            for key in ("slip_Y", "slip_Z"):
                self.invariant(key, self.observed[f"{name}.{key}"], "the initial velocities must roll without slip")
        else:
            self.der(dist, (1 - sep) * slipping * ca.dot(slip, heading))     # |s|: the path slipped
            self.der(work, (1 - sep) * friction_power)
        if spin == "locked":
            self.invariant("spin", spin_rate, "the initial angular velocities must not spin about the normal")
        # events
        self.zero_crossing("contact", (1 - off) * (1 - 2 * sep) * dx + off, "dx reaches 0: separation or re-contact")
        if contact == "coulomb":
            self.frequent_events = True
            stick_margin = mu_s * f + _GRIP - ca.norm_2(lam)
            self.zero_crossing("friction", (1 - sep) * ((1 - slipping) * stick_margin + slipping * ca.dot(slip, d))
                               + sep, "|lambda| reaches mu_s f (stick -> slip), or s . d reaches 0 (the slip ends)")

    # ContactModes' tangent plane: (t_Y, t_Z); a slip's direction is the discrete slip_dir
    def _tangent(self, ctx, key):
        return (ctx.value(f"{key}_Y"), ctx.value(f"{key}_Z"))

    def _modes(self, direction):
        d = (0.0, 0.0) if direction is None else direction
        return {"slipping": 0 if direction is None else 1, "slip_dir[1]": d[0], "slip_dir[2]": d[1]}

    def _onset(self, ctx, direction):
        """d such that the friction's direction at the onset, (s + eps d)/|s + eps d| at the stick's
        residual slip velocity s (up to turn_speed, decaying at alpha), is `direction` = -lambda/|lambda|
        exactly: d = (c direction - s)/eps with |d| = 1. Else (s too large across it) direction."""
        s = self._tangent(ctx, "slip")
        along = sum(a * b for a, b in zip(s, direction))
        across2 = max(sum(a * a for a in s) - along * along, 0.0)
        if across2 >= _HEADING ** 2:
            return direction
        c = along + math.sqrt(_HEADING ** 2 - across2)
        if c <= 0:
            return direction
        d = [(c * g - a) / _HEADING for g, a in zip(direction, s)]
        n = math.sqrt(sum(x * x for x in d))
        return tuple(x / n for x in d)

    def _direction(self, ctx):
        if ctx.discrete("slipping") == 0:
            return None
        return (ctx.value("slip_dir[1]"), ctx.value("slip_dir[2]"))


def _heading(slip, d, slipping):
    """The unit direction of Coulomb's kinetic friction -lambda/(mu_k f) in slip: s/|s| along the current
    slip velocity s, guarded as (s + eps d)/|s + eps d| with d the held slip_dir and eps = _HEADING.
    Slipping, s . d >= 0 (the episode ends at s . d = 0), so |s + eps d|^2 = |s|^2 + 2 eps s . d + eps^2
    >= eps^2: never 0, and no floor inside the sqrt. At the onset from stick it is -lambda/|lambda|
    (_onset picks d for it: the friction continuous across the switch where mu_k = mu_s); in planar
    motion s is along d, so it is d exactly (SoftTip's coulomb).
    Sticking (d = 0, the row unused) eps^2 keeps it finite: s -> 0 there and 0/0 would poison the Jacobian.
    eps = 1e-7 m/s: the heading leaves s/|s| by eps/|s| rad (1e-4 rad at 1 mm/s). Smaller fails IDA: the
    friction's gain |d lambda/d s| = mu_k f/max(|s|, eps) must stay resolvable where a slip starts with
    s' = 0 (mu_k = mu_s) and |s| lingers near 0; at eps = 1e-10 .. 1e-12 m/s (1e9 .. 1e11 N.s/m) the
    Newton iterations ask for velocities below their round-off (IDA_TOO_MUCH_WORK on
    paper_3d_coulomb at its first onsets, in the tests' IDAS restarts). Below eps the friction is held
    near d, the lag of a held direction: at s . d = 0 a slip slower than turn_speed = 100 eps is at rest
    (stick, or slip along -lambda/|lambda|), not re-anchored (at eps = 1e-8 m/s with the rest speed 1e-9
    m/s as the threshold: thousands of re-anchorings at |s| ~ 3.5e-9 m/s on paper_3d_coulomb)."""
    guarded = slip + _HEADING * d
    return guarded / ca.sqrt(ca.dot(guarded, guarded) + (1 - slipping) * _HEADING ** 2)


def _rate(a: Frame3D, b: Frame3D):
    """d/dt of an expression of the two frames' poses and velocities, along their motion
    (r' = v, R' = skew(w) R, v' = a, w' = dw)."""
    pose = ca.vertcat(a.r, a.R, b.r, b.R)
    pose_rate = ca.vertcat(a.v, flat(skew(a.w) @ unflat(a.R)), b.v, flat(skew(b.w) @ unflat(b.R)))
    vel = ca.vertcat(a.v, a.w, b.v, b.w)
    acc = ca.vertcat(a.a, a.dw, b.a, b.dw)

    def rate(expr):
        return ca.jtimes(expr, pose, pose_rate) + ca.jtimes(expr, vel, acc)
    return rate
