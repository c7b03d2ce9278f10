/* One communication step of the plant: extrapolated linearly implicit Euler (LIMEX), in C.
 *
 * At fixed order the same method, in the same order of operations, as the CasADi graph of
 * cosim/limex.py (LimexStep._basic); see that module for the method. Per basic step of normalised length ds:
 * J = [dF/dx, dF/dtau] once at its start, then for column j (n_j = j + 1 substeps of hj = ds/n_j)
 *     (I - hj dF/dx) dx = hj (F(x_i, tau_i) + hj dF/dtau),   x_i+1 = x_i + dx,  tau_i+1 = tau_i + hj
 * (the tau row of the autonomous form w = [x; tau], w' = [F; 1], solved by hand), one LU with
 * partial pivoting per column (of the reduced system, see bg_reduced), and the Aitken-Neville table T_j,k+1 = T_j,k + (T_j,k - T_j-1,k) /
 * (n_j / n_j-k - 1), fixed order: T_KK, K = `order` (the CasADi graph's). With order control
 * (ctl, see bg_basic and bg_limex_step) the table stops at the first column whose subdiagonal
 * estimate meets the tolerance, and a basic step whose last column misses it is halved; the
 * CasADi graph has no order control. The generated functions (CasADi's C, prepended to this file) are
 *     BG_RHS(x, P, tau, h) -> h x'       BG_JAC(x, P, tau, h) -> [the dynamic rows of [d(h x')/dx, d(h x')/dtau]; h x']
 *     BG_OUT(x, P) -> (z, monitors) at tau = 1.
 * Preamble #defines: BG_NX, BG_ND, BG_NK, BG_NZERO, BG_NZ, BG_NM, BG_ORDER_MAX, BG_SZ_ARG, BG_SZ_RES,
 * BG_SZ_IW, BG_SZ_W, and the index arrays of bg_reduced.
 * No allocation, no state between calls: every buffer is the caller's (bg_work_doubles). */

#define BG_EXPORT __attribute__((visibility("default")))

/* doubles of the work array bg_limex_step needs */
BG_EXPORT int bg_work_doubles(void) {
    return BG_SZ_W + BG_ND * (BG_NX + 1) + BG_NX + BG_ND * BG_ND + 5 * BG_NX + 2 * BG_ORDER_MAX * BG_NX;
}

BG_EXPORT int bg_nx(void) { return BG_NX; }

/* casadi_ints of the integer work array (BG_SZ_IW) */
BG_EXPORT int bg_iw_ints(void) { return BG_SZ_IW; }

static int bg_lu(double *A, int *piv, int n) {
    int i, j, k;
    for (k = 0; k < n; k++) {
        int p = k;
        double big = fabs(A[k * n + k]);
        for (i = k + 1; i < n; i++)
            if (fabs(A[i * n + k]) > big) big = fabs(A[i * n + k]), p = i;
        if (!(big > 0.0)) return 0;
        piv[k] = p;
        if (p != k)
            for (j = 0; j < n; j++) {
                double t = A[k * n + j];
                A[k * n + j] = A[p * n + j];
                A[p * n + j] = t;
            }
        for (i = k + 1; i < n; i++) {
            double l = A[i * n + k] /= A[k * n + k];
            for (j = k + 1; j < n; j++) A[i * n + j] -= l * A[k * n + j];
        }
    }
    return 1;
}

static void bg_lu_solve(const double *LU, const int *piv, int n, double *b) {
    int i, j;
    for (i = 0; i < n; i++) {
        double t = b[piv[i]];
        b[piv[i]] = b[i];
        b[i] = t;
    }
    for (i = 1; i < n; i++)
        for (j = 0; j < i; j++) b[i] -= LU[i * n + j] * b[j];
    for (i = n - 1; i >= 0; i--) {
        for (j = i + 1; j < n; j++) b[i] -= LU[i * n + j] * b[j];
        b[i] /= LU[i * n + i];
    }
}

/* The linear systems (I - hj J) dx = b use the ODE's structure: a kinematic row x_i' = x_j (a
 * joint angle and its rate: J row = h e_j, no tau) gives dx_i = b_i + hj h dx_j, a zero row (a
 * discrete state) dx_i = b_i; both are substituted into the other (dynamic) rows, leaving an
 * nd x nd system (8 x 8 instead of 18 x 18 for paper_2d). Index arrays from the preamble:
 * bg_dyn[BG_ND], bg_kin_row / bg_kin_col[BG_NK] (col: a position in bg_dyn), bg_zero[BG_NZERO].
 * BG_JAC gives the dynamic rows only, Jd = [d(h x'_dyn)/dx, d(h x'_dyn)/dtau] column-major, and
 * then h x' itself (CasADi shares their subexpressions: F at the start of the basic step is free). */
static int bg_reduced(const double *Jd, double hj, double h, double *R, int *piv) {
    int a, b, k;
    for (a = 0; a < BG_ND; a++) {
        for (b = 0; b < BG_ND; b++) R[a * BG_ND + b] = (a == b) - hj * Jd[a + bg_dyn[b] * BG_ND];
        for (k = 0; k < BG_NK; k++) R[a * BG_ND + bg_kin_col[k]] += -hj * Jd[a + bg_kin_row[k] * BG_ND] * hj * h;
    }
    return bg_lu(R, piv, BG_ND);
}

/* dx from b (length BG_NX, overwritten with dx) */
static void bg_reduced_solve(const double *Jd, const double *R, const int *piv, double hj, double h, double *b,
                             double *r) {
    int a, k;
    for (a = 0; a < BG_ND; a++) {
        double v = b[bg_dyn[a]];
        for (k = 0; k < BG_NK; k++) v += hj * Jd[a + bg_kin_row[k] * BG_ND] * b[bg_kin_row[k]];
        for (k = 0; k < BG_NZERO; k++) v += hj * Jd[a + bg_zero[k] * BG_ND] * b[bg_zero[k]];
        r[a] = v;
    }
    bg_lu_solve(R, piv, BG_ND, r);
    for (a = 0; a < BG_ND; a++) b[bg_dyn[a]] = r[a];
    for (k = 0; k < BG_NK; k++) b[bg_kin_row[k]] += hj * h * r[bg_kin_col[k]];
}

/* One basic step of normalised length ds from (x, tau0) with the Jacobian in J (and F there, J's
 * tail): columns j = 1, 2, ... of the extrapolation table. Fixed order (ctl NULL): `order`
 * columns, T_KK. Order control (Deuflhard's LIMEX): after column k >= kmin (>= 2) the subdiagonal
 * estimate err_k = max_i |T_kk - T_k,k-1|_i / (atol + rtol max(|x_i|, |T_kk,i|)) (held rows: 0),
 * and the first k with err_k <= 1 gives T_kk; err_K of the last column is left in *err. The result
 * in Tp's row k - 1 (its index returned through *cols). 0, or the codes of bg_limex_step. */
static int bg_basic(const double *x, const double *P, double h, double tau0, double ds, int order,
                    const double *ctl, double *J, double *M, double *xi, double *f, double *b, double *r,
                    double **Tp_, double **Tc_, double *w, casadi_int *iw, int *cols, double *err,
                    double *n_rhs) {
    const casadi_real *arg[BG_SZ_ARG];
    casadi_real *res[BG_SZ_RES];
    const double *Jt = J + BG_ND * BG_NX, *f0 = Jt + BG_ND;
    double *Tp = *Tp_, *Tc = *Tc_, ti, hj;
    int piv[BG_ND + 1], j, k, i, a, kmin = ctl ? (int)ctl[2] : order;
    *err = 0.0;
    for (j = 0; j < order; j++) {
        int nj = j + 1;
        double *t;
        hj = ds / nj;
        if (!bg_reduced(J, hj, h, M, piv)) return 2;
        for (i = 0; i < BG_NX; i++) xi[i] = x[i];
        ti = tau0;
        for (k = 0; k < nj; k++) {
            const double *fk = f0;           /* every column starts at (x, tau0): F once, with J */
            if (k > 0) {
                arg[0] = xi, arg[1] = P, arg[2] = &ti, arg[3] = &h, res[0] = f;
                if (BG_RHS(arg, res, iw, w, 0)) return 1;
                fk = f;
                *n_rhs += 1.0;
            }
            for (i = 0; i < BG_NX; i++) b[i] = hj * fk[i];
            for (a = 0; a < BG_ND; a++) b[bg_dyn[a]] += hj * hj * Jt[a];
            bg_reduced_solve(J, M, piv, hj, h, b, r);
            for (i = 0; i < BG_NX; i++) xi[i] += b[i];
            ti += hj;
        }
        for (i = 0; i < BG_NX; i++) Tc[i] = xi[i];
        for (k = 1; k <= j; k++) {       /* Aitken-Neville: n_j / n_j-k = (j + 1) / (j + 1 - k) */
            double q = (double)nj / (double)(nj - k) - 1.0;
            for (i = 0; i < BG_NX; i++)
                Tc[k * BG_NX + i] = Tc[(k - 1) * BG_NX + i] + (Tc[(k - 1) * BG_NX + i] - Tp[(k - 1) * BG_NX + i]) / q;
        }
        t = Tp, Tp = Tc, Tc = t;
        *cols = j + 1;
        if (ctl && j >= 1) {
            double e = 0.0, rtol = ctl[0], atol = ctl[1];
            const double *d = Tp + j * BG_NX, *s = Tp + (j - 1) * BG_NX;
            for (i = 0; i < BG_NX; i++) {
                double q = fabs(d[i] - s[i]) / (atol + rtol * fmax(fabs(x[i]), fabs(d[i])));
                if (!(q <= e)) e = q;         /* NaN: err NaN, not converged */
            }
            *err = e;
            if (j + 1 >= kmin && e <= 1.0) break;
        }
    }
    *Tp_ = Tp, *Tc_ = Tc;
    return 0;
}

/* x0 -> xf over one communication step of length h made of n_basic basic steps, extrapolation
 * order up to `order` (1..BG_ORDER_MAX); zf, mon at its end. fresh = 0: the first basic step keeps
 * the Jacobian the last call left in `work` (same h): extrapolated linearly implicit Euler is a
 * W-method, of order `order` with any matrix in place of J (Hairer & Wanner II, IV.7 and IV.9),
 * and a J one step old still damps the stiff modes.
 * ctl NULL: fixed order (`order` columns per basic step, the CasADi graph of cosim/limex.py).
 * ctl = {rtol, atol, kmin, depth}: order control (bg_basic); a basic step whose last column still
 * fails the tolerance is rejected and made again as two halves (the same start, the same
 * Jacobian: J does not depend on the step length), at most `depth` halvings deep; a piece at the
 * deepest level is accepted as it is, and counted. The halves after the first take a fresh
 * Jacobian at their start.
 * stats (NULL or 6 doubles, accumulated): accepted basic pieces, columns used, right-hand sides
 * (beyond the Jacobian's own F), Jacobians, rejected pieces, pieces accepted unconverged.
 * 0: done; 1: an evaluation failed; 2: a Newton matrix is singular; 3: bad arguments; 4: the
 * state is not finite. */
BG_EXPORT int bg_limex_step(const double *x0, const double *P, double h, int n_basic, int order, int fresh,
                            const double *ctl, double *stats, double *xf, double *zf, double *mon, double *work,
                            casadi_int *iw) {
    const casadi_real *arg[BG_SZ_ARG];
    casadi_real *res[BG_SZ_RES];
    double *w = work, *J = w + BG_SZ_W, *M = J + BG_ND * (BG_NX + 1) + BG_NX, *xi = M + BG_ND * BG_ND;
    double *f = xi + BG_NX, *b = f + BG_NX, *x = b + BG_NX, *r = x + BG_NX, *Tp = r + BG_NX;
    double *Tc = Tp + BG_ORDER_MAX * BG_NX, *f0 = J + BG_ND * BG_NX + BG_ND;
    double tau, ds, err, sink[6] = {0}, *st = stats ? stats : sink;
    int s, i, rc, cols, depth_max = ctl ? (int)ctl[3] : 0;
    if (n_basic < 1 || order < 1 || order > BG_ORDER_MAX || !(h > 0.0) || depth_max < 0 || depth_max > 30 ||
        (ctl && !(ctl[0] >= 0.0 && ctl[1] >= 0.0 && ctl[0] + ctl[1] > 0.0 && ctl[2] >= 1.0)))
        return 3;
    ds = 1.0 / n_basic;
    for (i = 0; i < BG_NX; i++)
        if (!isfinite(x[i] = x0[i])) return 4;
    for (s = 0; s < n_basic; s++) {
        /* the basic step [s ds, (s + 1) ds] in 2^d pieces, `pos` of them done */
        long pos = 0, pieces = 1;
        int d = 0, need_jac = fresh || s > 0;
        while (pos < pieces) {
            tau = (s + (double)pos / (double)pieces) * ds;
            arg[0] = x, arg[1] = P, arg[2] = &tau, arg[3] = &h;
            if (need_jac) {
                res[0] = J;
                if (BG_JAC(arg, res, iw, w, 0)) return 1;
                st[3] += 1.0;
            } else if (pos == 0 && d == 0) {     /* J of the last call: F alone */
                res[0] = f0;
                if (BG_RHS(arg, res, iw, w, 0)) return 1;
                st[2] += 1.0;
            }
            need_jac = 0;
            rc = bg_basic(x, P, h, tau, ds / pieces, order, ctl, J, M, xi, f, b, r, &Tp, &Tc, w, iw, &cols, &err,
                          &st[2]);
            if (rc) return rc;
            st[1] += cols;
            if (ctl && !(err <= 1.0) && d < depth_max) {
                st[4] += 1.0;                    /* rejected: the same piece as two halves */
                d++, pos *= 2, pieces *= 2;
                continue;
            }
            if (ctl && !(err <= 1.0)) st[5] += 1.0;
            st[0] += 1.0;
            for (i = 0; i < BG_NX; i++) {
                x[i] = Tp[(cols - 1) * BG_NX + i];
                if (!isfinite(x[i])) return 4;
            }
            pos++;
            need_jac = 1;                        /* the next piece starts elsewhere */
        }
    }
    for (i = 0; i < BG_NX; i++) xf[i] = x[i];
    arg[0] = xf, arg[1] = P, res[0] = zf, res[1] = mon;
    if (BG_OUT(arg, res, iw, w, 0)) return 1;
    for (i = 0; i < BG_NZ; i++)
        if (!isfinite(zf[i])) return 4;
    return 0;
}

/* The parameter vector P = [p | vec(D) | x_ref | r] of a Jacobian-coupled step (cosim/coupling.py),
 * assembled here instead of by a dozen numpy operations: J (ne entries, the controller's du/dy in
 * its row-major order), entry e at P[pd[e]] = D[row[e], col[e]] (column-major vec(D); the other
 * entries of D stay 0), x_ref = x, and the curvature term r = u - u0 - D0 (x - x0) of the last call's
 * x0, u0 = p[upos], D0 (kept in mem: BG_NX + nu + ne doubles) unless `first` or not `curvature`.
 * 1 if an entry of J is not finite (nothing written), else 0. */
BG_EXPORT int bg_coupled_parameters(double *P, const double *p, int np, const double *J, int ne, const int *pd,
                                    const int *row, const int *col, const int *upos, int nu, const double *x,
                                    int curvature, int first, double *mem) {
    double *x0 = mem, *u0 = x0 + BG_NX, *J0 = u0 + nu, *xr = P + np + nu * BG_NX, *r = xr + BG_NX;
    int i, e, k;
    for (e = 0; e < ne; e++)
        if (!isfinite(J[e])) return 1;
    for (i = 0; i < np; i++) P[i] = p[i];
    for (e = 0; e < ne; e++) P[pd[e]] = J[e];
    for (i = 0; i < BG_NX; i++) xr[i] = x[i];
    for (k = 0; k < nu; k++) r[k] = 0.0;
    if (curvature && !first) {
        for (k = 0; k < nu; k++) r[k] = p[upos[k]] - u0[k];
        for (e = 0; e < ne; e++) r[row[e]] -= J0[e] * (x[col[e]] - x0[col[e]]);
    }
    for (i = 0; i < BG_NX; i++) x0[i] = x[i];
    for (k = 0; k < nu; k++) u0[k] = p[upos[k]];
    for (e = 0; e < ne; e++) J0[e] = J[e];
    return 0;
}
