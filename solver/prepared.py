"""Build, flatten and set up a Problem once; simulate it as often as wanted."""
from __future__ import annotations

import hashlib
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from blindgrasp.components import FlatSystem, System

from . import events
from .diagnostics import TIP_TYPES, GraspRoles, grasp_diagnostics, lambda_conventions
from .diagnostics3d import CONTROLLER as CONTROLLER_3D, GraspRoles3D, grasp_diagnostics_3d
from .initialize import InitialSpec, consistent_state
from .problem import Problem
from .result import Result
from .simulate import Simulator
from .units import column_units


@dataclass(repr=False)
class Prepared:
    """Everything built once per problem structure; `simulate` may be called again with other p.

    problem    the Problem it was made from
    system     the built System (components, connections)
    flat       its flattened DAE (FlatSystem: x, z, p and their names)
    simulator  IDAS on that DAE (integrators built once per output grid)
    roles      which components are fingers, tips, object and controller (None without a controller)
    """

    problem: Problem
    system: System
    flat: FlatSystem
    simulator: Simulator
    roles: GraspRoles | None
    prepare_time: float = 0.0            # build + flatten + diagnostics [s]
    units: dict[str, str] = field(default_factory=dict)   # column -> unit

    @property
    def parameters(self) -> dict[str, float]:
        """Default parameter values by name: the names `simulate` takes. Bound knowledge is absent
        (set the plant parameter it is bound to); so are the values captured at t = 0 (q_i(0))."""
        captured = {k for idx, _ in self.flat.captures for k in idx}
        return {n: v for k, (n, v) in enumerate(zip(self.flat.p_names, self.flat.p_values)) if k not in captured}

    def simulate(self, p: Mapping[str, float] | np.ndarray | None = None, progress=None,
                 initial: InitialSpec | None = None) -> Result:
        """Run from the consistent initial state to the problem's stop time.

        p: None (the defaults), a mapping name -> value over FlatSystem.p_names (e.g.
        {"tip1.r": 0.015, "finger1.lengths[2]": 0.04}; a vector parameter may be given whole), or the
        full vector in p_names order. Bindings apply: the controller's knowledge of tip1.r follows
        tip1.r; naming a bound controller parameter is an error that says which plant parameter to
        set. Unknown names raise ModelError listing close matches. The result carries the model
        mismatches of this run (own-valued controller knowledge differing from the plant), and what
        its summary() needs (result.info). progress: callable(t_done, t_end) or None. initial: an
        initial specification to start from instead of the problem's (the same compiled system)."""
        pr = self.problem
        p = self.flat.p_vector(p)
        t0 = _time.perf_counter()
        x0, z0, p = consistent_state(self.flat, p, pr.initial if initial is None else initial)
        init_time = _time.perf_counter() - t0
        compile_before = self.simulator.setup_time
        result = self.simulator.run(x0, z0, p, pr.stop_time, pr.n_samples, pr.on_contact_loss,
                                    progress=progress, max_wall_time=pr.max_wall_time)
        result.mismatches = self.flat.mismatches(p)
        add_balances(result)
        result.info.update(self.run_info(p))
        if self.simulator.hybrid is not None and len(result.time):
            add_event_rows(self.simulator, result, pr.stop_time / (pr.n_samples - 1))
        result.stats.update(init_time=init_time, prepare_time=self.prepare_time,
                            setup_time=self.simulator.setup_time - compile_before)
        return result

    def run_info(self, p) -> dict:
        """Tips and fingers, the tips' own mu, the scenario's identity, the units and the connected
        variables' aliases: for summary/to_csv."""
        pr = self.problem
        tips = [c.name for c in self.system.components.values() if c.type_name in TIP_TYPES]
        fingers = [c.name for c in self.system.components.values()
                   if c.type_name in ("PlanarFinger", "SpatialFinger")]
        # a tip with its own (Coulomb, static) friction coefficient is judged against it
        tip_mu = {tip: float(p[self.flat.p_index(f"{tip}.mu_s")]) for tip in tips
                  if f"{tip}.mu_s" in self.flat.p_names}
        return {"name": pr.name, "description": pr.description, "source": pr.source,
                "sha256": hashlib.sha256(pr.document.encode()).hexdigest() if pr.document else None,
                "stop_time": pr.stop_time, "judgement": pr.judgement, "tips": tips, "fingers": fingers,
                "tip_mu": tip_mu, "states": list(self.flat.x_names), "units": self.units,
                "aliases": self.flat.aliases,
                "title": pr.description or pr.name,
                "conventions": lambda_conventions([t for t in tips if f"{t}.lambda" in self.flat.observed],
                                                  self.roles if type(self.roles) is GraspRoles else None)}

    def __repr__(self):
        f = self.flat
        return (f"Prepared({self.problem.name!r}: {f.x.numel()} states, {f.z.numel()} algebraic, "
                f"{f.p.numel()} parameters, t = 0..{self.problem.stop_time:g} s)")


def prepare(problem: Problem) -> Prepared:
    """Build the system, flatten it (ModelError if it does not), add the grasp diagnostics."""
    t0 = _time.perf_counter()
    system = problem.build()
    flat = system.flatten()
    roles, outputs = run_outputs(system, flat)
    quad = {"damping_work": flat.expr(f"{roles.controller}.damping_power")} if roles else {}
    simulator = Simulator(flat, problem.solver, outputs, quad)
    return Prepared(problem, system, flat, simulator, roles, _time.perf_counter() - t0, column_units(flat))


def run_outputs(system: System, flat: FlatSystem) -> tuple[GraspRoles | None, dict]:
    """(roles, outputs): the columns a run writes besides x and z, as expressions of the flattened
    DAE: the grasp's diagnostics (2-D or 3-D, by the controller's type; E alone without one) and
    every observed variable that is not a state or an algebraic variable."""
    types = {c.type_name for c in system.components.values()}
    if CONTROLLER_3D in types:
        roles = GraspRoles3D.infer(system)
        outputs = grasp_diagnostics_3d(flat, roles)
    elif "BlindGraspController" in types:
        roles = GraspRoles.infer(system)
        outputs = grasp_diagnostics(flat, roles)
    else:
        roles, outputs = None, {"E": flat.energy}
    observed = {k: v for k, v in flat.observed.items() if k not in flat.x_names and k not in flat.z_names}
    return roles, {**outputs, **observed}


def add_balances(result: Result):
    """passivity_residual (eq. 17, corrected): input work - (E(t) - E(0)) - dissipated in the tips."""
    c = result.columns
    if len(result.time):
        c["passivity_residual"] = passivity_residual(c, c["E"][0])


def passivity_residual(c, E0):
    return c["work_in"] - (c["E"] - E0) - c["dissipated"]


def add_event_rows(simulator: Simulator, result: Result, dt: float):
    """The switches' episodes, q and rows (solver/events.py): result.info["event_rows"], what
    results.csv and contact.png merge into the samples."""
    c, contacts = result.columns, result.stats.get("contacts", {})
    events.add_episodes(result.events, {k: v["mode_at_start"] for k, v in contacts.items()},
                        {k: float(c[f"{k}.slip_distance"][0]) for k in contacts if f"{k}.slip_distance" in c})
    events.fill_quadratures(simulator, result, dt)
    rows = events.event_rows(simulator, result)
    rows["passivity_residual"] = passivity_residual(rows, c["E"][0])
    result.info["event_rows"] = rows
