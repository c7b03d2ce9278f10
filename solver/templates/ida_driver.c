/* SUNDIALS IDA on the flattened DAE, with root finding on every internal step (solver/ida.py).
 *
 * The unknowns are y = [x; z; q]: the differential states, the algebraic variables and the
 * quadratures (integrated alongside as y_q' = quad, excluded from the error test as CasADi's IDAS
 * excludes its quadratures). The residual is
 *     r_x = x' - ode(x, z, p),   r_z = alg(x, z, p),   r_q = q' - quad(x, z, p)
 * with its Jacobian dr/dy + c_j dr/dy' from the generated sparse Jacobian of [ode; alg; quad].
 * The indicators g(x, z, p) (> 0 while every mode holds) are checked on every internal step, as
 * SUNDIALS' root finding does, but at BG_SUBSTEPS points of the step's interpolant rather than at
 * its end only: two crossings inside one step (a slip episode shorter than the step) are seen
 * unless they are closer than a quarter step. An indicator crosses when it is no longer > 0 after
 * having been > 0; the crossing is refined on the interpolant by Illinois' regula falsi with a
 * bisection as the third of three trials that did not halve the bracket, to SUNDIALS' width 100 ulp (|t| + |h|),
 * at most BG_ROOT_ITER trials: it terminates by construction. The earliest crossing ends the
 * segment (code BG_ROOT, every indicator crossing within the width of it reported with it).
 *
 * An indicator that is not positive at the start of a segment (a mode entered at its boundary,
 * or a second indicator crossing at the same instant) is watched step by step until it turns
 * positive: if it falls below its start value first, the mode never held and the segment ends
 * with that root at its start (code BG_ROOT_AT_START), its samples discarded.
 *
 * One call integrates from t0 over the output grid t_k = k dt, k = k0 .. k1 (t_k1 <= t_end, the
 * stop time), one internal step at a time (IDA_ONE_STEP), writing the samples interpolated on
 * each step, and returns at the end, at a root, at a failure, or when a budget is spent (the wall
 * clock deadline, the steps per output interval). It can continue without a restart (reinit = 0),
 * so that chunks of the horizon (progress reports) give the same numbers as one call.
 *
 * SUNDIALS is called through a table of function pointers filled from the shared libraries by
 * Python (no SUNDIALS headers or link step needed); the generated CasADi code is prepended.
 * The discrete states (x' = 0 structurally: the contact modes, constant between events) are not
 * IDA's unknowns: a segment keeps them at their start values, and IDA integrates the BG_M others,
 * y_r = y[bg_keep] (the dense Newton matrix is BG_M x BG_M: for paper_2d 29 instead of 35). Every
 * function of the DAE is evaluated at the full y, bg_expand() filling the kept entries in.
 *
 * Preamble #defines: BG_NX, BG_NZ, BG_NQ, BG_NG, BG_NO (outputs), BG_JNNZ, BG_SZ_ARG, BG_SZ_RES, BG_SZ_IW, BG_SZ_W,
 * BG_M (IDA's unknowns), sunindextype; arrays bg_jcol[BG_NX + BG_NZ + 1], bg_jrow[BG_JNNZ] (CCS of the
 * Jacobian), bg_keep[BG_M] (the full index of each unknown), bg_red[BG_N] (the unknown of each full
 * index, -1 for a discrete state). */

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define BG_EXPORT __attribute__((visibility("default")))
#define BG_N (BG_NX + BG_NZ + BG_NQ)
#define BG_LU_LD (BG_LU_NA + (BG_LU_NA & 1))

typedef void *N_Vector;
typedef void *SUNMatrix;
typedef void *SUNLinearSolver;
typedef void *SUNContext;
typedef int (*bg_res_fn)(double, N_Vector, N_Vector, N_Vector, void *);
typedef int (*bg_jac_fn)(double, double, N_Vector, N_Vector, N_Vector, SUNMatrix, void *, N_Vector, N_Vector,
                         N_Vector);
typedef int (*bg_ls_setup_fn)(SUNLinearSolver, SUNMatrix);
typedef int (*bg_ls_solve_fn)(SUNLinearSolver, SUNMatrix, N_Vector, N_Vector, double);
typedef void (*bg_err_fn)(int, const char *, const char *, const char *, int, void *, SUNContext);

/* The SUNDIALS 7 functions used, in the order solver/ida.py fills them. */
struct bg_sundials {
    int (*SUNContext_Create)(int, SUNContext *);
    int (*SUNContext_Free)(SUNContext *);
    int (*SUNContext_ClearErrHandlers)(SUNContext);
    int (*SUNContext_PushErrHandler)(SUNContext, bg_err_fn, void *);
    N_Vector (*N_VNew_Serial)(sunindextype, SUNContext);
    void (*N_VDestroy)(N_Vector);
    double *(*N_VGetArrayPointer)(N_Vector);
    SUNMatrix (*SUNDenseMatrix)(sunindextype, sunindextype, SUNContext);
    double *(*SUNDenseMatrix_Data)(SUNMatrix);
    void (*SUNMatDestroy)(SUNMatrix);
    SUNLinearSolver (*SUNLinSol_Dense)(N_Vector, SUNMatrix, SUNContext);
    int (*SUNLinSolFree)(SUNLinearSolver);
    void *(*IDACreate)(SUNContext);
    int (*IDAInit)(void *, bg_res_fn, double, N_Vector, N_Vector);
    int (*IDAReInit)(void *, double, N_Vector, N_Vector);
    int (*IDASStolerances)(void *, double, double);
    int (*IDASetLinearSolver)(void *, SUNLinearSolver, SUNMatrix);
    int (*IDASetJacFn)(void *, bg_jac_fn);
    int (*IDASetUserData)(void *, void *);
    int (*IDASetId)(void *, N_Vector);
    int (*IDASetSuppressAlg)(void *, int);
    int (*IDASetMaxNumSteps)(void *, long);
    int (*IDASetStopTime)(void *, double);
    void *IDARootInit;        /* unused: the indicators are checked here (bg_check) */
    int (*IDASetRootDirection)(void *, int *);
    int (*IDASetNoInactiveRootWarn)(void *);
    int (*IDASolve)(void *, double, double *, N_Vector, N_Vector, int);
    int (*IDAGetRootInfo)(void *, int *);
    int (*IDAGetDky)(void *, double, int, N_Vector);
    int (*IDAGetNumSteps)(void *, long *);
    int (*IDAGetNumResEvals)(void *, long *);
    int (*IDAGetNumJacEvals)(void *, long *);
    int (*IDAGetNumErrTestFails)(void *, long *);
    int (*IDAGetNumNonlinSolvIters)(void *, long *);
    int (*IDAGetNumNonlinSolvConvFails)(void *, long *);
    void (*IDAFree)(void **);
    int (*IDASetNonlinConvCoef)(void *, double);
    int (*IDASetMaxNonlinIters)(void *, int);
    int (*IDASetMaxOrd)(void *, int);
    int (*IDASetDeltaCjLSetup)(void *, double);
    int (*IDASVtolerances)(void *, double, N_Vector);
    bg_ls_setup_fn SUNLinSolSetup_Dense;
    bg_ls_solve_fn SUNLinSolSolve_Dense;
    void *SUNLinSolFree_Dense;   /* only compared: the last slot of the solver's operations */
    int (*N_VEnableFusedOps_Serial)(N_Vector, int);
};

enum { BG_DONE = 0, BG_ROOT = 1, BG_ROOT_AT_START = 2 };
enum { BG_FAILED = -1, BG_WALL = -2, BG_STEPS = -3, BG_SETUP = -4 };
enum { IDA_ONE_STEP_ = 2 };
#define BG_NCOUNT 6
#define BG_NG1 (BG_NG > 0 ? BG_NG : 1)
/* An indicator within this band of 0 at a segment's start is at its mode's boundary (pending): the
 * sign of a just-touching dx there is round-off (~1e-17 m), and taking it as a crossing makes modes
 * chatter at nanoseconds. A pending indicator has entered its mode once above the band, and has left
 * it (the mode cannot hold) once it falls the band below its start value. */
#define BG_STUCK_ABS 1e-15
#define BG_STUCK_REL 1e-9
#define BG_BAND(g0) (BG_STUCK_ABS + BG_STUCK_REL * fabs(g0))
#define BG_SUBSTEPS 4         /* points of each step's interpolant at which the indicators are checked */
#define BG_FAR 2.0            /* ... unless all are this many (step x end rate) away from 0 (bg_check) */
#define BG_ROOT_ITER 100      /* trials of the refinement at most */
#define BG_DIP_ITER 40        /* trials of the search for a dip below 0 at most */
#define BG_EARLIER 8          /* points before a crossing found at which an earlier one is looked for */
#define BG_EARLIER_DEPTH 4    /* ... and how often, each time before the earlier one found */
#define BG_OPS_MAX 32         /* slots of a SUNLinearSolver's operations looked at (SUNDIALS 7: 15-16) */
#define BG_PIVOT_REL 1e-12    /* a diagonal pivot this small against its column: the dense LU instead */

typedef struct {
    struct bg_sundials S;
    SUNContext ctx;
    void *mem;
    N_Vector y, yp, id, tmp, tmpd, atolv;
    SUNMatrix A;
    SUNLinearSolver LS;
    const double *p;
    const casadi_real *arg[BG_SZ_ARG];
    casadi_real *res[BG_SZ_RES];
    casadi_int iw[BG_SZ_IW > 0 ? BG_SZ_IW : 1];
    casadi_real w[BG_SZ_W > 0 ? BG_SZ_W : 1];
    double F[BG_N > 0 ? BG_N : 1];
    double full[BG_N], fullg[BG_N], fulld[BG_N];   /* full y for the DAE, the indicators, their rates */
    double jnz[BG_JNNZ > 0 ? BG_JNNZ : 1];
    double g0[BG_NG1], glo[BG_NG1], gdlo[BG_NG1], tlo;   /* at the start; the last point
                                                       checked: g, dg/dt, t */
    int pending[BG_NG1];      /* not positive at the segment's start, not positive since */
    int npending;
    double conv_coef, delta_cj, atol_z;
    int max_iters, max_order;
    long k_seg;               /* the first sample of the segment (since the last restart) */
    int started;
    double tcur;              /* IDA's time after the last step */
    int failed_eval;
    long nonfinite, ngevals;
    char msg[1024];
    /* The sparse LU of the Newton matrix (bg_ls_setup): the dense solver's operations with setup and
     * solve replaced (ops, found from LS by its address), the original table to restore on free. */
    void *ops[BG_OPS_MAX];
    void **ops_orig;
    int dense;                /* the last setup fell back to the dense LU */
    int force_dense;          /* always the dense LU (bg_ida_dense_lu) */
    double lval[BG_LU_NL > 0 ? BG_LU_NL : 1], uval[BG_LU_NU > 0 ? BG_LU_NU : 1], dinv[BG_LU_ND > 0 ? BG_LU_ND : 1];
    double schur[BG_LU_NA * BG_LU_NA > 0 ? BG_LU_NA * BG_LU_NA : 1];
    double save[BG_M * BG_M > 0 ? BG_M * BG_M : 1];
    int spiv[BG_LU_NA > 0 ? BG_LU_NA : 1];
    /* the Schur complement's inverse, column-major with leading dimension BG_LU_LD (BG_LU_NA rounded up
     * to even: whole 16-byte vectors); the rows of its first copy (bg_schur_inverse) */
    double sinv[BG_LU_NA * BG_LU_LD > 0 ? BG_LU_NA * BG_LU_LD : 1], sinvt[BG_LU_NA * BG_LU_LD > 0 ? BG_LU_NA * BG_LU_LD : 1];
    /* L's entries in the algebraic rows, dense (column s: pivot s; bg_ls_solve's vector code) */
    double lad[BG_LU_LD * BG_LU_ND > 0 ? BG_LU_LD * BG_LU_ND : 1];
    long sparse_setups, dense_setups;
} bg_ida;

static int bg_eval(bg_ida *m, int which, const double *y, double *out) {
    m->arg[0] = y;
    m->arg[1] = y + BG_NX;
    m->arg[2] = m->p;
    m->res[0] = out;
    int rc = which == 0 ? bg_f(m->arg, m->res, m->iw, m->w, 0) : bg_j(m->arg, m->res, m->iw, m->w, 0);
    if (rc) m->failed_eval = 1;
    return rc;
}

/* dg/dt along the trajectory at (y, y'), and g there into `g` unless NULL (one evaluation). */
static int bg_eval_rate(bg_ida *m, const double *y, const double *yd, double *out, double *g) {
    m->arg[0] = y, m->arg[1] = y + BG_NX, m->arg[2] = m->p, m->arg[3] = yd, m->arg[4] = yd + BG_NX;
    m->res[0] = out, m->res[1] = g;
    int rc = bg_gd(m->arg, m->res, m->iw, m->w, 0);
    if (rc) m->failed_eval = 1;
    return rc;
}

/* 1 where every v[i] is finite: x * 0 is 0 for a finite x and NaN for an infinite or NaN one. */
static int bg_finite(const double *v, int n) {
    double z = 0.0;
    for (int i = 0; i < n; i++) z += v[i] * 0.0;
    return z == 0.0;
}

/* The full y (discrete states from the segment's start, already in `buf`) with IDA's unknowns yr:
 * the unknowns come in BG_NRUN runs of consecutive full indices (bg_run_*: the first unknown, its
 * full index, the length, algebraic or not), copied whole. */
static const double *bg_expand(const double *yr, double *buf) {
    for (int k = 0; k < BG_NRUN; k++) memcpy(buf + bg_run_f[k], yr + bg_run_i[k], sizeof(double) * bg_run_n[k]);
    return buf;
}

static int bg_algebraic(int f) { return f >= BG_NX && f < BG_NX + BG_NZ; }

static int bg_residual(double t, N_Vector yy, N_Vector yp, N_Vector rr, void *ud) {
    bg_ida *m = (bg_ida *)ud;
    const double *y = m->S.N_VGetArrayPointer(yy), *d = m->S.N_VGetArrayPointer(yp);
    double *r = m->S.N_VGetArrayPointer(rr);
    (void)t;
    if (bg_eval(m, 0, bg_expand(y, m->full), m->F)) return -1;
    if (!bg_finite(m->F, BG_N)) { m->nonfinite++; return 1; }   /* recoverable: IDA tries a smaller step */
    for (int k = 0; k < BG_NRUN; k++) {
        double *rk = r + bg_run_i[k];
        const double *Fk = m->F + bg_run_f[k], *dk = d + bg_run_i[k];
        if (bg_run_alg[k]) memcpy(rk, Fk, sizeof(double) * bg_run_n[k]);
        else for (int i = 0; i < bg_run_n[k]; i++) rk[i] = dk[i] - Fk[i];
    }
    return 0;
}

static int bg_jacobian(double t, double cj, N_Vector yy, N_Vector yp, N_Vector rr, SUNMatrix J, void *ud,
                       N_Vector t1, N_Vector t2, N_Vector t3) {
    bg_ida *m = (bg_ida *)ud;
    double *A = m->S.SUNDenseMatrix_Data(J);               /* column-major, BG_M x BG_M */
    (void)t, (void)yp, (void)rr, (void)t1, (void)t2, (void)t3;
    if (bg_eval(m, 1, bg_expand(m->S.N_VGetArrayPointer(yy), m->full), m->jnz)) return -1;
    if (!bg_finite(m->jnz, BG_JNNZ)) return 1;
    memset(A, 0, sizeof(double) * BG_M * BG_M);
    for (int j = 0; j < BG_NX + BG_NZ; j++) {
        int jr = bg_red[j];
        if (jr < 0) continue;                              /* a discrete state: a parameter here */
        for (int k = bg_jcol[j]; k < bg_jcol[j + 1]; k++) {
            int i = bg_jrow[k], ir = bg_red[i];
            if (ir >= 0) A[ir + jr * BG_M] = bg_algebraic(i) ? m->jnz[k] : -m->jnz[k];
        }
    }
    for (int i = 0; i < BG_M; i++)
        if (!bg_algebraic(bg_keep[i])) A[i + i * BG_M] += cj;
    return 0;
}

/* The Newton matrix A (dense, column-major, as bg_jacobian filled it) factorised on its fixed
 * pattern (solver/ida.py `elimination`): the differential unknowns on their diagonals in the order
 * bg_lu_piv (L below, U right of each, the fill included), then the algebraic block, the Schur
 * complement, by a dense LU with partial pivoting. Where a diagonal pivot is not finite or below
 * BG_PIVOT_REL of its column, SUNDIALS' dense LU factorises the unchanged matrix instead (m->dense). */
static int bg_ops_slot = 1;   /* where a SUNLinearSolver holds its operations: {content, ops, ctx} up to
                                SUNDIALS 7.4, {content, python, ops, ctx} in 7.9 (found by bg_ls_install) */

static bg_ida *bg_owner(SUNLinearSolver LS) {
    return (bg_ida *)((char *)((void **)LS)[bg_ops_slot] - offsetof(bg_ida, ops));
}

#define BG_A(i, j) A[(i) + (long)(j) * BG_M]

/* The Schur complement's inverse from its LU (m->schur, m->spiv) into m->sinv: the LU's row swaps,
 * forward and back substitution applied to the identity's columns all at once (row operations on
 * X = S^-1 stored by rows, m->sinvt, contiguous over the columns: vector code), then transposed.
 * Once per Newton matrix (~1 us for paper_3d's 15 x 15); each solve is then one product with it
 * (bg_ls_solve: no divisions, no dependent chain; 80 ns against the substitutions' 220 ns). */
static void bg_schur_inverse(bg_ida *m) {
    const double *S = m->schur;
    double *X = m->sinvt;
    memset(X, 0, sizeof(double) * BG_LU_NA * BG_LU_LD);
    for (int a = 0; a < BG_LU_NA; a++) X[a * BG_LU_LD + a] = 1.0;
    for (int c = 0; c < BG_LU_NA; c++) {
        int p = m->spiv[c];
        if (p == c) continue;
        for (int j = 0; j < BG_LU_LD; j++) {
            double t = X[p * BG_LU_LD + j];
            X[p * BG_LU_LD + j] = X[c * BG_LU_LD + j], X[c * BG_LU_LD + j] = t;
        }
    }
    for (int c = 0; c < BG_LU_NA; c++)
        for (int a = c + 1; a < BG_LU_NA; a++) {
            double l = S[a + c * BG_LU_NA];
            if (l == 0.0) continue;
            for (int j = 0; j < BG_LU_LD; j++) X[a * BG_LU_LD + j] -= l * X[c * BG_LU_LD + j];
        }
    for (int c = BG_LU_NA - 1; c >= 0; c--) {
        for (int b = c + 1; b < BG_LU_NA; b++) {
            double u = S[c + b * BG_LU_NA];
            if (u == 0.0) continue;
            for (int j = 0; j < BG_LU_LD; j++) X[c * BG_LU_LD + j] -= u * X[b * BG_LU_LD + j];
        }
        double r = 1.0 / S[c + c * BG_LU_NA];
        for (int j = 0; j < BG_LU_LD; j++) X[c * BG_LU_LD + j] *= r;
    }
    memset(m->sinv, 0, sizeof(double) * BG_LU_NA * BG_LU_LD);
    for (int a = 0; a < BG_LU_NA; a++)
        for (int j = 0; j < BG_LU_NA; j++) m->sinv[a + j * BG_LU_LD] = X[a * BG_LU_LD + j];
}

static int bg_ls_setup(SUNLinearSolver LS, SUNMatrix J) {
    bg_ida *m = bg_owner(LS);
    double *A = m->S.SUNDenseMatrix_Data(J), *save = m->save;
    int ok = !m->force_dense;
    memcpy(save, A, sizeof(double) * BG_M * BG_M);   /* the factorisation is in place: A for a fallback */
    for (int s = 0; s < BG_LU_ND && ok; s++) {
        int k = bg_lu_piv[s];
        double d = BG_A(k, k), big = fabs(d);
        for (int e = bg_lu_lptr[s]; e < bg_lu_lptr[s + 1]; e++)
            if (fabs(BG_A(bg_lu_lrow[e], k)) > big) big = fabs(BG_A(bg_lu_lrow[e], k));
        if (!(fabs(d) > BG_PIVOT_REL * big) || !isfinite(big)) { ok = 0; break; }
        m->dinv[s] = 1.0 / d;
        for (int e = bg_lu_lptr[s]; e < bg_lu_lptr[s + 1]; e++) m->lval[e] = BG_A(bg_lu_lrow[e], k) /= d;
        for (int f = bg_lu_uptr[s]; f < bg_lu_uptr[s + 1]; f++) {
            int j = bg_lu_ucol[f];
            double u = m->uval[f] = BG_A(k, j);
            if (u == 0.0) continue;
            for (int e = bg_lu_lptr[s]; e < bg_lu_lptr[s + 1]; e++) BG_A(bg_lu_lrow[e], j) -= m->lval[e] * u;
        }
    }
    /* the Schur complement: compact, column-major, LU with partial pivoting */
    double *S = m->schur;
    for (int b = 0; b < BG_LU_NA && ok; b++)
        for (int a = 0; a < BG_LU_NA; a++) S[a + b * BG_LU_NA] = BG_A(bg_lu_alg[a], bg_lu_alg[b]);
    for (int c = 0; c < BG_LU_NA && ok; c++) {
        int p = c;
        for (int a = c + 1; a < BG_LU_NA; a++)
            if (fabs(S[a + c * BG_LU_NA]) > fabs(S[p + c * BG_LU_NA])) p = a;
        m->spiv[c] = p;
        if (!(S[p + c * BG_LU_NA] != 0.0) || !isfinite(S[p + c * BG_LU_NA])) { ok = 0; break; }
        if (p != c)
            for (int b = 0; b < BG_LU_NA; b++) {
                double t = S[c + b * BG_LU_NA];
                S[c + b * BG_LU_NA] = S[p + b * BG_LU_NA], S[p + b * BG_LU_NA] = t;
            }
        double inv = 1.0 / S[c + c * BG_LU_NA];
        for (int a = c + 1; a < BG_LU_NA; a++) S[a + c * BG_LU_NA] *= inv;
        for (int b = c + 1; b < BG_LU_NA; b++) {
            double u = S[c + b * BG_LU_NA];
            if (u == 0.0) continue;
            for (int a = c + 1; a < BG_LU_NA; a++) S[a + b * BG_LU_NA] -= S[a + c * BG_LU_NA] * u;
        }
    }
    m->dense = !ok;
    if (ok) {
        bg_schur_inverse(m);
        memset(m->lad, 0, sizeof(double) * BG_LU_LD * BG_LU_ND);    /* L's algebraic rows, dense */
        for (int e = 0; e < BG_LU_NLA; e++) m->lad[bg_lu_la_pos[e]] = m->lval[bg_lu_la_e[e]];
        m->sparse_setups++;
    } else {                                        /* SUNDIALS' dense LU with partial pivoting */
        memcpy(A, save, sizeof(double) * BG_M * BG_M);
        m->dense_setups++;
    }
    return ok ? 0 : m->S.SUNLinSolSetup_Dense(LS, J);
}

static int bg_ls_solve(SUNLinearSolver LS, SUNMatrix J, N_Vector xv, N_Vector bv, double tol) {
    bg_ida *m = bg_owner(LS);
    if (m->dense) return m->S.SUNLinSolSolve_Dense(LS, J, xv, bv, tol);
    double *x = m->S.N_VGetArrayPointer(xv);
    const double *b = m->S.N_VGetArrayPointer(bv);
    if (x != b) memcpy(x, b, sizeof(double) * BG_M);
    bg_lu_lower(m->lval, x);                       /* L of the differential pivots, differential rows */
    double w[BG_LU_LD > 0 ? BG_LU_LD : 1] = {0}, acc[BG_LU_LD > 0 ? BG_LU_LD : 1] = {0};
    for (int a = 0; a < BG_LU_NA; a++) w[a] = x[bg_lu_alg[a]];
    for (int s = 0; s < BG_LU_ND; s++) {           /* L of the differential pivots, algebraic rows */
        const double xs = x[bg_lu_piv[s]], *col = m->lad + s * BG_LU_LD;
        for (int a = 0; a < BG_LU_LD; a++) w[a] -= col[a] * xs;
    }
    for (int b = 0; b < BG_LU_NA; b++) {           /* the Schur complement's inverse */
        const double wb = w[b], *col = m->sinv + b * BG_LU_LD;
        for (int a = 0; a < BG_LU_LD; a++) acc[a] += col[a] * wb;
    }
    for (int a = 0; a < BG_LU_NA; a++) x[bg_lu_alg[a]] = acc[a];
    bg_lu_upper(m->uval, m->dinv, x);              /* U of the differential pivots */
    return 0;
}

/* Replace the dense solver's setup and solve by the two above: its table of operations is copied
 * into m (the slots found by the dense functions' addresses, up to its last, free) -> 1, or 0 (the
 * table is not as expected: the dense solver stays). */
static int bg_ls_install(bg_ida *m) {
    void **ls = (void **)m->LS, **ops = NULL;
    int set = -1, solve = -1, last = -1, slot;
    for (slot = 1; slot <= 2 && last < 0; slot++) {     /* the pointer after content that is not the context */
        ops = (void **)ls[slot];
        if (!ops || (void *)ops == m->ctx) continue;
        set = solve = -1;
        for (int i = 0; i < BG_OPS_MAX && last < 0; i++) {
            if (ops[i] == (void *)m->S.SUNLinSolSetup_Dense) set = i;
            if (ops[i] == (void *)m->S.SUNLinSolSolve_Dense) solve = i;
            if (ops[i] == m->S.SUNLinSolFree_Dense) last = i;
        }
        if (last >= 0) break;
    }
    if (set < 0 || solve < 0 || last < 0) return 0;
    bg_ops_slot = slot;
    memcpy(m->ops, ops, sizeof(void *) * (last + 1));
    m->ops[set] = (void *)bg_ls_setup;
    m->ops[solve] = (void *)bg_ls_solve;
    m->ops_orig = ops;
    ls[slot] = m->ops;
    return 1;
}

static void bg_error(int line, const char *func, const char *file, const char *msg, int code, void *ud,
                     SUNContext ctx) {
    bg_ida *m = (bg_ida *)ud;
    (void)line, (void)file, (void)ctx;
    if (code < 0)            /* errors only: a warning does not end the run */
        snprintf(m->msg, sizeof m->msg, "%s: %s", func ? func : "IDA", msg ? msg : "error");
}

static double bg_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

BG_EXPORT int bg_ida_sizes(int *out) {
    out[0] = BG_NX, out[1] = BG_NZ, out[2] = BG_NQ, out[3] = BG_NG, out[4] = BG_NCOUNT;
    return (int)sizeof(sunindextype);
}

BG_EXPORT void bg_ida_free(bg_ida *m) {
    if (!m) return;
    if (m->mem) m->S.IDAFree(&m->mem);
    if (m->LS && m->ops_orig) ((void **)m->LS)[bg_ops_slot] = m->ops_orig;
    if (m->LS) m->S.SUNLinSolFree(m->LS);
    if (m->A) m->S.SUNMatDestroy(m->A);
    N_Vector *v[] = {&m->y, &m->yp, &m->id, &m->tmp, &m->tmpd, &m->atolv};
    for (int i = 0; i < 6; i++)
        if (*v[i]) m->S.N_VDestroy(*v[i]);
    if (m->ctx) m->S.SUNContext_Free(&m->ctx);
    free(m);
}

/* A new solver (NULL on failure); `S` is the function table. */
BG_EXPORT bg_ida *bg_ida_new(const struct bg_sundials *S) {
    bg_ida *m = (bg_ida *)calloc(1, sizeof(bg_ida));
    if (!m) return NULL;
    m->S = *S;
    if (m->S.SUNContext_Create(0, &m->ctx)) goto fail;
    m->S.SUNContext_ClearErrHandlers(m->ctx);              /* no printing: messages go to m->msg */
    m->S.SUNContext_PushErrHandler(m->ctx, bg_error, m);
    m->y = m->S.N_VNew_Serial(BG_M, m->ctx);
    m->yp = m->S.N_VNew_Serial(BG_M, m->ctx);
    m->id = m->S.N_VNew_Serial(BG_M, m->ctx);
    m->tmp = m->S.N_VNew_Serial(BG_M, m->ctx);
    m->tmpd = m->S.N_VNew_Serial(BG_M, m->ctx);
    m->atolv = m->S.N_VNew_Serial(BG_M, m->ctx);
    m->A = m->S.SUNDenseMatrix(BG_M, BG_M, m->ctx);
    if (!m->y || !m->yp || !m->id || !m->tmp || !m->tmpd || !m->atolv || !m->A) goto fail;
    {   /* one pass for IDA's linear combinations (its predictor, interpolation; IDA's vectors are clones of y) */
        N_Vector all[] = {m->y, m->yp, m->id, m->tmp, m->tmpd, m->atolv};
        for (int i = 0; i < 6; i++) m->S.N_VEnableFusedOps_Serial(all[i], 1);
    }
    m->LS = m->S.SUNLinSol_Dense(m->y, m->A, m->ctx);
    m->mem = m->S.IDACreate(m->ctx);
    if (!m->LS || !m->mem) goto fail;
    bg_ls_install(m);
    return m;
fail:
    bg_ida_free(m);
    return NULL;
}

/* Newton's convergence coefficient (<= 0: IDA's 0.33), its iterations (<= 0: 4), the BDF order (<= 0: 5);
 * applied at the next (re)start. */
BG_EXPORT void bg_ida_options(bg_ida *m, double conv_coef, int max_iters, int max_order, double delta_cj,
                              double atol_z) {
    m->conv_coef = conv_coef, m->max_iters = max_iters, m->max_order = max_order, m->delta_cj = delta_cj;
    m->atol_z = atol_z;
}

BG_EXPORT long bg_ida_nonfinite(bg_ida *m) { return m->nonfinite; }
BG_EXPORT long bg_ida_ngevals(bg_ida *m) { return m->ngevals; }
/* Newton matrix factorisations since the solver was made: on the sparse pattern (out[0]), dense (out[1]);
 * the sparse LU is installed (out[2] = 1). */
BG_EXPORT void bg_ida_lu_counts(bg_ida *m, long *out) {
    out[0] = m->sparse_setups, out[1] = m->dense_setups, out[2] = m->ops_orig != NULL;
}
/* Factorise the Newton matrix by SUNDIALS' dense LU from now on (on != 0), or on its pattern. */
BG_EXPORT void bg_ida_dense_lu(bg_ida *m, int on) { m->force_dense = on; }

/* The outputs at n samples: OUT[k, :] = bg_o(X[k, :], Z[k, :], p). */
BG_EXPORT int bg_outputs(bg_ida *m, const double *p, const double *X, const double *Z, long n, double *OUT) {
    for (long k = 0; k < n && BG_NO > 0; k++) {
        m->arg[0] = X + k * BG_NX, m->arg[1] = Z + k * BG_NZ, m->arg[2] = p;
        m->res[0] = OUT + k * BG_NO;
        if (bg_o(m->arg, m->res, m->iw, m->w, 0)) return -1;
    }
    return 0;
}

BG_EXPORT const char *bg_ida_message(bg_ida *m) { return m->msg; }

static void bg_counters(bg_ida *m, long *c) {
    long v;
    int (*get[BG_NCOUNT])(void *, long *) = {m->S.IDAGetNumSteps, m->S.IDAGetNumResEvals, m->S.IDAGetNumJacEvals,
                                             m->S.IDAGetNumErrTestFails, m->S.IDAGetNumNonlinSolvConvFails,
                                             m->S.IDAGetNumNonlinSolvIters};
    for (int i = 0; i < BG_NCOUNT; i++) {
        v = 0;
        get[i](m->mem, &v);
        c[i] += v;
    }
}

/* (Re)start at t0 from y0 = [x; z; q] (z consistent): y' = [ode; 0; quad]; the discrete states are
 * kept at their values in y0 until the next restart. */
static int bg_start(bg_ida *m, double t0, const double *y0, double rtol, double atol, int suppress, long max_steps) {
    double *y = m->S.N_VGetArrayPointer(m->y), *yp = m->S.N_VGetArrayPointer(m->yp);
    double *id = m->S.N_VGetArrayPointer(m->id);
    memcpy(m->full, y0, sizeof(double) * BG_N);
    memcpy(m->fullg, y0, sizeof(double) * BG_N);
    memset(m->fulld, 0, sizeof(double) * BG_N);            /* a discrete state's rate: 0 */
    if (bg_eval(m, 0, m->full, m->F) || !bg_finite(m->F, BG_N)) {
        snprintf(m->msg, sizeof m->msg, "the DAE cannot be evaluated at the start (t = %.9g s)", t0);
        return BG_SETUP;
    }
    for (int i = 0; i < BG_M; i++) {
        int f = bg_keep[i], diff = f < BG_NX;
        y[i] = y0[f];
        yp[i] = diff || f >= BG_NX + BG_NZ ? m->F[f] : 0.0;
        id[i] = diff ? 1.0 : 0.0;    /* 0: algebraic, and the quadratures: out of the error test */
    }
    int rc;
    if (!m->started) {
        rc = m->S.IDAInit(m->mem, bg_residual, t0, m->y, m->yp);
        rc = rc ? rc : m->S.IDASetUserData(m->mem, m);
        rc = rc ? rc : m->S.IDASetLinearSolver(m->mem, m->LS, m->A);
        rc = rc ? rc : m->S.IDASetJacFn(m->mem, bg_jacobian);
        m->started = rc == 0;
    } else {
        rc = m->S.IDAReInit(m->mem, t0, m->y, m->yp);
    }
    double *av = m->S.N_VGetArrayPointer(m->atolv);
    for (int i = 0; i < BG_M; i++) av[i] = bg_algebraic(bg_keep[i]) && m->atol_z > 0 ? m->atol_z : atol;
    rc = rc ? rc : m->S.IDASVtolerances(m->mem, rtol, m->atolv);
    rc = rc ? rc : m->S.IDASetId(m->mem, m->id);
    rc = rc ? rc : m->S.IDASetSuppressAlg(m->mem, suppress);
    rc = rc ? rc : m->S.IDASetMaxNumSteps(m->mem, max_steps + 1);
    if (m->conv_coef > 0) rc = rc ? rc : m->S.IDASetNonlinConvCoef(m->mem, m->conv_coef);
    if (m->max_iters > 0) rc = rc ? rc : m->S.IDASetMaxNonlinIters(m->mem, m->max_iters);
    if (m->max_order > 0) rc = rc ? rc : m->S.IDASetMaxOrd(m->mem, m->max_order);
    if (m->delta_cj >= 0) rc = rc ? rc : m->S.IDASetDeltaCjLSetup(m->mem, m->delta_cj);
    if (rc) {
        if (!m->msg[0]) snprintf(m->msg, sizeof m->msg, "IDA set-up failed (code %d)", rc);
        return BG_SETUP;
    }
    if (BG_NG > 0) {
        bg_eval_rate(m, m->full, bg_expand(yp, m->fulld), m->gdlo, m->g0);
        memcpy(m->glo, m->g0, sizeof(double) * BG_NG);
    }
    m->tlo = t0;
    return 0;
}

/* Indicator i at t on the last step's interpolant (y there in m->tmp), into *gi (the dip search and
 * the refinement: one indicator at many points); 0 or -1. */
static int bg_gi_at(bg_ida *m, double t, int i, double *gi) {
    if (m->S.IDAGetDky(m->mem, t, 0, m->tmp)) return -1;
    m->arg[0] = bg_expand(m->S.N_VGetArrayPointer(m->tmp), m->fullg);
    m->arg[1] = m->fullg + BG_NX, m->arg[2] = m->p, m->res[0] = gi;
    int rc = bg_gi(i, m->arg, m->res, m->iw, m->w);
    if (rc) m->failed_eval = 1;
    return rc;
}

/* The indicators and their rates dg/dt at (y, y') / at t on the interpolant. */
static int bg_g_rate_of(bg_ida *m, const double *y, const double *yd, double *g, double *gd) {
    bg_expand(y, m->fullg);
    return bg_eval_rate(m, m->fullg, bg_expand(yd, m->fulld), gd, g);
}

static int bg_g_rate_at(bg_ida *m, double t, double *g, double *gd) {
    if (m->S.IDAGetDky(m->mem, t, 0, m->tmp) || m->S.IDAGetDky(m->mem, t, 1, m->tmpd)) return -1;
    return bg_g_rate_of(m, m->S.N_VGetArrayPointer(m->tmp), m->S.N_VGetArrayPointer(m->tmpd), g, gd);
}

/* An indicator positive at both ends of [a, b] may dip below 0 between (two crossings inside one
 * check interval). Where the cubic through g and dg/dt at the ends has a minimum inside that falls
 * below both end values, the minimum is searched on the interpolant (golden
 * section, at most BG_DIP_ITER trials) -> a time in (a, b) where g_i is not > 0, g_i there into
 * *g_at, or b if none (*g_at unchanged). */
static double bg_dip(bg_ida *m, int i, double a, double ga, double da, double b, double gb, double db,
                     double *g_at) {
    const double b0 = b;
    double L = b - a, gi;
    if (!(da < 0 && db > 0) || !(L > 0)) return b;
    /* Hermite cubic on s in [0, 1]: p'(s) = A s^2 + B s + C */
    double A = 6 * ga + 3 * L * da - 6 * gb + 3 * L * db, B = -6 * ga - 4 * L * da + 6 * gb - 2 * L * db, C = L * da;
    double s = 0.5;
    if (fabs(A) > 1e-300) {
        double disc = B * B - 4 * A * C;
        if (disc < 0) return b;
        double r1 = (-B + sqrt(disc)) / (2 * A), r2 = (-B - sqrt(disc)) / (2 * A);
        s = (r1 > 0 && r1 < 1 && 2 * A * r1 + B > 0) ? r1 : r2;
    } else if (fabs(B) > 1e-300) {
        s = -C / B;
    }
    if (!(s > 0 && s < 1)) return b;
    double s2 = s * s, s3 = s2 * s;
    double pm = (2 * s3 - 3 * s2 + 1) * ga + (s3 - 2 * s2 + s) * L * da + (-2 * s3 + 3 * s2) * gb + (s3 - s2) * L * db;
    double lo = ga < gb ? ga : gb;
    if (!(pm < lo)) return b;
    const double phi = 0.6180339887498949;
    double x1 = b - phi * L, x2 = a + phi * L, f1, f2;
    if (bg_gi_at(m, a + s * L, i, &gi)) return b0;
    if (!(gi > 0)) return *g_at = gi, a + s * L;
    if (bg_gi_at(m, x1, i, &f1)) return b0;
    if (!(f1 > 0)) return *g_at = f1, x1;
    if (bg_gi_at(m, x2, i, &f2)) return b0;
    if (!(f2 > 0)) return *g_at = f2, x2;
    for (int it = 0; it < BG_DIP_ITER; it++) {
        if (f1 < f2) {
            b = x2, x2 = x1, f2 = f1, x1 = b - phi * (b - a);
            if (bg_gi_at(m, x1, i, &f1)) return b0;
            if (!(f1 > 0)) return *g_at = f1, x1;
        } else {
            a = x1, x1 = x2, f1 = f2, x2 = a + phi * (b - a);
            if (bg_gi_at(m, x2, i, &f2)) return b0;
            if (!(f2 > 0)) return *g_at = f2, x2;
        }
    }
    return b0;
}

/* Refine indicator i's crossing in (a, b], g_i(a) > 0 >= g_i(b), on the interpolant -> the point
 * just past it (g_i not > 0 there). */
static double bg_refine(bg_ida *m, int i, double a, double ga, double b, double gb, double width) {
    double gt, checked = b - a;
    int side = 0;
    for (int it = 0; it < BG_ROOT_ITER && b - a > width; it++) {
        double span = b - a, w = ga / (ga - gb);
        int bisect = 0;
        if (it % 3 == 0) checked = span;
        if (it % 3 == 2) bisect = span > checked / 2;   /* the bracket halves every three trials */
        if (bisect || !isfinite(w)) w = 0.5;
        w = w < 0.01 ? 0.01 : w > 0.99 ? 0.99 : w;
        double t = a + span * w;
        if (!(a < t && t < b)) t = a + span / 2;
        if (!(a < t && t < b)) break;
        if (bg_gi_at(m, t, i, &gt)) break;
        if (gt > 0) {
            a = t, ga = gt;
            if (side == 1) gb /= 2;             /* Illinois: the stagnant end's value is halved */
            side = 1;
        } else {
            b = t, gb = isfinite(gt) ? gt : -ga;
            if (side == -1) ga /= 2;
            side = -1;
        }
    }
    return b;
}

/* A bracket (a, b] with g_i(a) > 0 >= g_i(b) holds an odd number of crossings, and the refinement
 * finds one of them, t: the earliest is wanted. Before t, BG_EARLIER - 1 points (and the dip check
 * between them) look for an earlier sign change; where one is, it is refined and the search repeats
 * before it (BG_EARLIER_DEPTH times at most) -> the earliest crossing seen. Called at crossings only. */
static double bg_earliest(bg_ida *m, int i, double a, double ga, double gda, double t, double width) {
    double g[BG_NG1], gd[BG_NG1];
    for (int depth = 0; depth < BG_EARLIER_DEPTH; depth++) {
        double lo = a, g_lo = ga, gd_lo = gda, found = t;
        for (int j = 1; j < BG_EARLIER && found == t; j++) {
            double tj = a + (t - a) * j / BG_EARLIER, end, g_end;
            if (!(tj - lo > width) || bg_g_rate_at(m, tj, g, gd)) continue;
            end = tj, g_end = g[i];
            if (g[i] > 0) end = bg_dip(m, i, lo, g_lo, gd_lo, tj, g[i], gd[i], &g_end);
            if (!(g_end > 0)) found = bg_refine(m, i, lo, g_lo, end, g_end, width);
            else lo = tj, g_lo = g[i], gd_lo = gd[i];
        }
        if (found == t) return t;
        t = found;
    }
    return t;
}

/* Check the step (m->tlo, t] -> 0 (no crossing), BG_ROOT (t_root, roots set) or BG_ROOT_AT_START. */
static int bg_check(bg_ida *m, double t, double h, double *t_root, int *roots) {
    double g[BG_NG1], gd[BG_NG1], tcross[BG_NG1], width = 100 * 2.220446049250313e-16 * (fabs(t) + fabs(h));
    double t_start = m->tlo;
    /* The step's end first. Where every indicator stays farther from 0 at both ends than BG_FAR times
     * the step times its larger end rate, nothing short of a sharp turn inside brings it to 0, and the
     * dip check on the whole step looks for that: the in-step points are skipped (most steps; the
     * checks cost as much as the rest of the integration of paper_2d, measured). */
    int substeps = BG_SUBSTEPS;
    double g_end[BG_NG1], gd_end[BG_NG1];
    /* at the step's end, y and y' as IDASolve returned them (the interpolant there: no IDAGetDky) */
    if (bg_g_rate_of(m, m->S.N_VGetArrayPointer(m->y), m->S.N_VGetArrayPointer(m->yp), g_end, gd_end)) return -1;
    if (m->npending == 0) {
        int near = 0;
        for (int i = 0; i < BG_NG && !near; i++) {
            double rate = fabs(m->gdlo[i]) > fabs(gd_end[i]) ? fabs(m->gdlo[i]) : fabs(gd_end[i]);
            double low = m->glo[i] < g_end[i] ? m->glo[i] : g_end[i];
            near = !(low > BG_FAR * (t - t_start) * rate);
        }
        if (!near) substeps = 1;
    }
    for (int j = 1; j <= substeps; j++) {
        double tj = j == substeps ? t : t_start + (t - t_start) * j / substeps;
        if (j == substeps) {
            memcpy(g, g_end, sizeof(double) * BG_NG1);
            memcpy(gd, gd_end, sizeof(double) * BG_NG1);
        } else if (bg_g_rate_at(m, tj, g, gd)) {
            return -1;
        }
        double first = tj;
        int found = 0;
        for (int i = 0; i < BG_NG; i++) {
            if (m->pending[i]) {          /* a mode entered at its boundary must move into it */
                if (g[i] > BG_BAND(m->g0[i])) m->pending[i] = 0, m->npending--;
                else if (g[i] < m->g0[i] - BG_BAND(m->g0[i])) {
                    memset(roots, 0, sizeof(int) * BG_NG);
                    roots[i] = -1;
                    return BG_ROOT_AT_START;
                }
            } else {
                double end = tj, g_end = g[i];
                if (g[i] > 0)                 /* no sign change at the ends: a dip between? */
                    end = bg_dip(m, i, m->tlo, m->glo[i], m->gdlo[i], tj, g[i], gd[i], &g_end);
                if (!(g_end > 0)) {
                    roots[i] = 1;
                    tcross[i] = bg_earliest(m, i, m->tlo, m->glo[i], m->gdlo[i],
                                            bg_refine(m, i, m->tlo, m->glo[i], end, g_end, width), width);
                    if (tcross[i] < first) first = tcross[i];
                    found = 1;
                }
            }
        }
        if (found) {
            for (int i = 0; i < BG_NG; i++)          /* the earliest, and any within the width of it */
                roots[i] = roots[i] && tcross[i] <= first + width ? -1 : 0;
            *t_root = first;
            return BG_ROOT;
        }
        memcpy(m->glo, g, sizeof(double) * BG_NG);
        memcpy(m->gdlo, gd, sizeof(double) * BG_NG);
        m->tlo = tj;
    }
    return 0;
}

/* Write the samples k .. k1 with t_k <= t (interpolated on the last step); 0 or -1. */
static int bg_write(bg_ida *m, long *k, long k1, long k_end, double dt, double t_end, double t, double *X,
                    double *Z, double *Q, long *steps) {
    for (; *k <= k1; (*k)++) {
        double tk = *k == k_end ? t_end : *k * dt;
        if (tk > t) break;
        if (m->S.IDAGetDky(m->mem, tk, 0, m->tmp)) {
            snprintf(m->msg, sizeof m->msg, "IDA could not interpolate at t = %.9g s", tk);
            return -1;
        }
        const double *v = bg_expand(m->S.N_VGetArrayPointer(m->tmp), m->fullg);
        memcpy(X + *k * BG_NX, v, sizeof(double) * BG_NX);
        memcpy(Z + *k * BG_NZ, v + BG_NX, sizeof(double) * BG_NZ);
        memcpy(Q + *k * BG_NQ, v + BG_NX + BG_NZ, sizeof(double) * BG_NQ);
        *steps = 0;
    }
    return 0;
}

/* Integrate, writing samples k = *k_next .. k1 at t_k = k dt (t_end for k = k_end). Returns
 * BG_DONE (k1 written), BG_ROOT (t_root, y_root and roots[] set: roots[i] != 0 for each indicator
 * that crossed), BG_ROOT_AT_START (an indicator not positive at the segment's start fell below its
 * start value: t_root = t0, y_root = y0, *k_next back to the segment's first sample), or a negative code with bg_ida_message. *k_next is the next
 * sample to write. reinit = 0 continues from where the last call stopped (t0, y0 unused).
 * `deadline` is a CLOCK_MONOTONIC time (<= 0: none), max_steps the steps allowed per output
 * interval. counters[BG_NCOUNT] are incremented. */
BG_EXPORT int bg_ida_run(bg_ida *m, const double *p, int reinit, double t0, const double *y0, double dt, long k1,
                         long k_end, double t_end, double *X, double *Z, double *Q, long *k_next,
                         double *t_root, double *y_root, int *roots, double rtol, double atol, int suppress,
                         long max_steps, double deadline, long *counters) {
    long k = *k_next, steps = 0, total = 0;
    int rc = BG_DONE;
    double t;
    m->p = p;
    m->msg[0] = 0;
    m->failed_eval = 0;
    if (BG_NG > 0) memset(roots, 0, sizeof(int) * BG_NG);
    if (reinit || !m->started) {
        rc = bg_start(m, t0, y0, rtol, atol, suppress, max_steps);
        if (rc) return rc;
        t = m->tcur = t0;
        m->k_seg = k;
        m->npending = 0;
        for (int i = 0; i < BG_NG; i++) m->npending += m->pending[i] = !(m->g0[i] > BG_BAND(m->g0[i]));
    } else {
        long before[BG_NCOUNT] = {0};
        bg_counters(m, before);           /* counters are cumulative since the last (re)start */
        for (int i = 0; i < BG_NCOUNT; i++) counters[i] -= before[i];
        t = m->tcur;
        if (bg_write(m, &k, k1, k_end, dt, t_end, t, X, Z, Q, &steps)) rc = BG_FAILED;
    }
    m->S.IDASetStopTime(m->mem, t_end);
    while (!rc && k <= k1) {
        int flag = m->S.IDASolve(m->mem, t_end, &t, m->y, m->yp, IDA_ONE_STEP_);
        steps++, total++;
        if (flag < 0) {
            if (!m->msg[0] || m->failed_eval)
                snprintf(m->msg, sizeof m->msg, m->failed_eval ? "an evaluation of the DAE failed (code %d)"
                                                              : "IDA failed (code %d)", flag);
            rc = BG_FAILED;
            break;
        }
        m->tcur = t;
        double h = t - m->tlo, t_write = t;
        int found = BG_NG > 0 ? bg_check(m, t, h, t_root, roots) : 0;
        if (found < 0) {
            snprintf(m->msg, sizeof m->msg, "the indicators cannot be evaluated at t = %.9g s", t);
            rc = BG_FAILED;
            break;
        }
        if (found == BG_ROOT_AT_START) {
            *t_root = t0;
            memcpy(y_root, y0, sizeof(double) * BG_N);
            k = m->k_seg;                /* the samples since t0 belong to a mode that never held */
            rc = BG_ROOT_AT_START;
            break;
        }
        if (found == BG_ROOT) t_write = *t_root;
        /* before a root every sample up to it (past k1 too: the segment restarts at the root) */
        if (bg_write(m, &k, found == BG_ROOT ? k_end : k1, k_end, dt, t_end, t_write, X, Z, Q, &steps)) {
            rc = BG_FAILED;
            break;
        }
        if (found == BG_ROOT) {
            if (m->S.IDAGetDky(m->mem, *t_root, 0, m->tmp)) {
                snprintf(m->msg, sizeof m->msg, "IDA could not interpolate at t = %.9g s", *t_root);
                rc = BG_FAILED;
                break;
            }
            memcpy(y_root, bg_expand(m->S.N_VGetArrayPointer(m->tmp), m->fullg), sizeof(double) * BG_N);
            rc = BG_ROOT;
            break;
        }
        if (k > k1) break;
        if (steps > max_steps) {
            snprintf(m->msg, sizeof m->msg, "more than max_num_steps = %ld steps in one output interval at "
                     "t = %.9g s (IDA_TOO_MUCH_WORK)", max_steps, t);
            rc = BG_STEPS;
            break;
        }
        if (deadline > 0 && (total & 63) == 0 && bg_now() > deadline) {
            snprintf(m->msg, sizeof m->msg, "the wall-clock budget ran out at t = %.9g s", t);
            rc = BG_WALL;
            break;
        }
    }
    *k_next = k;
    bg_counters(m, counters);
    return rc;
}
