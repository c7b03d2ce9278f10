"""Consistent initialisation: complete a partial initial specification with a root-finder.

The scenario fixes some states (e.g. joint angles, the object angle), leaves others free with a
guess, and states conditions on expressions of the states (e.g. tip1.dx = 0: "tips just touching").
Newton's method solves the conditions for the free states; the captured parameters (the
controller's q_i(0)) are then evaluated, and the algebraic variables solved from 0 = g(x0, z, p).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from blindgrasp.components.errors import InitializationError
from blindgrasp.components.system import FlatSystem


@dataclass
class InitialSpec:
    values: dict[str, float] = field(default_factory=dict)     # state name -> value (SI)
    free: dict[str, float] = field(default_factory=dict)       # state name -> guess
    conditions: list[str] = field(default_factory=list)        # observed names that must vanish


def newton(fun, jac, w, what, tol=1e-12, max_iter=50):
    """Damped Newton on fun(w) = 0; raises InitializationError saying which residual stays."""
    r = fun(w)
    for _ in range(max_iter):
        if np.max(np.abs(r), initial=0) < tol:
            return w
        J = jac(w)
        if J.size and np.linalg.cond(J) > 1e14:
            raise InitializationError(f"{what}: the Jacobian is singular (condition {np.linalg.cond(J):.1e}); "
                                      "the free variables are not determined by the conditions")
        step = np.linalg.solve(J, -r)
        t = 1.0
        while t > 1e-6:
            w_new = w + t * step
            r_new = fun(w_new)
            if np.all(np.isfinite(r_new)) and np.linalg.norm(r_new) < np.linalg.norm(r) * (1 - 1e-4 * t):
                break
            t /= 2
        else:
            break
        w, r = w_new, r_new
    if np.max(np.abs(r), initial=0) < tol * 1e3:
        return w
    raise InitializationError(f"{what}: no solution found (residual {np.max(np.abs(r)):.3e} after "
                              f"{max_iter} Newton iterations)")


def _index(names, name, what):
    try:
        return names.index(name)
    except ValueError:
        raise InitializationError(f"initial {what} '{name}': no such state; states are: "
                                  f"{', '.join(names)}") from None


def consistent_state(flat: FlatSystem, p: np.ndarray, spec: InitialSpec):
    """-> (x0, z0, p) with the captured parameters filled in."""
    x0 = np.zeros(flat.x.numel())
    for name, v in spec.values.items():
        x0[_index(flat.x_names, name, "value")] = v
    free = [_index(flat.x_names, n, "free variable") for n in spec.free]
    for name, k in zip(spec.free, free):
        if name in spec.values:
            raise InitializationError(f"initial state '{name}' is both given and free")
        x0[k] = spec.free[name]
    if len(free) != len(spec.conditions):
        raise InitializationError(f"initial specification: {len(spec.conditions)} conditions "
                                  f"({', '.join(spec.conditions) or 'none'}) for {len(free)} free states "
                                  f"({', '.join(spec.free) or 'none'}); they must be equally many")
    p = np.array(p, dtype=float)
    conditions, checks = _initial_functions(flat, tuple(free), tuple(spec.conditions))
    if free:
        xn = x0.copy()

        def fun(wv):
            return np.array(conditions(wv, xn, p)[0]).ravel()

        def jac(wv):
            return np.array(conditions(wv, xn, p)[1])

        sol = newton(fun, jac, x0[free], f"initial conditions {', '.join(spec.conditions)} = 0 "
                                          f"for {', '.join(spec.free)}")
        x0[free] = sol
    invariants, captured = (np.array(v).ravel() for v in checks(x0, p))
    for (name, _, meaning), value in zip(flat.invariants, invariants):
        if abs(value) > 1e-9:
            raise InitializationError(f"initial state: {name} = {value:.3e}, but {meaning} ({name} = 0); "
                                      f"change the initial values, or make some of them free with {name} "
                                      "among the conditions")
    k = 0
    for idx, _ in flat.captures:
        p[idx] = captured[k:k + len(idx)]
        k += len(idx)
    return x0, algebraic_state(flat, x0, p), p


def _initial_functions(flat: FlatSystem, free: tuple, conditions: tuple):
    """(w, x, p) -> (conditions, d conditions/dw) for these free states, and (x, p) -> (invariants,
    captured values); built once per flattened system and specification (a sweep reuses them)."""
    key = ("initial", free, conditions)
    if key not in flat.memo:
        F = None
        if free:
            conds = []
            for c in conditions:
                e = flat.expr(c) if c in flat.observed else None
                if e is None:
                    raise InitializationError(f"initial condition '{c}': no such variable")
                if ca.depends_on(e, flat.z):
                    raise InitializationError(f"initial condition '{c}' depends on algebraic variables; "
                                              "conditions must be functions of the states")
                conds.append(e)
            w = ca.SX.sym("w", len(free))
            xw = ca.SX(flat.x)
            for j, k in enumerate(free):
                xw[k] = w[j]
            cx = ca.substitute(ca.vertcat(*conds), flat.x, xw)
            F = ca.Function("init_conditions", [w, flat.x, flat.p], [cx, ca.jacobian(cx, w)])
        checks = ca.Function("initial_checks", [flat.x, flat.p],
                             [ca.vertcat(*[e for _, e, _ in flat.invariants]),
                              ca.vertcat(*[e for _, e in flat.captures])])
        flat.memo[key] = (F, checks)
    return flat.memo[key]


def algebraic_states(flat: FlatSystem, X: np.ndarray, p) -> np.ndarray:
    """z at many states at once (X: nx x n -> nz x n), one mapped call: g is affine in z (the
    accelerations and multipliers), so two Newton steps from z = 0 settle it to roundoff."""
    n = X.shape[1]
    if not n:
        return np.zeros((flat.z.numel(), 0))
    g, J, z0 = flat.alg, ca.jacobian(flat.alg, flat.z), ca.DM.zeros(flat.z.numel())
    z1 = -ca.solve(ca.substitute(J, flat.z, z0), ca.substitute(g, flat.z, z0))
    z2 = z1 - ca.solve(ca.substitute(J, flat.z, z1), ca.substitute(g, flat.z, z1))
    return np.array(ca.Function("z_of_x", [flat.x, flat.p], [z2]).map(n)(X, p)).reshape(flat.z.numel(), n)


def algebraic_state(flat: FlatSystem, x0, p, guess=None):
    """z solving 0 = g(x0, z, p); the DAE is index 1 only if dg/dz is nonsingular here."""
    G = flat.consistency
    z0 = np.zeros(flat.z.numel()) if guess is None else np.asarray(guess, float)
    return newton(lambda z: np.array(G(x0, z, p)[0]).ravel(), lambda z: np.array(G(x0, z, p)[1]),
                  z0, "algebraic equations at t = 0 (accelerations, multipliers)", tol=1e-9)
