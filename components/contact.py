"""What every soft-tip contact shares (SoftTip in 2-D, SoftTip3D): the normal force laws (eqs. 9-10)
and the hybrid separation / re-contact (and Coulomb stick / slip) modes of docs/contact-modes.md."""
from __future__ import annotations

import casadi as ca

from .errors import ModelError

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


def normal_force(k, c, expo, dx, dxd):
    """(touching, elastic, f) of eqs. 9-10: f = max(0, k dx^n + c dx dx') while dx > 0, else 0.
    The max: a viscous contact pushes, it never pulls."""
    touching = dx > 0
    dxp = ca.fmax(dx, 0)
    elastic = k * dxp ** expo
    f = ca.if_else(touching, ca.fmax(elastic + c * dxp * dxd, 0), 0)   # dx <= 0 whenever separated
    return touching, elastic, f


def stored_energy(k, expo, dx):
    """The tip's elastic energy k dx^(n+1)/(n+1) while dx > 0 (the integral of k dx^n), else 0."""
    return ca.if_else(dx > 0, k * ca.fmax(dx, 0) ** (expo + 1) / (expo + 1), 0)


class ContactModes:
    """The discrete side of a soft tip (mixin of a Component with `contact` = rolling | coulomb and
    observed dx, dxd, lambda, f, slip; coulomb: discrete slip_dir, parameters mu_s, mu_k):
    separated when dx reaches 0, touching again when dx becomes > 0; a coulomb tip sticks or slips."""

    contact = "rolling"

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
        return "stick" if ctx.discrete("slip_dir") == 0 else "slip"

    def _free(self) -> dict:
        """The discrete states of a separated tip."""
        return {"separated": 1} if self.contact == "rolling" else {"separated": 1, "slip_dir": 0}

    def _sliding(self, ctx):
        """A coulomb tip's slip velocity in contact, if it slides (|s| > _SLIDING); else None."""
        if self.contact != "coulomb":
            return None
        v = ctx.trial({"separated": 0, "slip_dir": 0}).value("slip")
        return v if abs(v) > _SLIDING else None

    def _tangential(self, ctx, why_stick):
        """Stick if the constraint's force is inside the static cone, else slip against it."""
        if self.contact == "rolling":
            return {"separated": 0}, why_stick
        stick = ctx.trial({"separated": 0, "slip_dir": 0})
        lam, f, mu_s = stick.value("lambda"), stick.value("f"), ctx.param("mu_s")
        if abs(lam) <= mu_s * f + _GRIP:
            return {"separated": 0, "slip_dir": 0}, why_stick
        return ({"separated": 0, "slip_dir": -1.0 if lam > 0 else 1.0},
                f"sticking would need |lambda| = {abs(lam):.3g} N > mu_s f = {mu_s * f:.3g} N")

    def initial_modes(self, ctx):
        """Mode at t = 0: separated if dx < 0 (or 0 and opening); a coulomb tip slides if its initial
        velocities slide, sticks if the rolling constraint's force is inside the cone, else slips."""
        if self.contact == "coulomb":
            self.check_friction(ctx.param("mu_s"), ctx.param("mu_k"))
        dx, dxd = ctx.value("dx"), ctx.value("dxd")
        if dx < -_ZERO or (dx <= _ZERO and dxd < 0):
            return self._free(), "dx <= 0 and not approaching: the tip starts off the surface"
        v = self._sliding(ctx)
        if v is not None:
            return {"separated": 0, "slip_dir": 1.0 if v > 0 else -1.0}, \
                f"the initial velocities slide (slip velocity {v:.3g} m/s)"
        return self._tangential(ctx, "in contact; the rolling constraint's force is inside the friction cone"
                                if self.contact == "coulomb" else "in contact, rolling (the paper's model)")

    def switch(self, event, ctx):
        """The next mode at a located crossing of `contact` (dx = 0) or `friction` (cone / s = 0)."""
        if event == "contact":
            if ctx.discrete("separated") < 0.5:
                return self._free(), "dx reached 0: the tip left the surface"
            v = self._sliding(ctx)
            if v is not None:
                return ({"separated": 0, "slip_dir": 1.0 if v > 0 else -1.0},
                        f"dx became > 0: the tip touched the surface again, sliding at {v:.3g} m/s")
            mode, why = self._tangential(ctx, "dx became > 0: the tip touched the surface again")
            return mode, why if why.startswith("dx") else f"dx became > 0: the tip touched again; {why}"
        if event == "friction":
            if ctx.discrete("slip_dir") == 0:
                lam = ctx.value("lambda")
                return ({"separated": 0, "slip_dir": -1.0 if lam > 0 else 1.0},
                        f"|lambda| reached mu_s f = {abs(lam):.3g} N: the static friction limit")
            mode, why = self._tangential(ctx, "the slip velocity reached 0 with |lambda| <= mu_s f")
            return mode, why if why.startswith("the slip") else f"the slip velocity reached 0 but {why}"
        raise ModelError(f"component '{self.name}': unknown event {event!r}")
