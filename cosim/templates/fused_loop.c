/* Gauss-Seidel communication steps of the Jacobian-coupled plant slave and a controller FMU, in C
 * (cosim/fused.py): per step, the same calls in the same order as the Python master makes them
 * (GaussSeidel._step, PlantSlave.do_step, JacobianCoupling.before_step, FmuSlave.set/do_step/get):
 *   1 the controller's directional derivatives (compressed seeds, cosim/fmi_direct.py Jacobian),
 *   2 bg_coupled_parameters, 3 bg_limex_step (and the plant's monitors), 4 fmiXSet of the states
 *   the controller reads, 5 fmiXDoStep, 6 fmiXGet of its outputs, then their values into the
 *   plant's inputs, 7 (FMI 2, recorded outputs other than the routed ones) a second fmi2GetReal.
 * Anything the Python path would treat specially (a status > Warning, a LIMEX failure code, a
 * monitor <= 0, FMI 3 terminate / early return, a non-finite output) ends the call at that step:
 * the step's start state is restored (curvature memory, first flag, Jacobian age, plant inputs)
 * and Python repeats the step, replaying the results of the calls made here (`stage`, `status`).
 * Every buffer is the caller's (numpy arrays of the Python objects): no allocation, no state. */
#define _POSIX_C_SOURCE 199309L      /* clock_gettime under a strict -std */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

typedef int (*dd2_fn)(void *, const uint32_t *, size_t, const uint32_t *, size_t, const double *, double *);
typedef int (*dd3_fn)(void *, const uint32_t *, size_t, const uint32_t *, size_t, const double *, size_t, double *,
                      size_t);
typedef int (*rw2_fn)(void *, const uint32_t *, size_t, double *);
typedef int (*rw3_fn)(void *, const uint32_t *, size_t, double *, size_t);
typedef int (*step2_fn)(void *, double, double, int);
typedef int (*step3_fn)(void *, double, double, bool, bool *, bool *, bool *, double *);
typedef int (*limex_fn)(const double *, const double *, double, int, int, int, const double *, double *, double *,
                        double *, double *, double *, long long *);
typedef int (*coupled_fn)(double *, const double *, int, const double *, int, const int *, const int *, const int *,
                          const int *, int, const double *, int, int, double *);

/* every field 8 bytes: the ctypes Structure of cosim/fused.py lays it out without padding */
typedef struct {
    /* the controller FMU */
    void *instance;
    long long fmi;                      /* 2 or 3 */
    void *dd, *set, *get, *dostep;      /* its fmiXGetDirectionalDerivative, SetReal, GetReal, DoStep */
    long long ngroups, nunknowns, nscatter;
    const uint32_t *unknowns;
    const uint64_t *knowns;             /* per group: the address of its known value references */
    const long long *nknowns;
    const uint64_t *seeds;              /* per group: the address of its seed */
    double *sens;                       /* ngroups x nunknowns */
    const long long *scatter_to, *scatter_from;
    double *J;                          /* du/dy, row-major: the coupling's entries */
    long long nset, nget, nrec;
    const uint32_t *set_vr, *get_vr, *rec_vr;
    double *set_val, *get_val, *rec_val;
    const long long *set_from;          /* state index of each value set */
    long long nroute;
    const long long *route_from, *route_to;   /* get_val position -> plant parameter index */
    bool *flags;                        /* FMI 3 doStep: eventHandlingNeeded, terminateSimulation, earlyReturn */
    double *last;                       /* FMI 3 doStep: lastSuccessfulTime */
    const long long *logged;            /* messages the FMU logged so far (its slave's counter) */
    /* the plant */
    void *limex, *coupled;
    long long nx, nz, np, nm, order, every;
    double h_max;
    double *P, *p, *x0, *xf, *zf, *mon, *work;
    long long *iw;
    long long ne, nu, curvature;
    const int *pd, *row, *col, *upos;
    double *mem, *mem_saved;            /* curvature memory (nx + nu + ne) and its copy at the step's start */
    double *u_saved;                    /* the plant inputs at the step's start (nroute) */
    long long check_monitors;
    /* in and out: the Python objects' state */
    long long first, jac_age, jac_valid, jac_n;
    double jac_h;
    /* results */
    double t_plant, t_deriv, t_ctrl;    /* wall time of completed steps [s] */
    long long stage, status, group, log_mark;
    double *store_x, *store_z, *store_get, *store_rec;   /* per completed step */
    long long *store_changed;           /* the controller's outputs changed a plant input */
    long long nP;
    double *store_P;                    /* P of each completed step, or NULL (observed outputs recorded) */
    const double *ctl;                  /* the LIMEX step's order control (NULL: fixed order) */
    double *lstats;                     /* and its counters (CompiledLimex.stats) */
} bg_fused;

/* its size, which Python checks against its Structure's */
__attribute__((visibility("default"))) long long bg_fused_size(void) { return (long long)sizeof(bg_fused); }

enum { BG_DERIV = 1, BG_JACNAN, BG_LIMEX, BG_MONITOR, BG_SET, BG_DOSTEP, BG_GET, BG_RECGET };

static double bg_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);         /* vDSO: no system call */
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int bg_finite(const double *v, long long n) {
    long long i;
    for (i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static int bg_rw(bg_fused *f, const uint32_t *vr, long long n, double *v, int setter) {
    void *fn = setter ? f->set : f->get;
    if (f->fmi == 2) return ((rw2_fn)fn)(f->instance, vr, (size_t)n, v);
    return ((rw3_fn)fn)(f->instance, vr, (size_t)n, v, (size_t)n);
}

/* Steps k0 .. k1 - 1 between the communication points `points`; the number completed. A stop
 * before k1 leaves `stage` (which call; 0: none) and `status` (its FMI status or LIMEX code). */
__attribute__((visibility("default"))) long long bg_fused_steps(bg_fused *f, const double *points, long long k0,
                                                                long long k1) {
    long long k, g, i;
    int saved_age, saved_valid, saved_n, saved_first, st;
    double saved_h;
    f->stage = f->status = 0;
    for (k = k0; k < k1; k++) {
        const double t = points[k], h = points[k + 1] - t;   /* as the master: t_next - t */
        double t0, t1, t2, t3, t4;
        int n, fresh, changed = 0;
        long long row = k - k0;
        saved_age = (int)f->jac_age, saved_valid = (int)f->jac_valid, saved_n = (int)f->jac_n;
        saved_first = (int)f->first, saved_h = f->jac_h;
        memcpy(f->mem_saved, f->mem, (size_t)(f->nx + f->nu + f->ne) * sizeof(double));
        for (i = 0; i < f->nroute; i++) f->u_saved[i] = f->p[f->route_to[i]];
        t0 = bg_now();
        for (g = 0; g < f->ngroups; g++) {               /* 1: du/dy, one call per seed group */
            const uint32_t *kn = (const uint32_t *)(uintptr_t)f->knowns[g];
            const double *sd = (const double *)(uintptr_t)f->seeds[g];
            double *sens = f->sens + g * f->nunknowns;
            f->log_mark = *f->logged;
            if (f->fmi == 2)
                st = ((dd2_fn)f->dd)(f->instance, f->unknowns, (size_t)f->nunknowns, kn, (size_t)f->nknowns[g], sd,
                                     sens);
            else
                st = ((dd3_fn)f->dd)(f->instance, f->unknowns, (size_t)f->nunknowns, kn, (size_t)f->nknowns[g], sd,
                                     (size_t)f->nknowns[g], sens, (size_t)f->nunknowns);
            if (st > 1) {
                f->stage = BG_DERIV, f->status = st, f->group = g;
                goto stop;
            }
        }
        for (i = 0; i < f->nscatter; i++) f->J[f->scatter_to[i]] = f->sens[f->scatter_from[i]];
        memcpy(f->P, f->p, (size_t)f->np * sizeof(double));  /* 2: P = [p, vec(D), x_ref, r] */
        if (((coupled_fn)f->coupled)(f->P, f->P, (int)f->np, f->J, (int)f->ne, f->pd, f->row, f->col, f->upos,
                                     (int)f->nu, f->x0, (int)f->curvature, (int)f->first, f->mem)) {
            f->stage = BG_JACNAN;
            goto stop;
        }
        f->first = 0;
        t1 = bg_now();
        f->jac_age = (f->jac_age + 1) % f->every;          /* 3: PlantSlave._fresh_jacobian */
        fresh = f->jac_age == 1 % f->every;
        n = (int)ceil(h / f->h_max - 1e-9);                /* cosim/limex.py basic_steps */
        if (n < 1) n = 1;
        fresh = fresh || !f->jac_valid || !(fabs(f->jac_h - h) <= 1e-9 * h) || f->jac_n != n;   /* same_step */
        f->jac_valid = 0;
        st = ((limex_fn)f->limex)(f->x0, f->P, h, n, (int)f->order, fresh, f->ctl, f->lstats, f->xf, f->zf, f->mon,
                                  f->work, f->iw);
        if (st) {
            f->stage = BG_LIMEX, f->status = st;
            goto stop;
        }
        f->jac_valid = 1, f->jac_h = h, f->jac_n = n;
        if (f->check_monitors)
            for (i = 0; i < f->nm; i++)
                if (!(f->mon[i] > 0)) {
                    f->stage = BG_MONITOR;
                    goto stop;
                }
        t2 = bg_now();
        for (i = 0; i < f->nset; i++) f->set_val[i] = f->xf[f->set_from[i]];   /* 4 */
        f->log_mark = *f->logged;
        st = bg_rw(f, f->set_vr, f->nset, f->set_val, 1);
        if (st > 1) {
            f->stage = BG_SET, f->status = st;
            goto stop;
        }
        t3 = bg_now();                                      /* 5 */
        f->log_mark = *f->logged;
        if (f->fmi == 2)
            st = ((step2_fn)f->dostep)(f->instance, t, h, 1);
        else
            st = ((step3_fn)f->dostep)(f->instance, t, h, true, f->flags, f->flags + 1, f->flags + 2, f->last);
        t4 = bg_now();
        if (st > 1 || (f->fmi == 3 && (f->flags[1] || f->flags[2]))) {
            f->stage = BG_DOSTEP, f->status = st;
            goto stop;
        }
        f->log_mark = *f->logged;                           /* 6 */
        st = bg_rw(f, f->get_vr, f->nget, f->get_val, 0);
        if (st > 1 || !bg_finite(f->get_val, f->nget)) {
            f->stage = BG_GET, f->status = st;
            goto stop;
        }
        for (i = 0; i < f->nroute; i++) {
            double v = f->get_val[f->route_from[i]];
            if (v != f->p[f->route_to[i]]) f->p[f->route_to[i]] = v, changed = 1;
        }
        if (f->nrec) {                                      /* 7 */
            f->log_mark = *f->logged;
            st = bg_rw(f, f->rec_vr, f->nrec, f->rec_val, 0);
            if (st > 1 || !bg_finite(f->rec_val, f->nrec)) {
                f->stage = BG_RECGET, f->status = st;
                goto stop;
            }
        }
        memcpy(f->x0, f->xf, (size_t)f->nx * sizeof(double));
        memcpy(f->store_x + row * f->nx, f->xf, (size_t)f->nx * sizeof(double));
        memcpy(f->store_z + row * f->nz, f->zf, (size_t)f->nz * sizeof(double));
        memcpy(f->store_get + row * f->nget, f->get_val, (size_t)f->nget * sizeof(double));
        if (f->nrec) memcpy(f->store_rec + row * f->nrec, f->rec_val, (size_t)f->nrec * sizeof(double));
        f->store_changed[row] = changed;
        if (f->store_P) memcpy(f->store_P + row * f->nP, f->P, (size_t)f->nP * sizeof(double));
        f->t_deriv += t1 - t0, f->t_plant += t2 - t0, f->t_ctrl += t4 - t3;
    }
    return k1 - k0;
stop:
    f->jac_age = saved_age, f->jac_valid = saved_valid, f->jac_n = saved_n, f->jac_h = saved_h;
    f->first = saved_first;
    memcpy(f->mem, f->mem_saved, (size_t)(f->nx + f->nu + f->ne) * sizeof(double));
    for (i = 0; i < f->nroute; i++) f->p[f->route_to[i]] = f->u_saved[i];
    return k - k0;
}
