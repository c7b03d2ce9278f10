"""One communication step of the plant as one compiled CasADi Function: extrapolated linearly
implicit Euler (Deuflhard's LIMEX/SEULEX family, Hairer & Wanner, Solving ODEs II, IV.9).

Why not IDAS: restarted at every communication point, IDAS begins again at order 1 with a tiny
step (about 30 internal steps per 1 ms communication step of paper_2d at rtol 1e-10, ~1.2 ms of
wall time). This step has no start-up: each basic step H of the communication step h takes the
Jacobian once and builds the extrapolation table (in normalised time, see LimexStep)

    T_j1:  n_j steps of  (I - (H/n_j) J)(x_{i+1} - x_i) = (H/n_j) F(x_i),   n_j = 1, 2, ..., K
    T_j,k+1 = T_j,k + (T_j,k - T_j-1,k) / (n_j / n_j-k - 1)

of order K, L-stable for the stiff modes (the tip contact, the controller's damping when the
torque is affine in the state, see cosim/coupling.py).

The DAE is made an ODE first: the algebraic equations 0 = g(x, z, p) of the flattened plant are
affine in z (accelerations and rolling multipliers enter linearly), so z = -A(x, p)^-1 g(x, 0, p)
with A = dg/dz, solved symbolically, and x' = f(x, z(x, p), p).

cosim/limex_c.py runs the same method in C (the plant slave's default with jit); this CasADi graph
is the reference it is tested against (at fixed order), and the path without a compiler. Order
control (Deuflhard: each basic step stops at the first column whose subdiagonal estimate
|T_kk - T_k,k-1| meets a tolerance, and is halved where the last one misses it) is the C step's
only: this graph is fixed-order, K columns in every basic step (a data-dependent number of columns
would be an if_else over all of them here, the cost of fixed order anyway).
"""
from __future__ import annotations

import os

import casadi as ca
import numpy as np

from blindgrasp.fmu.codegen import OPT_ENV
from blindgrasp.solver import cache


class NotAffineInZ(ValueError):
    """The algebraic equations are not affine in z: the plant cannot be made an ODE by one solve."""


def ode_form(x: ca.SX, z: ca.SX, p: ca.SX, ode: ca.SX, alg: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(x', z) as expressions of (x, p) (and whatever else ode, alg depend on), z eliminated from
    0 = g(x, z, p) = A z + b."""
    A = ca.jacobian(alg, z)
    if ca.depends_on(A, z):
        raise NotAffineInZ("the algebraic equations are not affine in the algebraic variables")
    b = ca.substitute(alg, z, ca.SX.zeros(z.sparsity()))
    z_of_x = -ca.solve(A, b)
    return ca.substitute(ode, z, z_of_x), z_of_x


def normalised(xdot: ca.SX, z: ca.SX, zsym: ca.SX, tau: ca.SX, extra: ca.SX | None):
    """(h, f, z1, extra1): the step length symbol h, f = h x' (d x / d tau, normalised time), and z,
    extra (extra's zsym replaced by z) at the end of the step, tau = 1. Shared by LimexStep and
    cosim/limex_c.py's CompiledLimex."""
    h = ca.SX.sym("h")
    extra = ca.SX.zeros(0) if extra is None else ca.substitute(extra, zsym, z)
    z1, extra1 = ca.substitute([z, extra], [tau], [ca.SX(1)])
    return h, h * xdot, z1, extra1


def slave_flags() -> tuple[str, ...]:
    """The compile cache's flags with the co-simulation slaves' optimisation level: the FMUs' own
    ($BLINDGRASP_FMU_OPT, fmu/codegen.py OPT_ENV; default the cache's), for the plant slave's compiled
    step (cosim/limex_c.py) and helpers. The test suite builds its slaves at -O0: there the compile
    dominates (paper_2d's C step: 2 s at -O0, 12 s at -O1, 20 s at -O2, one function of ~30k
    operations; at -O0 it runs 3.5x slower)."""
    level = os.environ.get(OPT_ENV)
    return (level, *cache.FLAGS[1:]) if level else cache.FLAGS


class LimexStep:
    """Builds (x, p, h) -> (x(t + h), z(t + h), extra(t + h)) for a given number of basic steps.

    x, p       symbols;  xdot, z: expressions of (x, p, tau) (see ode_form), tau = (t - t_k) / h
    extra      expression of (x, z, p) evaluated at the end of the step (e.g. contact monitors)
    order      K, the columns of the extrapolation table (order K in the step)
    jit        compile the basic step to C (once: every number of basic steps reuses it)

    In normalised time s = tau the ODE is made autonomous, w = [x; tau], w' = [h x'(x, tau); 1].
    """

    def __init__(self, x: ca.SX, p: ca.SX, xdot: ca.SX, z: ca.SX, zsym: ca.SX, tau: ca.SX,
                 extra: ca.SX | None = None, order: int = 4, jit: bool = True, name: str = "plant_step"):
        self.nx, self.np, self.order, self.jit, self.name = x.numel(), p.numel(), int(order), jit, name
        h, f, z1, extra1 = normalised(xdot, z, zsym, tau, extra)
        w = ca.vertcat(x, tau)
        Fw = ca.vertcat(f, 1)
        self.basic = self._basic(w, p, h, Fw)
        self.out = ca.Function(f"{name}_out", [x, p], [z1, extra1])
        if jit:
            self.basic, self.out = cache.compiled([self.basic, self.out], name, slave_flags())
        self._steps: dict[int, ca.Function] = {}

    def _basic(self, w, p, h, Fw) -> ca.Function:
        """One basic step of normalised length ds: the extrapolation table (module docstring)."""
        F = ca.Function("F", [w, p, h], [Fw])
        J = ca.Function("J", [w, p, h], [ca.jacobian(Fw, w)])
        n = w.numel()
        w0, pm, hm, ds = ca.MX.sym("w", n), ca.MX.sym("p", p.numel()), ca.MX.sym("h"), ca.MX.sym("ds")
        eye = ca.MX.eye(n)
        Jw = J(w0, pm, hm)
        seq = list(range(1, self.order + 1))
        T = []
        for nj in seq:
            hj = ds / nj
            Minv = ca.solve(eye - hj * Jw, eye)          # one factorisation per column
            wi = w0
            for _ in range(nj):
                wi = wi + Minv @ (hj * F(wi, pm, hm))
            row = [wi]
            for k in range(1, len(T) + 1):              # Aitken-Neville
                row.append(row[k - 1] + (row[k - 1] - T[-1][k - 1]) / (nj / seq[len(T) - k] - 1.0))
            T.append(row)
        return ca.Function(f"{self.name}_basic", [w0, pm, hm, ds], [T[-1][-1]])

    def function(self, n_basic: int) -> ca.Function:
        """The step with n_basic basic steps of length h / n_basic; built once per n_basic."""
        fn = self._steps.get(n_basic)
        if fn is None:
            x0, p, h = ca.MX.sym("x", self.nx), ca.MX.sym("p", self.np), ca.MX.sym("h")
            w = ca.vertcat(x0, 0)
            for _ in range(n_basic):
                w = self.basic(w, p, h, 1.0 / n_basic)
            x = w[: self.nx]
            z, extra = self.out(x, p)
            fn = self._steps[n_basic] = ca.Function(f"{self.name}_{n_basic}", [x0, p, h], [x, z, extra],
                                                    ["x", "p", "h"], ["xf", "zf", "extra"])
        return fn


def basic_steps(h: float, h_max: float) -> int:
    """Number of basic steps of at most h_max in a communication step h."""
    return max(1, int(np.ceil(h / h_max - 1e-9)))
