"""The plant (fingers, tips, object: a problem without its controller) as an explicit ODE.

The flattened DAE is semi-explicit index 1,

    x' = f(x, z, p),   0 = g(x, z, p),    z = (joint accelerations, rolling multipliers, object
                                               accelerations),

and g is affine in z: g = A(x, p) z + b(x, p) with A = dg/dz independent of z (checked, not
assumed). So z = -A^{-1} b is eliminated symbolically (CasADi's SX `solve`: a QR of each block of
A's block-triangular form) and the plant becomes the ODE x' = F(x, u, p), with the finger torques u
(the ConstantTorque parameters of blindgrasp.solver.plant.plant_system) as inputs. A is 10 x 10
for paper_2d with condition ~1e6 (light distal links next to unit constraint rows); the symbolic
solve, equilibrated by constant row and column scalings (A at the initial state), agrees with
LAPACK's pivoted LU to 4e-10 relative in x' (7e-9 without the scaling; tests/test_plant_fmu.py).

What the FMUs are generated from (blindgrasp.fmu.plant_export):
  rhs(x, u, p, d) -> x'            the ODE, Model Exchange's derivatives (d: the discrete states)
  rhs_jac(x, u, p, d) -> dx'/dx (dense)   the Newton matrix of the Co-Simulation FMU's implicit integrator
  out(x, u, p, d) -> y              the computed outputs (tip forces, event indicators)
  ind(x, u, p, d) -> indicators     event indicators: a tip's penetration dx reaching 0 = contact lost
                                    (rolling); every zero crossing of the contact modes (coulomb); each
                                    with its margin (indicator_margin: > 0 where a mode begins)
  fwd(x, u, p, d, vx, vu)           d(x', y) along the seed (vx, vu): the directional derivatives
  modes, initial (x, u, p, d)       coulomb: the discrete states after a crossing / at the start
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from blindgrasp.components import ModelError
from blindgrasp.components.contact import LAWS
from blindgrasp.components.system import FlatSystem
from blindgrasp.solver import Problem
from blindgrasp.solver.initialize import consistent_state
from blindgrasp.solver.plant import plant_system

from .spec import FmuExportError, FmuVariable

_STATE_OUTPUT = (".q[", ".qd[", "object.x[", "object.theta", "object.quat[")   # what a controller reads, the pose (2-D, 3-D)


@dataclass
class PlantOde:
    """The plant ODE x' = F(x, u, p) and the FMU's variables (start values: the consistent state).

    states      x, start = solver.initialize.consistent_state of the problem's `initial:` section
                (for the default parameters; an importer changing geometry must set the states too)
    is_output   per state: exposed with causality output (joint angles/velocities, object pose)
    inputs      <finger>.u[k] [N.m], start 0
    outputs     computed outputs: tip<i>.f (normal force, eq. 9-10), tip<i>.lambda (rolling force),
                tip<i>.dx (penetration: the event indicators)
    parameters  every plant parameter but the inputs, start = the scenario's value
    indicators  per event indicator: its index into `outputs` (rolling: a tip's contact zero
                crossing, dx; switching: every zero crossing, <tip>.<event>_indicator)
    Discrete states d (a tip's separated, off_face, slip_dir) are arguments of every function:
    held at their start values with rolling tips (the plant of the contact modes of t = 0); a
    plant whose tips switch modes (contact: coulomb) switches them with `modes` at a crossing
    (SoftTip.switch_expr: ContactModes' rules as expressions, generated C) and chooses them
    with `initial` when initialisation ends.
    """

    name: str
    flat: FlatSystem
    states: list[FmuVariable]
    is_output: list[bool]
    inputs: list[FmuVariable]
    outputs: list[FmuVariable]
    parameters: list[FmuVariable]
    indicators: list[int]
    rhs: ca.Function
    jac: ca.Function
    out: ca.Function
    ind: ca.Function
    fwd: ca.Function                      # (x, u, p, d, vx, vu) -> d(x', y) along the seed (vx, vu)
    default_experiment: tuple[float, float, float]
    discretes: list[FmuVariable]          # the discrete states d (start: the consistent state's)
    owners: list[int]                     # per indicator: the index of its component (switching plants)
    modes: ca.Function | None             # (x, u, p, d) -> (d, x) after each indicator's crossing, columns
    initial: ca.Function | None           # (x, u, p, d) -> (d, x) of the modes chosen at the start

    @property
    def x0(self) -> np.ndarray:
        return np.array([v.start for v in self.states])

    @property
    def p0(self) -> np.ndarray:
        return np.array([v.start for v in self.parameters])


def eliminate_algebraic(flat: FlatSystem, what: str = "plant", scale=None) -> tuple[ca.SX, ca.SX]:
    """(x', z) as expressions of (x, p): z = -A^{-1} b from 0 = A z + b, equilibrated with the
    row/column scalings of A at scale = (x, p) if given. FmuExportError if g is not affine in z
    (then no ODE form exists by one linear solve)."""
    nz = flat.z.numel()
    A = ca.jacobian(flat.alg, flat.z)
    if ca.depends_on(A, flat.z):
        bad = [flat.alg_descriptions[i] for i in range(flat.alg.numel())
               if ca.depends_on(ca.jacobian(flat.alg[i], flat.z), flat.z)]
        raise FmuExportError(f"{what}: the algebraic equations are not affine in the accelerations and "
                             f"multipliers ({'; '.join(bad)}); no ODE form by a linear solve")
    b = ca.substitute(flat.alg, flat.z, ca.SX.zeros(nz))
    if scale is not None:
        # equilibrate with constant scalings from a typical point: the solution is unchanged, the
        # unpivoted symbolic QR sees rows and columns of comparable size (masses ~1e-2 next to
        # inertias ~1e-6 and unit constraint rows)
        A0 = np.abs(np.array(ca.Function("A0", [flat.x, flat.p], [A])(*scale)))
        dr = 1.0 / np.where(A0.max(axis=1) > 0, A0.max(axis=1), 1.0)
        A1 = dr[:, None] * A0
        dc = 1.0 / np.where(A1.max(axis=0) > 0, A1.max(axis=0), 1.0)
        z = ca.DM(dc) * -ca.solve(ca.diag(ca.DM(dr)) @ A @ ca.diag(ca.DM(dc)), ca.DM(dr) * b)
    else:
        z = -ca.solve(A, b)
    return ca.substitute(flat.ode, flat.z, z), z


def _units(flat: FlatSystem) -> tuple[dict, dict]:
    """state scalar name -> (unit, description); parameter name -> (unit, description)."""
    states, params = {}, {}
    for comp in flat.components.values():
        for v, _ in comp.states:
            n = v.symbol.numel()
            names = [v.name] if n == 1 else [f"{v.name}[{k + 1}]" for k in range(n)]
            for k, s in enumerate(names):
                states[s] = (v.unit, v.description + (f" [{k + 1}]" if n > 1 else ""))
        for p in comp.parameter_list():
            params[p.name] = (p.unit, p.description)
    return states, params


def plant_ode(problem: Problem, model_name: str = "BlindGraspPlant") -> PlantOde:
    """The problem's plant (everything but its BlindGraspController) as an ODE, ready to export."""
    system, input_param = plant_system(problem)
    try:
        flat = system.flatten()
    except ModelError as err:
        raise FmuExportError(f"{problem.source}: the plant without the controller does not flatten: {err}") \
            from None
    rigid = [f"{c.name} (RigidTip)" for c in flat.components.values() if c.type_name == "RigidTip"]
    if rigid:          # its indicators and outputs are the soft tip's dx; a rigid tip's dx is held at 0
        raise FmuExportError(f"{problem.source}: the plant FMU has soft tips only, not the rigid "
                             f"{', '.join(rigid)} (normal force: the multiplier of dx = 0, contact lost when it "
                             "reaches 0): run it monolithically or co-simulate with the IDAS plant slave "
                             "(cosim.PlantSlave)")
    switching = [c.name for c in flat.components.values() if getattr(c, "frequent_events", False)]
    no_rules = [f"{n} ({flat.components[n].type_name})" for n in switching
                if not hasattr(flat.components[n], "switch_expr")]
    if no_rules:       # the rules in generated C are the 2-D tip's (slip_dir = +-1)
        raise FmuExportError(f"{problem.source}: the plant FMU switches the contact modes of 2-D coulomb tips "
                             f"(SoftTip) only; {', '.join(no_rules)} switch(es) modes it has no rules in C for: "
                             "co-simulate with the IDAS plant slave (cosim.PlantSlave)")
    x0, _, p = consistent_state(flat, np.array(flat.p_values, dtype=float), problem.initial)
    xdot, z = eliminate_algebraic(flat, problem.source, scale=(x0, p))
    # discrete states (a tip's separated, off_face, slip_dir): the FMU's discrete states d, switched
    # by the contact modes' rules (switching plants) or held at their start (rolling tips)
    discrete = [n for c in flat.components.values() for n in getattr(c, "discretes", ())]
    cont = [k for k, n in enumerate(flat.x_names) if n not in discrete]
    disc = [flat.x_names.index(n) for n in discrete]
    xc = ca.SX.sym("x", len(cont))
    d = ca.vertcat(*[ca.SX.sym(f"d{k}") for k in range(len(disc))]) if disc else ca.SX(0, 1)
    x_full = ca.SX.zeros(flat.x.numel())
    x_full[cont] = xc
    for j, k in enumerate(disc):
        x_full[k] = d[j]
    p_in = [flat.p_index(p) for p in input_param.values()]
    p_rest = [k for k in range(len(flat.p_names)) if k not in p_in]
    u, pp = ca.SX.sym("u", len(p_in)), ca.SX.sym("p", len(p_rest))
    p_full = ca.SX.zeros(len(flat.p_names))
    p_full[p_in] = u
    p_full[p_rest] = pp

    # event indicators: rolling tips, each tip's contact zero crossing (dx reaches 0: contact lost),
    # exposed as the output tip<i>.dx (the monitors tip<i>.f where a component has no zero
    # crossing); a switching plant, every zero crossing, as the output <tip>.<event>_indicator
    # The exported indicator is the crossing's with a margin (indicator_margin): > 0 at the start and
    # after every switch, where the tips' own indicators are 0 (tips just touching: dx = 0)
    if switching:
        crossings = [(n, e) for n, e, _ in flat.zero_crossings]
    else:
        crossings = [(n, e) for n, e, _ in flat.zero_crossings if n.endswith(".contact")]
    ind_names = [f"{n}_indicator" for n, _ in crossings] or [n for n, _, _ in flat.monitors]
    ind_expr = [e + indicator_margin(flat, n) for n, e in crossings] or [e for _, e, _ in flat.monitors]
    forces = [n for n, _, _ in flat.monitors] + [f"{c}.lambda" for c in flat.components
                                                 if f"{c}.lambda" in flat.z_names]
    forces += [f"{n.rsplit('.', 1)[0]}.dx" for n, _ in crossings
               if n.endswith(".contact") and f"{n.rsplit('.', 1)[0]}.dx" in flat.observed]   # penetrations
    out_names = list(dict.fromkeys(forces + ind_names))
    out_expr = ca.vertcat(*[flat.expr(n) if n in flat.observed or n in flat.z_names else ind_expr[ind_names.index(n)]
                            for n in out_names])
    z_of = ca.Function("z_of", [flat.x, flat.p], [z])

    def in_xup(e):
        e = ca.substitute(e, flat.z, z_of(flat.x, flat.p)) if ca.depends_on(e, flat.z) else e
        return ca.substitute(ca.substitute(e, flat.p, p_full), flat.x, x_full)

    args, names = [xc, u, pp, d], ["x", "u", "p", "d"]
    rhs_e = in_xup(xdot)[cont]
    rhs = ca.Function("rhs", args, [rhs_e], names, ["xdot"])
    jac = ca.Function("rhs_jac", args, [ca.densify(ca.jacobian(rhs_e, xc))], names, ["J"])
    out_e = in_xup(out_expr)
    out = ca.Function("out", args, [ca.densify(out_e)], names, ["y"])
    ind = ca.Function("ind", args, [ca.densify(in_xup(ca.vertcat(*ind_expr)))], names, ["ind"])
    # directional derivatives (fmiXGetDirectionalDerivative): the forward derivative of (x', y) along a
    # seed (vx, vu) of the states and inputs, J [vx; vu] without forming J (CasADi's jtimes)
    vx, vu = ca.SX.sym("vx", xc.numel()), ca.SX.sym("vu", u.numel())
    both = ca.vertcat(rhs_e, out_e)
    fwd = ca.Function("fwd", args + [vx, vu], [ca.densify(ca.jtimes(both, ca.vertcat(xc, u), ca.vertcat(vx, vu)))],
                      names + ["vx", "vu"], ["dxdot_dy"])
    modes = initial = None
    owners = [n.split(".", 1)[0] for n, _ in crossings] if switching else []
    if switching:
        where = _SymbolicModes(flat, in_xup, {n: j for j, n in enumerate(discrete)},
                               {flat.x_names[k]: j for j, k in enumerate(cont)}, xc, d, p_full)
        D, X = [], []
        for (name, _), comp in zip(crossings, owners):
            rule = flat.components[comp].switch_expr(name.split(".", 1)[1], where.of(comp))
            dn, xn = where.apply(comp, rule)
            D.append(dn), X.append(xn)
        modes = ca.Function("modes", args, [ca.densify(ca.horzcat(*D)), ca.densify(ca.horzcat(*X))], names,
                            ["d_next", "x_next"])
        dn, xn = d, xc
        for comp in dict.fromkeys(owners):       # each component's rule in turn (Hybrid.initial)
            rule = flat.components[comp].initial_expr(where.of(comp))
            now = {k: ca.substitute(v, ca.vertcat(d, xc), ca.vertcat(dn, xn)) for k, v in rule.items()}
            dn, xn = where.apply(comp, now, dn, xn)
        initial = ca.Function("initial", args, [ca.densify(dn), ca.densify(xn)], names, ["d0", "x0"])

    s_info, p_info = _units(flat)
    states = [FmuVariable(flat.x_names[k], s_info.get(flat.x_names[k], ("", ""))[1],
                          s_info.get(flat.x_names[k], (None,))[0] or None, float(x0[k])) for k in cont]
    inputs = [FmuVariable(n, f"joint torque {n.split('[')[1][:-1]} of {n.split('.')[0]} (held by the importer)",
                          "N.m", 0.0) for n in input_param]
    what = {"f": ("normal force of the soft tip (eqs. 9-10)", "N"),
            "lambda": ("rolling-constraint force on the finger along the surface", "N"),
            "dx": ("penetration r - rho of the tip; reaching 0: contact lost", "m"),
            "contact_indicator": ("event indicator of the contact: dx + margin in contact (reaching 0: contact "
                                  "lost), -dx + margin separated (re-contact); margin = 1e-9 r", "m"),
            "friction_indicator": ("event indicator of the friction: stick, mu_s f - |lambda| + 1e-9 k r^n [N]; "
                                   "slip, the slip velocity along the slip + 1e-9 alpha r [m/s]", None),
            "edge_indicator": ("event indicator of the face's edge (the contact point's margin to it)", "m")}
    outputs = [FmuVariable(n, *what.get(n.rsplit(".", 1)[1], ("", None))) for n in out_names]
    params = [FmuVariable(flat.p_names[k], p_info.get(flat.p_names[k], ("", ""))[1],
                          p_info.get(flat.p_names[k], (None,))[0] or None, float(p[k])) for k in p_rest]
    discretes = [FmuVariable(n, s_info.get(n, ("", ""))[1] + " (a discrete state, switched at the contact events)",
                             s_info.get(n, (None,))[0] or None, float(x0[k])) for n, k in zip(discrete, disc)]
    x_names = [flat.x_names[k] for k in cont]
    return PlantOde(
        name=model_name, flat=flat, states=states,
        is_output=[any(s in n for s in _STATE_OUTPUT) for n in x_names],
        inputs=inputs, outputs=outputs, parameters=params,
        indicators=[out_names.index(n) for n in ind_names],
        rhs=rhs, jac=jac, out=out, ind=ind, fwd=fwd,
        default_experiment=(0.0, float(problem.stop_time), float(problem.output_interval)),
        discretes=discretes, owners=[list(dict.fromkeys(owners)).index(c) for c in owners],
        modes=modes, initial=initial,
    )


INDICATOR_MARGIN = 1e-9     # the indicators' margin, relative to the tip's scales (docs/plant-fmu.md)


def indicator_margin(flat: FlatSystem, crossing: str) -> ca.SX:
    """What the exported event indicator adds to a tip's zero crossing `crossing` (<tip>.<event>): so
    that it starts > 0 where the mode begins at its boundary (tips just touching at t = 0: dx = 0,
    a slip entered at slip velocity 0), clear of roundoff and of an importer's "root at t0".
      contact    eps r [m], in contact (crossing at dx = -eps r) and separated (at dx = +eps r)
      friction   stick: eps k r^n [N] (the elastic force at a penetration of one radius, eq. 9);
                 slip: eps alpha r [m/s] (the Baumgarte rate times the radius); separated: none
                 (its indicator is 1)
      edge       none (the contact point starts inside its face)
    with eps = INDICATOR_MARGIN. The crossing then lies a margin beyond the tip's own boundary, which
    moves a switch by margin / |rate of the indicator|: ~1e-10 s on paper_2d_friction."""
    tip, event = crossing.rsplit(".", 1)
    comp = flat.components[tip]
    par = lambda n: flat.p[flat.p_index(f"{tip}.{n}")]            # noqa: E731
    if event == "contact":
        return INDICATOR_MARGIN * par("r")
    if event == "friction":
        disc = lambda n: flat.x[flat.x_names.index(f"{tip}.{n}")]   # noqa: E731
        sep, sdir = disc("separated"), disc("slip_dir")
        expo = LAWS[comp.law][0]
        stick, slip = par("k") * par("r") ** expo, par("alpha") * par("r")
        return INDICATOR_MARGIN * (1 - sep) * ((1 - sdir ** 2) * stick + sdir ** 2 * slip)
    return ca.SX(0)


class _SymbolicModes:
    """The contact modes' rules (SoftTip.switch_expr / initial_expr) see the plant ODE's
    (x, u, p, d) through this: a component's observed values with trial discrete states."""

    def __init__(self, flat, in_xup, d_pos, x_pos, xc, d, p_full):
        self.flat, self.in_xup, self.d_pos, self.x_pos = flat, in_xup, d_pos, x_pos
        self.xc, self.d, self.p_full = xc, d, p_full

    def of(self, comp: str, assign: dict | None = None) -> "_SymbolicContext":
        return _SymbolicContext(self, comp, dict(assign or {}))

    def apply(self, comp, rule: dict, d=None, xc=None):
        """(d, x) with the component's rule applied (to d, xc: default the symbols)."""
        d = ca.SX(self.d if d is None else d)
        xc = ca.SX(self.xc if xc is None else xc)
        for key, value in rule.items():
            name = f"{comp}.{key}"
            if name in self.d_pos:
                d[self.d_pos[name]] = value
            else:
                xc[self.x_pos[name]] = value
        return d, xc


class _SymbolicContext:
    def __init__(self, modes: _SymbolicModes, comp: str, assign: dict):
        self.modes, self.comp, self.assign = modes, comp, assign

    def _sub(self, e):
        m = self.modes
        if not self.assign:
            return e
        syms = [m.d[m.d_pos[f"{self.comp}.{k}"]] for k in self.assign]
        return ca.substitute(e, ca.vertcat(*syms), ca.vertcat(*[ca.SX(v) for v in self.assign.values()]))

    def value(self, name):
        return self._sub(self.modes.in_xup(self.modes.flat.expr(f"{self.comp}.{name}")))

    def discrete(self, name):
        m, full = self.modes, f"{self.comp}.{name}"
        if full in m.d_pos:
            return self._sub(m.d[m.d_pos[full]])
        return m.xc[m.x_pos[full]]

    def param(self, name):
        return self.modes.p_full[self.modes.flat.p_index(f"{self.comp}.{name}")]

    def trial(self, assign: dict) -> "_SymbolicContext":
        return self.modes.of(self.comp, {**self.assign, **assign})
