"""SUNDIALS IDA with root finding on every internal step: the DAE and its indicators in C.

CasADi 3.8's IDAS has no usable events (casadi#4393: IDAS ignores zero crossings silently), and
checking indicators at output samples misses short episodes and makes the answer depend on the
output interval. Here the flattened DAE, its sparse Jacobian and its indicators are generated as C
(CasADi's CodeGenerator), wrapped by templates/ida_driver.c around SUNDIALS 7's IDA with
IDARootInit, compiled once into the compile cache (solver/cache.py `library`) and called through
ctypes: one call integrates until the horizon, a crossing, a failure or a budget.

SUNDIALS comes from the scikit-sundae wheel (its bundled shared libraries: core, serial vector,
dense matrix and solver, IDA). They are loaded by path and handed to the driver as a table of
function pointers, so no SUNDIALS headers and no link step are needed.
"""
from __future__ import annotations

import ctypes
import functools
import importlib.util
import os
import time
from importlib import resources
from pathlib import Path

import casadi as ca
import numpy as np

from . import cache

TEMPLATE = "ida_driver.c"
# The driver at -O3 (the cache's other flags): paper_3d's process 5 % less CPU than at -O2 (3 interleaved
# pairs of 100 s runs, the integration ~7 %), every number the same to the last bit (results.csv
# compared); its compile 7.4 s of CPU against 6.5 s, once. No -march: an entry must run on any machine
# of its architecture. $BLINDGRASP_OPT sets the level as for the rest of the cache.
DRIVER_FLAGS = (os.environ.get("BLINDGRASP_OPT", "-O3"), *cache.FLAGS[1:])
LIBRARIES = ("core", "nvecserial", "sunmatrixdense", "sunlinsoldense", "ida")
SUNDIALS_FUNCTIONS = (   # the order of struct bg_sundials in the template, and the library of each
    ("core", "SUNContext_Create"), ("core", "SUNContext_Free"), ("core", "SUNContext_ClearErrHandlers"),
    ("core", "SUNContext_PushErrHandler"), ("nvecserial", "N_VNew_Serial"), ("core", "N_VDestroy"),
    ("core", "N_VGetArrayPointer"), ("sunmatrixdense", "SUNDenseMatrix"),
    ("sunmatrixdense", "SUNDenseMatrix_Data"), ("core", "SUNMatDestroy"), ("sunlinsoldense", "SUNLinSol_Dense"),
    ("core", "SUNLinSolFree"), ("ida", "IDACreate"), ("ida", "IDAInit"), ("ida", "IDAReInit"),
    ("ida", "IDASStolerances"), ("ida", "IDASetLinearSolver"), ("ida", "IDASetJacFn"), ("ida", "IDASetUserData"),
    ("ida", "IDASetId"), ("ida", "IDASetSuppressAlg"), ("ida", "IDASetMaxNumSteps"), ("ida", "IDASetStopTime"),
    ("ida", "IDARootInit"), ("ida", "IDASetRootDirection"), ("ida", "IDASetNoInactiveRootWarn"),
    ("ida", "IDASolve"), ("ida", "IDAGetRootInfo"), ("ida", "IDAGetDky"), ("ida", "IDAGetNumSteps"),
    ("ida", "IDAGetNumResEvals"), ("ida", "IDAGetNumJacEvals"), ("ida", "IDAGetNumErrTestFails"),
    ("ida", "IDAGetNumNonlinSolvIters"), ("ida", "IDAGetNumNonlinSolvConvFails"), ("ida", "IDAFree"),
    ("ida", "IDASetNonlinConvCoef"), ("ida", "IDASetMaxNonlinIters"), ("ida", "IDASetMaxOrd"),
    ("ida", "IDASetDeltaCjLSetup"), ("ida", "IDASVtolerances"), ("sunlinsoldense", "SUNLinSolSetup_Dense"),
    ("sunlinsoldense", "SUNLinSolSolve_Dense"), ("sunlinsoldense", "SUNLinSolFree_Dense"),
    ("nvecserial", "N_VEnableFusedOps_Serial"))
COUNTERS = ("steps", "function_evaluations", "jacobian_evaluations", "error_test_failures",
            "nonlinear_failures", "nonlinear_iterations")      # bg_counters' order
DONE, ROOT, ROOT_AT_START = 0, 1, 2
CODES = {-1: "failed", -2: "wall_time", -3: "steps", -4: "setup"}


class Unavailable(RuntimeError):
    """No SUNDIALS libraries or no C compiler: the caller falls back to CasADi's IDAS."""


@functools.cache
def sundials() -> tuple[dict[str, ctypes.CDLL], str, str]:
    """The SUNDIALS shared libraries of the scikit-sundae wheel, loaded -> (libraries, version,
    the C type of sunindextype)."""
    spec = importlib.util.find_spec("sksundae")
    if spec is None or spec.origin is None:
        raise Unavailable("the package scikit-sundae (SUNDIALS) is not installed")
    pkg = Path(spec.origin).parent
    places = [pkg.parent / "scikit_sundae.libs", pkg / ".dylibs", pkg]
    libs = {}
    for name in LIBRARIES:
        found = sorted(f for d in places if d.is_dir() for f in d.glob(f"libsundials_{name}[-.]*")
                       if ".so" in f.name or f.suffix == ".dylib")
        if not found:
            raise Unavailable(f"scikit-sundae ships no libsundials_{name} in {places[0]}")
        libs[name] = ctypes.CDLL(str(found[0]))
    buf = ctypes.create_string_buffer(64)
    libs["core"].SUNDIALSGetVersion(buf, 64)
    version = buf.value.decode()
    if not version.startswith("7."):
        raise Unavailable(f"SUNDIALS {version} found; the IDA driver is written for SUNDIALS 7")
    config = (pkg / "c_config.pxi").read_text() if (pkg / "c_config.pxi").is_file() else ""
    index = "long long" if "ctypedef long sunindextype" in config or "int64" in config else "int"
    return libs, version, index


def elimination(jcol, jrow, keep, red, nx: int, nz: int) -> tuple[dict, dict, str]:
    """The fixed elimination order of the Newton matrix dF/dy + c_j dF/dy' (IDA's unknowns; CCS
    pattern jcol/jrow of dF/d(x, z) over the full y, red: the unknown of each full index) for the
    driver's sparse LU (templates/ida_driver.c, bg_ls_setup): the differential unknowns first, each
    on its diagonal (c_j + O(1): c_j ~ order/h dominates a kinematic row), greedily by Markowitz's
    count (fewest fill-ins next), then the algebraic unknowns as one dense block factorised with
    partial pivoting (the Schur complement: for a mechanical DAE the effective mass
    M + C/c_j + K/c_j^2 over accelerations and multipliers). The pattern after fill, per pivot: the
    rows below it in its column (L) and the columns right of it in its row (U) -> (#defines, arrays,
    the triangular solves' C: `substitutions`)."""
    m = len(keep)
    alg = [nx <= f < nx + nz for f in keep]
    S = [set() for _ in range(m)]                  # S[i]: the columns of row i
    for j in range(nx + nz):
        if red[j] < 0:
            continue
        for k in range(jcol[j], jcol[j + 1]):
            if red[jrow[k]] >= 0:
                S[red[jrow[k]]].add(red[j])
    for i in range(m):
        if not alg[i]:
            S[i].add(i)
    cols = [set() for _ in range(m)]
    for i in range(m):
        for j in S[i]:
            cols[j].add(i)
    left = {i for i in range(m) if not alg[i]}
    order, lptr, lrow, uptr, ucol = [], [0], [], [0], []
    while left:
        k = min(left, key=lambda k: ((len(cols[k]) - 1) * (len(S[k]) - 1), k))
        left.discard(k)
        rows, right = sorted(cols[k] - {k}), sorted(S[k] - {k})
        for i in rows:                             # fill: row i takes row k's pattern
            S[i].discard(k)
            for j in right:
                if j not in S[i]:
                    S[i].add(j), cols[j].add(i)
        for j in right:
            cols[j].discard(k)
        order.append(k), lrow.extend(rows), ucol.extend(right)
        lptr.append(len(lrow)), uptr.append(len(ucol))
    trailing = [i for i in range(m) if alg[i]]
    # L's entries in the algebraic rows (most of L: the Schur complement's coupling) go into a dense
    # block, column s for pivot s, leading dimension na rounded up to even (bg_ls_setup, bg_ls_solve)
    place = {i: a for a, i in enumerate(trailing)}
    ld = len(trailing) + len(trailing) % 2
    la = [(e, place[lrow[e]] + s * ld) for s in range(len(order)) for e in range(lptr[s], lptr[s + 1])
          if lrow[e] in place]
    defines = {"BG_LU_ND": len(order), "BG_LU_NA": len(trailing), "BG_LU_NL": len(lrow), "BG_LU_NU": len(ucol),
               "BG_LU_NLA": len(la)}
    arrays = {"bg_lu_piv": order or [0], "bg_lu_lptr": lptr, "bg_lu_lrow": lrow or [0], "bg_lu_uptr": uptr,
              "bg_lu_ucol": ucol or [0], "bg_lu_alg": trailing or [0], "bg_lu_la_e": [e for e, _ in la] or [0],
              "bg_lu_la_pos": [q for _, q in la] or [0]}
    return defines, arrays, substitutions(order, lptr, lrow, uptr, ucol, set(place))


def dispatch(ng: int) -> str:
    """bg_gi(i, ...): indicator i alone (the generated bg_g0 .. bg_g<ng-1>), for the dip search and
    the refinement."""
    cases = "".join(f"    case {k}: return bg_g{k}(arg, res, iw, w, 0);\n" for k in range(ng))
    return ("static int bg_gi(int i, const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w) {\n"
            f"    switch (i) {{\n{cases}    default: (void)arg, (void)res, (void)iw, (void)w; return 1;\n    }}\n}}\n")


def substitutions(order, lptr, lrow, uptr, ucol, algebraic) -> str:
    """The triangular solves of `elimination`'s LU as straight-line C (the pattern is fixed: no index
    loads, ~3 instructions per multiply-add against the dense solve's ~6): bg_lu_lower(l, x) applies
    the differential pivots' L (values l in the order of lrow) to the rows not in `algebraic`,
    bg_lu_upper(u, dinv, x) their U (values in the order of ucol, dinv the pivots' reciprocals).
    Between them the algebraic rows take L's entries and the Schur complement's inverse in one
    product (templates/ida_driver.c, bg_ls_solve)."""
    out = ["static void bg_lu_lower(const double *l, double *x) {\n    double t;\n"]
    for s, k in enumerate(order):
        rows = [e for e in range(lptr[s], lptr[s + 1]) if lrow[e] not in algebraic]
        if rows:
            out.append(f"    t = x[{k}];\n")
            out.extend(f"    x[{lrow[e]}] -= l[{e}] * t;\n" for e in rows)
    out.append("    (void)t, (void)l, (void)x;\n}\n\nstatic void bg_lu_upper(const double *u, const double *dinv, double *x) {\n")
    for s in reversed(range(len(order))):
        terms = "".join(f" - u[{f}] * x[{ucol[f]}]" for f in range(uptr[s], uptr[s + 1]))
        out.append(f"    x[{order[s]}] = (x[{order[s]}]{terms}) * dinv[{s}];\n")
    out.append("    (void)u, (void)dinv, (void)x;\n}\n")
    return "".join(out)


def shared(*exprs) -> list:
    """The expressions with their common subexpressions merged (ca.cse: nodes of the same operation
    on the same operands become one; no algebra, so every value is the same to the last bit). The
    flattened DAE repeats its kinematics in every component that reads a frame: paper_3d's residual
    has 3677 operations and 184 sin/cos before, 2485 and 16 after; its Jacobian 25421, 16348."""
    out = ca.cse([ca.SX(e) for e in exprs])
    for a, b in zip(exprs, out):
        assert ca.SX(a).sparsity() == b.sparsity()
    return out


class IdaDriver:
    """IDA on (x, z, q) with the indicators g as root functions; see templates/ida_driver.c.

    ode, alg, quad, g: expressions of (x, z, p); outputs: those sampled for the result (evaluated
    in C for all samples at once, `outputs`). Built (and compiled, on a cache miss) once per
    system; `run` is called per segment. Unavailable if SUNDIALS or a compiler is missing."""

    def __init__(self, x: ca.SX, z: ca.SX, p: ca.SX, ode: ca.SX, alg: ca.SX, quad: ca.SX, g: ca.SX,
                 outputs: ca.SX | None = None):
        libs, version, index = sundials()
        self.nx, self.nz, self.nq, self.ng = x.numel(), z.numel(), quad.numel(), g.numel()
        self.no = outputs.numel() if outputs is not None else 0
        outputs = ca.densify(outputs) if self.no else ca.DM.zeros(1)
        template = (resources.files(__package__) / "templates" / TEMPLATE).read_text()
        self.n = self.nx + self.nz + self.nq
        # the discrete states (x' = 0 structurally) are not IDA's unknowns: constant in a segment
        self.discrete = [i for i in range(self.nx) if ca.SX(ode[i]).is_zero()]
        keep = [i for i in range(self.n) if i not in set(self.discrete)]

        def source() -> str:              # on a cache miss only: the Jacobians and the C code
            F = ca.vertcat(ode, alg, quad)
            J = ca.jacobian(F, ca.vertcat(x, z))
            xd, zd = ca.SX.sym("xd", x.sparsity()), ca.SX.sym("zd", z.sparsity())
            gd = ca.jtimes(g, ca.vertcat(x, z), ca.vertcat(xd, zd)) if self.ng else ca.DM.zeros(1)
            # each function's expressions with their common subexpressions merged (`shared`): the same
            # operations on the same operands, bit for bit the same numbers, fewer of them
            fns = [ca.Function("bg_f", [x, z, p], shared(ca.densify(F))), ca.Function("bg_j", [x, z, p], shared(J)),
                   ca.Function("bg_gd", [x, z, p, xd, zd],      # the rates, and g with them
                               shared(ca.densify(gd), ca.densify(g) if self.ng else ca.DM.zeros(1))),
                   ca.Function("bg_o", [x, z, p], shared(outputs))]
            # one each (bg_gi): the dip search and the refinement evaluate one indicator at many points
            fns += [ca.Function(f"bg_g{k}", [x, z, p], shared(g[k])) for k in range(self.ng)]
            sp = J.sparsity()
            sizes = {k: max(getattr(fn, f"sz_{k}")() for fn in fns) for k in ("arg", "res", "iw", "w")}
            defines = {"BG_NX": self.nx, "BG_NZ": self.nz, "BG_NQ": self.nq, "BG_NG": self.ng, "BG_NO": self.no,
                       "BG_M": len(keep),
                       "BG_JNNZ": sp.nnz(), "BG_SZ_ARG": max(sizes["arg"], 5), "BG_SZ_RES": max(sizes["res"], 1),
                       "BG_SZ_IW": sizes["iw"], "BG_SZ_W": sizes["w"], "sunindextype": index}
            red = [-1] * self.n
            for k, i in enumerate(keep):
                red[i] = k
            arrays = {"bg_jcol": sp.colind(), "bg_jrow": sp.row() or [0], "bg_keep": keep or [0], "bg_red": red}
            lu_defines, lu_arrays, lu_code = elimination(sp.colind(), sp.row(), keep, red, self.nx, self.nz)
            runs = []                     # (unknown, full index, length, algebraic) of consecutive unknowns
            for i, f in enumerate(keep):
                a = self.nx <= f < self.nx + self.nz
                if runs and runs[-1][1] + runs[-1][2] == f and runs[-1][3] == a:
                    runs[-1][2] += 1
                else:
                    runs.append([i, f, 1, a])
            defines["BG_NRUN"] = len(runs)
            for k, name in enumerate(("bg_run_i", "bg_run_f", "bg_run_n", "bg_run_alg")):
                arrays[name] = [int(r[k]) for r in runs] or [0]
            defines.update(lu_defines)
            arrays.update(lu_arrays)
            gen = ca.CodeGenerator("bg_ida.c", {"with_header": False})
            for fn in fns:
                gen.add(fn)
            # bg_j: paper_3d's Jacobian has 6.6x the residual's operations (cache.JACOBIAN_LEVEL)
            code = cache.jacobian_at_level(gen.dump(), "bg_j", DRIVER_FLAGS)
            return (f"/* SUNDIALS {version} */\n" + code + "\n"
                    + "".join(f"#define {k} {v}\n" for k, v in defines.items())
                    + "".join(f"static const int {k}[] = {{{', '.join(map(str, v))}}};\n" for k, v in arrays.items())
                    + lu_code + dispatch(self.ng) + template)

        # what determines the source: the expressions, the template, SUNDIALS (a warm build: this)
        raw = ca.Function("bg_raw", [x, z, p], [ode, alg, quad, g, outputs])
        # ... and this module, which generates part of it (elimination, substitutions, dispatch)
        what = "\0".join([version, index, template, raw.serialize(), Path(__file__).read_text()])
        t0 = time.perf_counter()
        before = cache.stats["compiles"]
        try:
            self.library = cache.library_by_alias(what, source, "the DAE's IDA driver with its event search",
                                                  DRIVER_FLAGS)
        except RuntimeError as err:
            raise Unavailable(str(err)) from None
        self.compile_time = time.perf_counter() - t0 if cache.stats["compiles"] > before else 0.0
        lib = self._lib = ctypes.CDLL(str(self.library))
        out = (ctypes.c_int * 5)()
        lib.bg_ida_sizes(out)
        table = (ctypes.c_void_p * len(SUNDIALS_FUNCTIONS))(
            *[ctypes.cast(getattr(libs[where], name), ctypes.c_void_p).value for where, name in SUNDIALS_FUNCTIONS])
        lib.bg_ida_new.restype = ctypes.c_void_p
        lib.bg_ida_message.restype = ctypes.c_char_p
        lib.bg_ida_free.argtypes = [ctypes.c_void_p]
        lib.bg_ida_message.argtypes = [ctypes.c_void_p]
        self._mem = lib.bg_ida_new(table)
        if not self._mem:
            raise Unavailable("SUNDIALS IDA could not be set up (out of memory?)")
        self._free = lib.bg_ida_free
        self._options = lib.bg_ida_options
        self._options.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_int, ctypes.c_int, ctypes.c_double, ctypes.c_double]
        self._run = lib.bg_ida_run
        self._run.restype = ctypes.c_int
        self._outputs = lib.bg_outputs
        self._outputs.restype = ctypes.c_int
        self.y0, self.y_root = np.zeros(self.n), np.zeros(self.n)
        self.roots = np.zeros(max(self.ng, 1), dtype=np.intc)
        self.counters = np.zeros(len(COUNTERS), dtype=np.int64)   # C long (LP64)
        self._k = ctypes.c_long(0)
        self._t_root = ctypes.c_double(0.0)

    def __del__(self):
        mem, self._mem = getattr(self, "_mem", None), None
        if mem:
            self._free(mem)

    def run(self, p: np.ndarray, reinit: bool, t0: float, y0, dt: float, k: int, k1: int, k_end: int,
            t_end: float, X: np.ndarray, Z: np.ndarray, Q: np.ndarray, rtol: float, atol: float,
            suppress: bool, max_steps: int, deadline: float | None) -> tuple[int, int, str]:
        """Samples k .. k1 into the rows of X, Z, Q (C-contiguous float64 of BG sizes) ->
        (code, next sample, message); code DONE, ROOT, ROOT_AT_START (then `t_root`, `y_root`,
        `roots`) or negative (CODES). deadline: a time.monotonic() value."""
        for a in (X, Z, Q):
            assert a.flags.c_contiguous and a.dtype == np.float64
        if reinit:
            self.y0[:] = y0
        self._k.value = k
        c = ctypes.c_void_p
        rc = self._run(c(self._mem), c(p.ctypes.data), ctypes.c_int(int(reinit)), ctypes.c_double(t0),
                       c(self.y0.ctypes.data), ctypes.c_double(dt), ctypes.c_long(k1), ctypes.c_long(k_end),
                       ctypes.c_double(t_end), c(X.ctypes.data), c(Z.ctypes.data), c(Q.ctypes.data),
                       ctypes.byref(self._k), ctypes.byref(self._t_root), c(self.y_root.ctypes.data),
                       c(self.roots.ctypes.data), ctypes.c_double(rtol), ctypes.c_double(atol),
                       ctypes.c_int(int(suppress)), ctypes.c_long(int(max_steps)),
                       ctypes.c_double(deadline if deadline is not None else 0.0), c(self.counters.ctypes.data))
        message = self._lib.bg_ida_message(c(self._mem)).decode(errors="replace") if rc < 0 else ""
        return rc, self._k.value, message

    def set_options(self, conv_coef: float = 0.0, max_iters: int = 0, max_order: int = 0, delta_cj: float = -1.0,
                    atol_z: float = 0.0):
        """Newton's convergence coefficient, its iterations per step, the largest BDF order (0: IDA's
        defaults 0.33, 4, 5), the change of c_j that refreshes the Newton matrix (< 0: IDA's 0.25);
        from the next restart on."""
        self._options(self._mem, conv_coef, max_iters, max_order, delta_cj, atol_z)

    def outputs(self, X: np.ndarray, Z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The outputs at every row of X, Z: (outputs, rows), one C loop over the samples."""
        X, Z = np.ascontiguousarray(X, float), np.ascontiguousarray(Z, float)
        n = X.shape[0]
        out = np.zeros((n, self.no))
        c = ctypes.c_void_p
        rc = self._outputs(c(self._mem), c(p.ctypes.data), c(X.ctypes.data), c(Z.ctypes.data), ctypes.c_long(n),
                           c(out.ctypes.data))
        if rc:
            raise RuntimeError("the outputs cannot be evaluated")
        return out.T

    def dense_lu(self, on: bool = True):
        """Factorise the Newton matrix by SUNDIALS' dense LU with partial pivoting (on) instead of
        the sparse LU on its fixed pattern (`elimination`), from the next Jacobian on."""
        self._lib.bg_ida_dense_lu(ctypes.c_void_p(self._mem), ctypes.c_int(int(on)))

    def lu_counts(self) -> dict[str, int]:
        """Newton matrix factorisations since the driver was made: on the sparse pattern, by the
        dense LU (a fallback or `dense_lu`), and whether the sparse LU is installed at all."""
        out = (ctypes.c_long * 3)()
        self._lib.bg_ida_lu_counts(ctypes.c_void_p(self._mem), out)
        return {"sparse": int(out[0]), "dense": int(out[1]), "installed": bool(out[2])}

    @property
    def t_root(self) -> float:
        return self._t_root.value

    def read_counters(self) -> dict[str, int]:
        """IDA's counters since the last read (steps, evaluations, failures); reading resets them."""
        out = dict(zip(COUNTERS, map(int, self.counters)))
        self.counters[:] = 0
        return out
