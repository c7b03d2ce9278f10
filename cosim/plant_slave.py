"""The plant of a scenario (fingers, tips, object: everything but the controller) as an IDAS slave.

The scenario's system is rebuilt without the controller; each finger torque input the controller
drove is connected to a ConstantTorque source whose parameters are the slave's inputs
`<finger>.u[k]` (a zero-order hold over the communication step). The result is flattened once and
stepped with CasADi's IDAS, one integrator per step size, built once and reused.

Speed (issue 7, item 5): a communication step is ONE call (`step_function`): consistent z, the
integration and the contact monitors at the end, with the step length h and the input as
parameters (time runs over tau in [0, 1], x' scaled by h), so the same code serves every h and the
Jacobian coupling (below) without being rebuilt. Two integrators:
  "idas"   (default) IDAS restarted at each communication point, as accurate as the monolithic run
           (one compiled CasADi Function);
  "limex"  the extrapolated linearly implicit Euler step of cosim/limex.py: no start-up cost, for
           large communication steps (Jacobian coupling). With jit (the default) it runs as one C
           function through ctypes (cosim/limex_c.py: ~12 us for paper_2d's 4 ms step with its order
           control, 31 us at fixed order 6, against ~100 us for the CasADi graph), compiled once
           into the cache; without, on CasADi's graph (fixed order).

Contact modes (coulomb tips, cosim/plant_modes.py): a plant whose tips switch stick / slip /
separated steps on IDA with root finding instead (method "idas"; "limex" refuses it): the modes are
chosen at exit_initialization with the inputs of t0, switched at located crossings inside each step
and at a communication point where the inputs' jump crossed an indicator; they persist across steps
(discrete states), and `mode_switches` lists the switches (the master's Result.events).

Affine input (Jacobian coupling, cosim/coupling.py): the torque input over the step is
u(t) = u_k + D (x(t) - x_ref), D = du/dx from the controller's directional derivatives, x_ref the
state the controller's u_k was evaluated at; D = 0 is the zero-order hold.

Consistent start of every step. After an input jump the algebraic variables z (accelerations,
rolling multipliers) of the previous step's end no longer solve 0 = g(x, z, p), and IDAS needs
consistent z *and* x'. Letting IDAS find them (calc_ic) proved fragile here: IDACalcIC fails on the
torque jump at the first step, and even with consistent z it fails its line search on nearly
consistent starts (t = 0.07 s of paper_2d, for any tolerance 1e-8..1e-10 and any first_time), while
without calc_ic CasADi starts IDAS from x' = 0 (init_xdot is fixed when the integrator is built) and
the first error test fails down to h ~ 1e-11. So the slave makes the start consistent itself:
  - z from 0 = g(x, z, p), which is affine in z: z = z_g - A^-1 g(x, z_g, p), A = dg/dz, twice
    (a refinement for roundoff), inside the step Function;
  - x'_k = f(x_k, z_k, p), and IDAS integrates the deviation e from the tangent line,
        x(tau) = x_k + tau x'_k + e(tau),   e' = f(x, z, p) - x'_k,   0 = g(x, z, p),
    whose consistent start is e(0) = 0, e'(0) = 0: exactly what CasADi passes with calc_ic off.
The solution is the same as IDAS on x; the error test on e is slightly stricter (|e| << |x|).
"""
from __future__ import annotations

from contextlib import nullcontext

from collections.abc import Mapping, Sequence

import math
import warnings

import casadi as ca
import numpy as np

from blindgrasp.components import ModelError, System
from blindgrasp.solver.initialize import consistent_state
from blindgrasp.solver.cache import build_integrator, compiled
from blindgrasp.solver.plant import plant_system as _plant_system
from blindgrasp.solver import Problem
from blindgrasp.solver.quiet import held_stderr
from blindgrasp.solver.simulate import SolverOptions, first_line

from .fastcall import FastCall
from .limex import LimexStep, NotAffineInZ, basic_steps, ode_form, slave_flags
from .limex_c import STATS, CompiledLimex
from .plant_modes import ModeSteps
from .slave import ContactLost, CosimError, Slave, SlaveError


def plant_system(problem: Problem, exclude: Sequence[str] | None = None) -> tuple[System, dict[str, str]]:
    """blindgrasp.solver.plant.plant_system, its errors as CosimError."""
    try:
        return _plant_system(problem, exclude)
    except ModelError as err:
        raise CosimError(str(err)) from None


class PlantSlave(Slave):
    """IDAS slave of a scenario's plant.

    problem          the Problem (blindgrasp.solver) whose plant this is
    name             slave name
    exclude          components left out (default: the BlindGraspController)
    observe          observed variables (e.g. tip1.f, tip1.lambda, object.theta) added to the outputs
    parameters       plant parameter overrides by flattened name (e.g. tip1.k)
    options          IDAS settings (default: the scenario's `solver:`; jit compiles the step once)
    on_contact_loss  "stop" (raise ContactLost at the first communication point where a monitored
                     expression, a tip force f, is <= 0) or "continue"; default: the scenario's setting
    method           "idas" (default) or "limex" (see the module docstring; coulomb tips: idas)
    limex_jacobian_every  "limex" in C: the plant's Jacobian is evaluated every so many steps and kept
                     in between (default 2; 1: every step; see cosim/templates/limex_step.c)
    limex_order, limex_step  largest order K and longest basic step [s] of "limex" (default 6, 4 ms)
    limex_rtol, limex_atol  "limex" in C: order control (Deuflhard's; cosim/templates/limex_step.c):
                     each basic step stops at the first column k >= 2 whose subdiagonal estimate
                     |T_kk - T_k,k-1| is within atol + rtol |x| (max over the states), and one whose
                     K-th column still misses it is made again as two halves (at most 4 times nested;
                     counted: limex_stats). Default 1e-5, 1e-7; limex_rtol None: fixed order K (the
                     CasADi graph without a compiler is always fixed-order). Measured on paper_2d
                     with the Jacobian coupling, 6 s: the plant's own error in theta (against the
                     same loop at rtol 1e-11) 8.2e-8 / 7.7e-8 / 5.0e-8 rad at h = 4 / 2 / 1 ms, 1/1100,
                     1/160, 1/30 of the coupling's (9.0e-5, 1.26e-5, 1.50e-6 rad against the monolithic
                     run); 2.7 / 2.3 / 2.1 columns a basic step, 5.5 % of the 4 ms basic steps halved.
                     Fixed order 6 was 6.4e-6 rad off at 4 ms (the steps the control halves) for 15.5
                     right-hand sides a step against 3.6.

    Inputs: <finger>.u[k] [N.m]. Outputs: every differential state (<finger>.q[k], <finger>.qd[k],
    object.x[1], object.theta, ...) and the observed variables asked for. Outputs that depend on z
    are evaluated with the current inputs.
    """

    METHODS = ("idas", "limex")

    def __init__(self, problem: Problem, name: str = "plant", exclude: Sequence[str] | None = None,
                 observe: Sequence[str] = (), parameters: Mapping[str, float] | None = None,
                 options: SolverOptions | None = None, on_contact_loss: str | None = None,
                 method: str = "idas", limex_order: int = 6, limex_step: float = 4e-3,
                 limex_jacobian_every: int = 2, limex_rtol: float | None = 1e-5, limex_atol: float = 1e-7):
        super().__init__(name)
        sc = self.problem = problem
        self.system, self._input_param = plant_system(sc, exclude)
        try:
            self.flat = flat = self.system.flatten()
        except ModelError as err:
            raise CosimError(f"{sc.source}: the plant without the controller does not flatten: {err}") from None
        switching = [c.name for c in flat.components.values() if c.frequent_events]
        if switching and method != "idas":   # the LIMEX step has no event location
            raise CosimError(f"slave '{name}': method {method!r} runs rolling contacts only; "
                             f"{', '.join(switching)} switch(es) contact modes (contact: coulomb): use method "
                             "'idas' (IDA with the mode switches located inside each step; with the Jacobian "
                             "coupling too)")
        self.options = options or sc.solver
        self.on_contact_loss = on_contact_loss or sc.on_contact_loss
        if self.on_contact_loss not in ("stop", "continue"):
            raise CosimError(f"on_contact_loss: expected 'stop' or 'continue', got {self.on_contact_loss!r}")
        if method not in self.METHODS:
            raise CosimError(f"slave '{name}': method {method!r}: expected one of {', '.join(self.METHODS)}")
        if not (limex_step > 0 and int(limex_order) >= 1):
            raise CosimError(f"slave '{name}': limex_step must be > 0 s and limex_order >= 1")
        self.method, self.limex_order, self.limex_step = method, int(limex_order), float(limex_step)
        if not int(limex_jacobian_every) >= 1:
            raise CosimError(f"slave '{name}': limex_jacobian_every must be >= 1 (steps)")
        self.limex_jacobian_every = int(limex_jacobian_every)
        if limex_rtol is not None and not (limex_rtol >= 0 and limex_atol >= 0 and limex_rtol + limex_atol > 0):
            raise CosimError(f"slave '{name}': limex_rtol and limex_atol must be >= 0 and not both 0 "
                             f"(got {limex_rtol}, {limex_atol}); limex_rtol None: fixed order")
        self.limex_tolerance = None if limex_rtol is None else (float(limex_rtol), float(limex_atol))
        self._jac_age = 0
        self._spec = sc.initial
        self._inputs = list(self._input_param)
        self._input_index = {n: flat.p_index(p) for n, p in self._input_param.items()}
        self.input_positions = np.array([self._input_index[n] for n in self._inputs], dtype=int)
        missing = [n for n in observe if n not in flat.observed]
        if missing:
            raise CosimError(f"slave '{name}': no variable(s) {', '.join(missing)} in the plant")
        self._outputs = list(flat.x_names) + [n for n in observe if n not in flat.x_names]
        self._x_index = {n: k for k, n in enumerate(flat.x_names)}
        self._p_start = np.array(flat.p_values, dtype=float)
        for n, v in (parameters or {}).items():
            if n in self._input_param.values() or n not in flat.p_names:
                raise CosimError(f"slave '{name}': '{n}' is not a parameter of the plant (an input or "
                                 f"unknown); parameters are: {', '.join(flat.p_names)}")
            self._p_start[flat.p_index(n)] = float(v)
        # contact modes (coulomb tips): switched inside each step (cosim/plant_modes.py); the
        # components with modes report their own separation, located in time, not by a monitor
        owners = {n.split(".")[0] for n, _, _ in flat.zero_crossings} if switching else set()
        self.monitors = [m for m in flat.monitors if m[0].split(".")[0] not in owners]   # (name, > 0, event)
        self._build_symbols()
        self.modes = ModeSteps(self) if switching else None
        self.mode_switches: list[dict] = []   # Result.events' format (Hybrid.switch), in time order
        self._modes_chosen = True
        self._step_fn: dict = {}
        self._by_h: dict = {}                 # communication step -> its step function
        self._checked_steps: set = set()      # step functions that refuse a non-finite state themselves
        self._P_views: tuple = (None,)        # (buffer, its pieces) of the last _full_p(out=)
        self._P_ready = False                 # the C step's P already holds this step's parameters
        self._plans: dict[tuple, tuple] = {}
        self.t = float("nan")
        self.x = self.z = self.p = None
        self.D = np.zeros((len(self._inputs), flat.x.numel()))   # du/dx over the step (0: zero-order hold)
        self.r = np.zeros(len(self._inputs))
        self.x_ref = None
        self.coupling = None                  # a JacobianCoupling (cosim/coupling.py) sets itself here
        self._z_current = False
        self.contact_note = ""

    # -- the DAE with the affine input -----------------------------------------------------------
    def _build_symbols(self):
        """ode, alg with each input u_i = p_i + sum_j D_ij (x_j - x_ref_j) + r_i tau^2;
        parameters P = [p, D, x_ref, r]."""
        flat = self.flat
        nx, nu = flat.x.numel(), len(self._inputs)
        D = ca.SX.sym("D", nu, nx)
        x_ref = ca.SX.sym("x_ref", nx)
        idx = [self._input_index[n] for n in self._inputs]
        r = ca.SX.sym("r", nu)                  # curvature correction, see set_input_jacobian
        self._tau = tau = ca.SX.sym("tau")      # time over the step / h, in [0, 1]
        u_affine = ca.vertcat(*[flat.p[k] for k in idx]) + D @ (flat.x - x_ref) + r * tau ** 2
        u_sym = ca.vertcat(*[flat.p[k] for k in idx])
        self._u_affine = u_affine
        # substitute the inputs by fresh symbols first, so that p itself keeps them as u_k
        u_hold = ca.SX.sym("u_k", nu)
        self._with_input = lambda e: ca.substitute(ca.substitute(e, u_sym, u_hold), u_hold, u_affine)
        ode, alg = self._with_input(flat.ode), self._with_input(flat.alg)
        self._P = ca.vertcat(flat.p, ca.vec(D), x_ref, r)
        self._ode, self._alg = ode, alg
        ode0, alg0 = ca.substitute([ode, alg], [tau], [ca.SX(0)])   # at the communication point
        self._ode0, self._alg0 = ode0, alg0
        A = ca.jacobian(alg0, flat.z)
        zg = ca.SX.sym("z_guess", flat.z.numel())
        r0 = ca.substitute(alg0, flat.z, zg)
        A0 = ca.substitute(A, flat.z, zg)
        z1 = zg - ca.solve(A0, r0)
        z2 = z1 - ca.solve(ca.substitute(A, flat.z, z1), ca.substitute(alg0, flat.z, z1))
        self._z_of = FastCall(self._compiled("consistent_z", [flat.x, zg, self._P],
                                             [z2, ca.substitute(ode0, flat.z, z2)]))
        self._mon = ca.vertcat(*[e for _, e, _ in self.monitors]) if self.monitors else ca.SX.zeros(0)

    def _compiled(self, name, inputs, outputs) -> ca.Function:
        """A Function of SX expressions, its C code from the compile cache when the options say jit
        (evaluated every step: the virtual machine costs ~0.1-0.3 ms a call for the symbolic solves here),
        at the slaves' level as the LIMEX step (limex.slave_flags)."""
        fn = ca.Function(name, inputs, outputs)
        return compiled([fn], f"slave '{self.name}': {name}", slave_flags())[0] if self.options.jit else fn

    def _full_p(self, out: np.ndarray | None = None) -> np.ndarray:
        """P = [p, vec(D), x_ref, r] (into `out` if given)."""
        x_ref = self.x if self.x_ref is None else self.x_ref
        if out is None:
            return np.concatenate([self.p, self.D.ravel(order="F"), x_ref, self.r])
        views = self._P_views
        if views[0] is not out:     # out's pieces, vec(D) as the (inputs x states) matrix it stores
            n_p, (nu, nx) = len(self.p), self.D.shape
            views = self._P_views = (out, out[:n_p], out[n_p: n_p + nu * nx].reshape((nu, nx), order="F"),
                                     out[n_p + nu * nx: n_p + nu * nx + nx], out[n_p + nu * nx + nx:])
        _, p, D, xr, r = views
        p[:], D[:], xr[:], r[:] = self.p, self.D, x_ref, self.r
        return out

    def set_input_jacobian(self, D: np.ndarray | None, x_ref: np.ndarray | None = None,
                           r: np.ndarray | None = None):
        """Affine input over the next steps: u(t) = u + D (x(t) - x_ref) + r tau^2 (Jacobian coupling).

        D      (inputs x states) du/dx, None or zeros: the zero-order hold
        x_ref  the state u was evaluated at (default: the state at the start of each step)
        r      what the affine input missed over the last step (the law's curvature), extrapolated
               as r tau^2, tau = (t - t_k) / h (zero by default)"""
        nu, nx = len(self._inputs), self.flat.x.numel()
        D = np.zeros((nu, nx)) if D is None else np.asarray(D, dtype=float).reshape(nu, nx)
        self._affine(D, None if x_ref is None else np.array(x_ref, dtype=float).ravel(),
                     np.zeros(nu) if r is None else np.array(r, dtype=float).ravel())

    def _affine(self, D: np.ndarray, x_ref: np.ndarray | None, r: np.ndarray):
        """set_input_jacobian for arrays of the right shape that the caller no longer changes."""
        # a sum is finite unless a term is not (or it overflows: then the exact test decides)
        if not math.isfinite(D.sum()) and not np.isfinite(D).all():
            raise SlaveError(f"{self.name}: input Jacobian is not finite")
        self.D, self.x_ref, self.r = D, x_ref, r
        self._z_current = False
        self._P_ready = False

    # -- life cycle ----------------------------------------------------------------------------
    def setup(self, t0: float):
        """Initial state from the scenario's `initial:` section (consistent_state), inputs zero."""
        x0, z0, p = consistent_state(self.flat, self._p_start.copy(), self._spec)
        self.t, self.x, self.z, self.p = float(t0), x0, z0, p
        self.D[:] = 0.0
        self.r[:] = 0.0
        self.x_ref = None
        self._P_ready = False
        self._jac_age = 0
        if getattr(self, "_c_limex", None) is not None:
            self._c_limex._jac_of = None           # a new run: a fresh Jacobian first
        if self.coupling is not None:
            self.coupling.reset()
        self._z_current = True
        self.contact_note = ""
        self.mode_switches = []
        self._modes_chosen = self.modes is None

    def exit_initialization(self):
        """Contact modes: each component chooses its mode now, with the inputs of t0 (as the
        monolithic run does with the controller's torques at t = 0)."""
        if not self._modes_chosen:
            self._choose_modes()

    def _choose_modes(self):
        if not self._z_current:
            self.z = self._consistent_z()
        try:
            self.x, self.z, _ = self.modes.initial(self.x, self.z, self._full_p())
        except ModelError as err:
            raise CosimError(str(err)) from None
        self._modes_chosen, self._z_current = True, True

    def set(self, values: Mapping[str, float]):
        index, p = self._input_index, self.p
        try:        # the common case at a glance: known names, finite numbers
            plain = math.isfinite(sum(values.values())) and index.keys() >= values.keys()
        except TypeError:
            plain = False
        pairs = ((index[n], v) for n, v in values.items()) if plain else self._checked_inputs(values, index)
        for k, v in pairs:
            if v != p[k]:
                p[k] = v
                self._z_current = False

    def get(self, names: Sequence[str]) -> np.ndarray:
        if self.x is None:
            raise SlaveError(f"{self.name}: not set up (call setup(t0) first)")
        key = tuple(names)
        plan = self._plans.get(key)
        if plan is None:
            plan = self._plans[key] = self._plan(key)
        kind, what = plan
        if kind == "x":
            return self.x[what]
        if not self._z_current:
            self.z = self._consistent_z()
            self._z_current = True
        return what(self.x, self.z, self.p)[0].copy()

    def _plan(self, names):
        if all(n in self._x_index for n in names):
            return "x", np.array([self._x_index[n] for n in names], dtype=int)
        missing = [n for n in names if n not in self.flat.observed]
        if missing:
            self._check_names(missing, self._outputs, "output")
        f = self.flat
        return "fn", FastCall(self._compiled("plant_outputs", [f.x, f.z, f.p],
                                             [ca.vertcat(*[f.expr(n) for n in names])]))

    def feedthrough(self) -> dict[str, set[str]]:
        """The states integrate the torques (no direct feedthrough); observed variables that may
        involve z (accelerations, multipliers, forces) depend on them directly."""
        return {o: set() if o in self._x_index else set(self._inputs) for o in self._outputs}

    def do_step(self, t: float, h: float):
        if self.x is None:
            raise SlaveError(f"{self.name}: not set up (call setup(t0) first)")
        self._check_step_start(t)
        t_next = t + h                  # the master's next communication point, exactly
        if self.coupling is not None:
            self.coupling.before_step(self)
        if self.modes is not None:
            self._mode_step(t, h)
            return
        F = self._by_h.get(h) or self.step_function(h)
        try:
            with held_stderr() if self.method == "idas" else nullcontext():   # CasADi's IDAS prints
                x, z, mon = (a.copy() for a in F(self.x, self.z, None, h))        # its failures' inputs
        except RuntimeError as err:         # (StepFailed is one)
            raise SlaveError(f"{self.name}: {'IDAS' if self.method == 'idas' else 'the plant step'} failed "
                             f"between t = {t:.6g} s and t = {t + h:.6g} s: {first_line(err)}") from None
        if F not in self._checked_steps and not math.isfinite(x.sum() + z.sum()) and \
                not (np.isfinite(x).all() and np.isfinite(z).all()):
            raise SlaveError(f"{self.name}: the state is not finite at t = {t + h:.6g} s")
        self.x, self.z, self.t = x, z, t_next
        self._z_current = True          # up to the integrator's tolerance; steps start from a fresh solve
        self._check_monitors(mon)

    def _mode_step(self, t: float, h: float):
        """A step with contact modes: IDA with their switches located inside it (cosim/plant_modes.py)."""
        if not self._modes_chosen:
            self._choose_modes()
        if not self._z_current:
            self.z = self._consistent_z()
        P = self._full_p()
        run = self.modes.step(self.x, self.z, P, t, h, self.on_contact_loss)
        self.mode_switches += [{**e, "slave": self.name} for e in run.events]
        if run.status == "failed":
            raise SlaveError(f"{self.name}: the plant step from t = {t:.6g} s to t = {t + h:.6g} s failed: "
                             f"{run.message}")
        if run.status == "contact_lost":
            raise ContactLost(f"{self.name}: {run.message}")
        x, z = run.end()
        if not (np.isfinite(x).all() and np.isfinite(z).all()):
            raise SlaveError(f"{self.name}: the state is not finite at t = {t + h:.6g} s")
        if run.message and not self.contact_note:
            self.contact_note = run.message
        self.x, self.z, self.t = x, z, t + h
        self._z_current = True
        if self.monitors:
            if not hasattr(self, "_monitors_of"):
                self._monitors_of = FastCall(self._compiled("monitors", [self.flat.x, self.flat.z, self._P], [self._mon]))
            self._check_monitors(self._monitors_of(x, z, P)[0])

    def step_function(self, h: float) -> ca.Function:
        """(x, z guess, P, h) -> (x(t + h), z(t + h), monitors(t + h)): one communication step
        (P None: the slave's current [p, vec(D), x_ref, r]). IDAS: one Function for every h;
        limex: one per number of basic steps (in C: one for all)."""
        key = basic_steps(h, self.limex_step) if self.method == "limex" else 0
        F = self._step_fn.get(key)
        if F is None:
            c = self._compiled_limex() if self.method == "limex" and self.options.jit else None
            if c is not None:               # one ctypes call (cosim/limex_c.py), P written in place
                def F(x, zg, P, h, n=key):
                    if P is None and not self._P_ready:
                        self._full_p(out=c.P)
                    self._P_ready = False
                    return c(x, P, h, n, fresh=self._fresh_jacobian())
                self._checked_steps.add(F)  # the C step itself refuses a state that is not finite
            else:
                fn = FastCall(self._idas_step() if self.method == "idas" else self._limex_step(key))

                def F(x, zg, P, h):
                    return fn(x, zg, self._full_p() if P is None else P, h)
            self._step_fn[key] = F
        self._by_h[h] = F
        return F

    def _idas_step(self) -> ca.Function:
        flat, o = self.flat, self.options
        nx = flat.x.numel()
        xk, xdk = ca.SX.sym("x_k", nx), ca.SX.sym("xdot_k", nx)
        e, tau, h = ca.SX.sym("e", nx), self._tau, ca.SX.sym("h")
        # x(tau) = x_k + tau h x'_k + e(tau), tau in [0, 1]: consistent start e = 0, e' = 0
        ode, alg = ca.substitute([self._ode, self._alg], [flat.x], [xk + tau * h * xdk + e])
        dae = {"t": tau, "x": e, "z": flat.z, "p": ca.vertcat(self._P, xk, xdk, h),
               "ode": h * (ode - xdk), "alg": alg}
        opts = {"abstol": o.abstol, "reltol": o.reltol, "max_num_steps": o.max_num_steps,
                "suppress_algebraic": o.suppress_algebraic, "calc_ic": False}
        # thousands of steps: compiled code pays for itself, so a cache miss compiles now
        I = build_integrator(f"{self.name}_idas", dae, 0.0, 1.0, opts, o.jit, wait=True)
        x, zg, P, hm = (ca.MX.sym("x", nx), ca.MX.sym("z", flat.z.numel()), ca.MX.sym("P", self._P.numel()),
                        ca.MX.sym("h"))
        z0, xd0 = self._z_of.fn(x, zg, P)
        sol = I(x0=ca.MX.zeros(nx), z0=z0, p=ca.vertcat(P, x, xd0, hm))
        xf = x + hm * xd0 + sol["xf"]
        mon = self._compiled("monitors", [flat.x, flat.z, self._P], [self._mon])(xf, sol["zf"], P)
        return ca.Function(f"{self.name}_step", [x, zg, P, hm], [xf, sol["zf"], mon])

    def _c_coupled(self, rows, cols, curvature: bool):
        """(J, first) -> None: the next step's parameters of a Jacobian coupling assembled in C
        (CompiledLimex.coupled), the slave's D, x_ref, r then views of them; None without the C step."""
        c = self._compiled_limex() if self.method == "limex" and self.options.jit else None
        if c is None:
            return None
        n_p, (nu, nx) = len(self._p_start), self.D.shape
        assemble = c.coupled(n_p, rows, cols, self.input_positions, curvature)
        D = c.P[n_p: n_p + nu * nx].reshape((nu, nx), order="F")
        x_ref, r = c.P[n_p + nu * nx: n_p + nu * nx + nx], c.P[n_p + nu * nx + nx:]

        def coupled(J: np.ndarray, first: bool):
            if first:
                D[:] = 0.0
            if not assemble(self.p, J, self.x, first):
                raise SlaveError(f"{self.name}: input Jacobian is not finite")
            self.D, self.x_ref, self.r = D, x_ref, r
            self._z_current = False
            self._P_ready = True
        coupled.assemble, coupled.views = assemble, (D, x_ref, r)     # for cosim/fused.py's loop
        return coupled

    @property
    def limex_stats(self) -> dict[str, float] | None:
        """The C LIMEX step's counters since it was built (cosim/limex_c.py STATS: basic steps,
        columns, right-hand sides, Jacobians, rejected and unconverged basic steps); None without it."""
        c = getattr(self, "_c_limex", None)
        return None if c is None else dict(zip(STATS, c.stats.tolist()))

    def _fresh_jacobian(self) -> bool:
        """Whether this step evaluates the plant's Jacobian (every limex_jacobian_every steps)."""
        self._jac_age = (self._jac_age + 1) % self.limex_jacobian_every
        return self._jac_age == 1 % self.limex_jacobian_every

    def _ode_form(self) -> tuple[ca.SX, ca.SX]:
        """(x', z) of (x, P, tau): z eliminated (cosim/limex.py ode_form), built once."""
        if not hasattr(self, "_ode_z"):
            flat = self.flat
            try:
                self._ode_z = ode_form(flat.x, flat.z, self._P, self._ode, self._alg)
            except NotAffineInZ as err:
                raise CosimError(f"slave '{self.name}': method 'limex': {err}") from None
        return self._ode_z

    def _compiled_limex(self) -> CompiledLimex | None:
        """The LIMEX step in C (cosim/limex_c.py), or None (with a warning) if it does not compile."""
        if not hasattr(self, "_c_limex"):
            xdot, z = self._ode_form()
            flat = self.flat
            try:
                self._c_limex = CompiledLimex(flat.x, self._P, xdot, z, flat.z, self._tau, self._mon,
                                              order=self.limex_order, tolerance=self.limex_tolerance)
            except RuntimeError as err:
                warnings.warn(f"slave '{self.name}': the C plant step does not compile ({first_line(err)}); "
                              "using CasADi's", RuntimeWarning, stacklevel=3)
                self._c_limex = None
        return self._c_limex

    def _limex_step(self, n_basic: int) -> ca.Function:
        flat = self.flat
        if not hasattr(self, "_limex"):
            xdot, z = self._ode_form()
            self._limex = LimexStep(flat.x, self._P, xdot, z, flat.z, self._tau, self._mon, order=self.limex_order,
                                    jit=self.options.jit, name=f"{self.name}_limex")
        step = self._limex.function(n_basic)
        x, zg, P, hm = (ca.MX.sym("x", flat.x.numel()), ca.MX.sym("z", flat.z.numel()),
                        ca.MX.sym("P", self._P.numel()), ca.MX.sym("h"))
        xf, zf, mon = step(x, P, hm)
        return ca.Function(f"{self.name}_step", [x, zg, P, hm], [xf, zf, mon])

    # -- consistency ---------------------------------------------------------------------------
    def _consistent_z(self):
        """z with 0 = g(x, z, p) (affine in z), from the last z."""
        z = self._z_of(self.x, self.z, self._full_p())[0].copy()
        if not np.all(np.isfinite(z)):
            raise SlaveError(f"{self.name}: no consistent accelerations and multipliers at t = {self.t:.6g} s "
                             "(the algebraic equations are singular there: the DAE is not index 1)")
        return z

    def _check_monitors(self, v: np.ndarray):
        """The components' monitors (a tip's contact force f) must stay > 0 after t0."""
        if not len(v) or min(v.tolist()) > 0:
            return
        k = int(np.flatnonzero(~(v > 0))[0])
        name, _, event = self.monitors[k]
        note = f"{event} at t = {self.t:.6g} s ({name} = {v[k]:.3e})"
        if self.on_contact_loss == "stop":
            raise ContactLost(f"{self.name}: {note}")
        if not self.contact_note:
            self.contact_note = note + ", run continued as asked"
