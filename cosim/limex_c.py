"""The LIMEX communication step of cosim/limex.py as one C function, called through ctypes.

CasADi generates C for the plant's right-hand side (the ODE form with the affine input inside),
its dense Jacobian and the end-of-step outputs; templates/limex_step.c is the extrapolation table
around them, at fixed order the same operations as LimexStep's CasADi graph (equal to roundoff,
tested), and with order control (CompiledLimex's tolerance, the plant slave's default) fewer
columns where they suffice: paper_2d's 4 ms steps take 2.7 columns and 3.6 right-hand sides on
average instead of 6 and 15.5 (cosim/plant_slave.py has the measurements). The
library is compiled once into the compile cache (solver/cache.py `library`), so a later process
loads it. A communication step is then one ctypes call on preallocated arrays: about 1 us of
Python, against ~15 us for the CasADi graph's call (its MX virtual machine around the compiled
basic steps, and the conversion of its arguments), and the C step itself is faster since each
linear system is one LU and triangular solves instead of CasADi's dense inverse and products.
"""
from __future__ import annotations

import ctypes
from importlib import resources

import casadi as ca
import numpy as np

from blindgrasp.solver import cache

from .limex import normalised, slave_flags

TEMPLATE = "limex_step.c"
STATS = ("basic steps", "columns", "right-hand sides", "Jacobians", "rejected", "unconverged")


def same_step(kept: tuple[float, int] | None, h: float, n_basic: int) -> bool:
    """Whether a Jacobian kept for (h', n') serves a step (h, n_basic): n' = n_basic and h' = h up to
    1e-9 relative (the communication points' differences t_k+1 - t_k vary in the last bits; the
    scaled Jacobian d(h x')/dx is then off by that much, and a W-method takes any matrix). As the
    C loop's test (templates/fused_loop.c)."""
    return kept is not None and kept[1] == n_basic and abs(kept[0] - h) <= 1e-9 * h


class StepFailed(RuntimeError):
    """The C step returned an error code."""


_REASONS = {1: "an evaluation of the plant equations failed", 2: "a Newton matrix I - h J is singular",
            3: "bad arguments", 4: "the state is not finite (at the start or the end of the step)"}


def rows(x: ca.SX, xdot: ca.SX) -> tuple[list[int], list[tuple[int, int]], list[int]]:
    """The rows of x' = F(x): dynamic, kinematic (i, j) with x_i' = x_j exactly and x_j dynamic (an
    angle and its rate), and zero (x_i' = 0: a discrete state held over the step)."""
    n = x.numel()
    zero = [i for i in range(n) if xdot[i].is_zero()]
    candidate = {}
    for i in range(n):
        if i not in zero and xdot[i].is_symbolic():
            j = next((j for j in range(n) if ca.is_equal(xdot[i], x[j])), None)
            if j is not None:
                candidate[i] = j
    dyn = [i for i in range(n) if i not in zero and i not in candidate]
    kin = [(i, j) for i, j in candidate.items() if j in dyn]
    dyn = sorted(dyn + [i for i, j in candidate.items() if j not in dyn])
    return dyn, kin, zero


class CompiledLimex:
    """(x, P, h, n_basic) -> (x(t + h), z(t + h), extra(t + h)) in C; arguments as LimexStep's.

    x, p, xdot, z, zsym, tau, extra, order: as for cosim.limex.LimexStep (xdot, z expressions of
    (x, p, tau); extra of (x, zsym, p)). `order` is the largest extrapolation order the step may be
    called with. Order control (templates/limex_step.c, bg_basic): `tolerance` = (rtol, atol), each
    basic step stops at the first column k >= kmin whose subdiagonal estimate |T_kk - T_k,k-1| is
    within atol + rtol |x| (scaled max norm), and a basic step whose last column fails is made again
    as two halves, at most `depth` times nested; None: fixed order, `order` columns (LimexStep's).
    `stats` accumulates over calls: [accepted basic pieces, columns, right-hand sides beyond the
    Jacobian's, Jacobians, rejected pieces, pieces accepted unconverged at the deepest level]
    (STATS names them). Buffers: `P` (the parameter vector, written in place by the caller), and the
    outputs `xf`, `zf`, `extra`, overwritten by every call. RuntimeError if nothing compiles.
    """

    def __init__(self, x: ca.SX, p: ca.SX, xdot: ca.SX, z: ca.SX, zsym: ca.SX, tau: ca.SX,
                 extra: ca.SX | None = None, order: int = 6, tolerance: tuple[float, float] | None = None,
                 kmin: int = 2, depth: int = 4):
        self.nx, self.np, self.order = x.numel(), p.numel(), int(order)
        self.ctl, self.stats = np.zeros(4), np.zeros(len(STATS))
        h, f, z1, extra1 = normalised(xdot, z, zsym, tau, extra)     # f = d x / d tau
        dyn, kin, zero = rows(x, xdot)
        self.nz, self.nm = z1.numel(), extra1.numel()
        self.rows = {"dynamic": len(dyn), "kinematic": len(kin), "zero": len(zero)}
        template = (resources.files(__package__) / "templates" / TEMPLATE).read_text()
        # what determines the C (cache.library_by_alias): a warm build loads the library without the
        # Jacobian, ca.cse and the code generation (0.3 s for paper_2d, counted in every cosim run)
        what = (ca.Function("what", [x, p, tau, h], [f, z1, extra1]).serialize()
                + repr((dyn, kin, zero, self.order)) + template)

        flags = slave_flags()

        def source() -> str:
            fd = f[dyn]
            jac = ca.horzcat(ca.jacobian(fd, x), ca.jacobian(fd, tau))
            # common subexpressions eliminated (ca.cse): 14 % fewer operations in x' for paper_2d
            fns = [ca.Function("bg_rhs", [x, p, tau, h], [ca.cse(ca.densify(f))]),
                   ca.Function("bg_jac", [x, p, tau, h], [ca.cse(ca.densify(ca.vertcat(ca.vec(jac), f)))]),
                   ca.Function("bg_out", [x, p], [ca.densify(z1), ca.densify(extra1)])]
            gen = ca.CodeGenerator("bg_limex.c", {"with_header": False})
            for fn in fns:
                gen.add(fn)
            sizes = {k: max(getattr(fn, f"sz_{k}")() for fn in fns) for k in ("arg", "res", "iw", "w")}
            pos = {i: a for a, i in enumerate(dyn)}
            arrays = {"bg_dyn": dyn, "bg_kin_row": [i for i, _ in kin], "bg_kin_col": [pos[j] for _, j in kin],
                      "bg_zero": zero}
            defines = {"BG_ND": len(dyn), "BG_NK": len(kin), "BG_NZERO": len(zero), "BG_NX": self.nx,
                       "BG_NZ": self.nz, "BG_NM": self.nm, "BG_ORDER_MAX": self.order,
                       "BG_SZ_ARG": max(sizes["arg"], 4), "BG_SZ_RES": max(sizes["res"], 2),
                       "BG_SZ_IW": max(sizes["iw"], 1), "BG_SZ_W": max(sizes["w"], 1),
                       "BG_RHS": "bg_rhs", "BG_JAC": "bg_jac", "BG_OUT": "bg_out"}
            code = cache.jacobian_at_level(gen.dump(), "bg_jac", flags)      # (cache.JACOBIAN_LEVEL)
            return (code + "\n" + "".join(f"#define {k} {v}\n" for k, v in defines.items())
                    + "".join(f"static const int {k}[] = {{{', '.join(map(str, v or [0]))}}};\n"
                              for k, v in arrays.items())
                    + template)

        self.library = cache.library_by_alias(what, source, "the co-simulation plant's LIMEX step",
                                              flags=flags)
        lib = self._lib = ctypes.CDLL(str(self.library))
        self._step = lib.bg_limex_step
        self._step.restype = ctypes.c_int
        self._jac_of = None                  # (h, n_basic) of the Jacobian left in the work array
        self.x0, self.P = np.zeros(self.nx), np.zeros(self.np)
        self.xf, self.zf, self.extra = np.zeros(self.nx), np.zeros(self.nz), np.zeros(max(self.nm, 1))
        self._work = np.zeros(lib.bg_work_doubles())
        self._iw = np.zeros(lib.bg_iw_ints(), dtype=np.int64)     # casadi_int: long long
        # prebuilt ctypes arguments, no argtypes: nothing is converted per call
        self._step.argtypes = None
        self._ptr = [ctypes.c_void_p(a.ctypes.data)
                     for a in (self.x0, self.P, self.xf, self.zf, self.extra, self._work, self._iw)]
        self._stats = ctypes.c_void_p(self.stats.ctypes.data)
        self._int = [ctypes.c_int(k) for k in range(max(self.order, 64) + 1)]
        self.control(tolerance, kmin, depth)

    def control(self, tolerance: tuple[float, float] | None, kmin: int = 2, depth: int = 4):
        """Order control with (rtol, atol), or fixed order (None); see the class docstring."""
        if tolerance is not None:
            rtol, atol = (float(v) for v in tolerance)
            if not (rtol >= 0 and atol >= 0 and rtol + atol > 0 and 1 <= kmin and 0 <= depth <= 30):
                raise ValueError(f"LIMEX order control: tolerance (rtol, atol) = {tolerance} must be >= 0 and not "
                                 f"both 0, kmin >= 1, 0 <= depth <= 30 (got kmin {kmin}, depth {depth})")
            self.ctl[:] = rtol, atol, kmin, depth
        self.tolerance = tolerance
        self._ctl = ctypes.c_void_p(self.ctl.ctypes.data if tolerance is not None else None)

    def coupled(self, n_p: int, rows, cols, input_positions, curvature: bool):
        """f(p, J, x, first): P assembled in C for a Jacobian-coupled step (see bg_coupled_parameters
        in the C): D[rows[a], cols[b]] = J[a, b], x_ref = x, r from the last call; False if J is not
        finite. rows: the plant input each controller output drives; cols: the state each
        controller input reads (distinct)."""
        nu = len(input_positions)
        entries = [(a, b) for a in range(len(rows)) for b in range(len(cols))]
        i32 = lambda v: np.array(v, dtype=np.intc)          # noqa: E731
        pd = i32([n_p + rows[a] + cols[b] * nu for a, b in entries])
        row, col, upos = i32([rows[a] for a, _ in entries]), i32([cols[b] for _, b in entries]), i32(input_positions)
        mem = np.zeros(self.nx + nu + len(entries))
        self.P[n_p: n_p + nu * self.nx] = 0.0
        fn = self._lib.bg_coupled_parameters
        fn.restype = ctypes.c_int
        ne = len(entries)
        keep = (pd, row, col, upos, mem)
        c = ctypes.c_void_p
        fixed = (c(pd.ctypes.data), c(row.ctypes.data), c(col.ctypes.data), c(upos.ctypes.data), ctypes.c_int(nu))
        # p and x are copied into the step's own buffers (P's head, x0) first: fixed addresses
        P, p_in, x_in = self.P, self.P[:n_p], self.x0
        head = (c(P.ctypes.data), c(P.ctypes.data), ctypes.c_int(n_p))
        tail = (c(x_in.ctypes.data), ctypes.c_int(int(curvature)))
        one, zero, c_ne, c_mem = ctypes.c_int(1), ctypes.c_int(0), ctypes.c_int(ne), c(mem.ctypes.data)
        J_at = [None, None]                 # the last J array and its address

        def assemble(p: np.ndarray, J: np.ndarray, x: np.ndarray, first: bool) -> bool:
            if J is not J_at[0]:
                assert keep and J.size == ne and J.flags.c_contiguous and J.dtype == np.float64
                J_at[:] = J, c(J.ctypes.data)
            p_in[:] = p
            x_in[:] = x
            return fn(*head, J_at[1], c_ne, *fixed, *tail, one if first else zero, c_mem) == 0
        assemble.arrays, assemble.sizes = keep, (ne, nu, int(curvature))     # for cosim/fused.py's loop
        return assemble

    def __call__(self, x, P, h: float, n_basic: int = 1, order: int | None = None, fresh: bool = True):
        """One step from x with the parameter vector P (None: the buffer `P` as it is). fresh=False
        keeps the Jacobian of the last call (if it was for the same h and n_basic; see the C)."""
        self.x0[:] = x
        if P is not None:
            self.P[:] = P
        x0, Pp, xf, zf, ex, w, iw = self._ptr
        key = (h, n_basic)
        fresh = fresh or not same_step(self._jac_of, h, n_basic)
        self._jac_of = None
        i = self._int
        order = order or self.order
        rc = self._step(x0, Pp, ctypes.c_double(h), i[n_basic] if n_basic < len(i) else ctypes.c_int(n_basic),
                        i[order], i[1] if fresh else i[0], self._ctl, self._stats, xf, zf, ex, w, iw)
        if rc:
            raise StepFailed(f"the plant step (C) failed: {_REASONS.get(rc, f'code {rc}')}")
        self._jac_of = key
        return self.xf, self.zf, self.extra[: self.nm]
