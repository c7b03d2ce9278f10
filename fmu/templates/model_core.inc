/* Version-independent core of the blindgrasp FMI wrappers: instance data,
 * value-reference decoding, checked get/set and evaluation of the CasADi law.
 *
 * One translation unit. fmi2_cs.c / fmi3_cs.c #include this file, and this file
 * #includes the CasADi-generated law (<model>_law.inc) with CASADI_SYMBOL_EXPORT
 * defined as `static`: every helper and every CasADi function has internal
 * linkage, so the library exports the FMI API and nothing else however
 * sources/ is compiled (fmpy compile, CMake, `cc -shared -fPIC` on every .c file:
 * the wrapper is the only .c file there), without relying on -fvisibility.
 * Before the #include the wrapper defines `struct bg_host` (the importer's
 * callbacks) and the three functions bg_host_alloc / bg_host_free / bg_host_log.
 *
 * Rules enforced here (each violation: error status + message, nothing changed):
 *   - a call is only accepted in the states its FMI function allows;
 *   - NULL arrays with nvr > 0, unknown value references, values that are NaN/inf,
 *     and writes to variables that are not settable in the current state;
 *   - doStep with a step size <= 0, or from a communication point that is not
 *     the FMU's current time (within rounding).
 * A call that fails validation leaves the instance exactly as it was, so the
 * importer may report the error and go on (the standard would allow us to refuse
 * everything but reset/free after an error; being lenient costs nothing here).
 */

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "model_config.h"

#if defined(__GNUC__)
#define BG_UNUSED __attribute__((unused))
#else
#define BG_UNUSED
#endif

/* The law with internal linkage. CasADi's generated code leaves the memory
 * arguments of a function without memory unused: not our warning to fix. */
#define CASADI_SYMBOL_EXPORT static BG_UNUSED
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif
#include BG_LAW_SOURCE
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#define BG_DIM(n) ((n) > 0 ? (n) : 1) /* C has no zero-length arrays */

typedef enum { BG_OK = 0, BG_WARNING = 1, BG_DISCARD = 2, BG_ERROR = 3, BG_FATAL = 4 } bg_status;

typedef enum {
    BG_INSTANTIATED = 1 << 0,
    BG_INIT_MODE = 1 << 1,
    BG_STEP_MODE = 1 << 2,
    BG_TERMINATED = 1 << 3
} bg_state;

#define BG_N_STATES 4 /* the names in the order of the bits, for fmi_common.inc */
#define BG_STATE_NAMES {"Instantiated", "Initialization Mode", "Step Mode", "Terminated"}

#define BG_ANY_STATE (BG_INSTANTIATED | BG_INIT_MODE | BG_STEP_MODE | BG_TERMINATED)
#define BG_GETTABLE (BG_INIT_MODE | BG_STEP_MODE | BG_TERMINATED)
#define BG_SETTABLE (BG_INSTANTIATED | BG_INIT_MODE | BG_STEP_MODE)

typedef enum { BG_G_TIME, BG_G_Y, BG_G_U, BG_G_P, BG_G_C } bg_group;

/* log categories (bit flags); errors are always reported */
#define BG_LOG_WARNING 1u
#define BG_LOG_CALLS 2u

typedef struct bg_instance {
    struct bg_instance *next; /* registry of live instances, see bg_valid in fmi_common.inc */
    bg_state state;
    double time;
    double y[BG_DIM(BG_NY)];
    double u[BG_DIM(BG_NU)];
    double p[BG_DIM(BG_NP)];
    double c[BG_DIM(BG_NC)];
    int dirty; /* outputs stale w.r.t. y, p, c */
    double jac[BG_DIM(BG_NU * BG_NY)]; /* du/dy, column-major, for GetDirectionalDerivative */
    /* CasADi work arrays, sized by <law>_work(), private to this instance */
    const casadi_real **arg;
    casadi_real **res;
    casadi_int *iw;
    casadi_real *w;
    int mem;
    int mem_jac;
    char *name;
    unsigned log_mask;
    struct bg_host host;
} bg_instance;

#include "fmi_common.inc"

/* ---- value references (scheme: see spec.py / modelDescription.xml) ---- */

static int bg_decode(unsigned vr, bg_group *g, size_t *i) {
    unsigned block = vr / BG_GROUP_SIZE, k = vr % BG_GROUP_SIZE;
    size_t n;
    if (vr == 0) {
        *g = BG_G_TIME;
        *i = 0;
        return BG_HAS_TIME;
    }
    switch (block) {
    case 0: *g = BG_G_Y; n = BG_NY; break;
    case 1: *g = BG_G_U; n = BG_NU; break;
    case 2: *g = BG_G_P; n = BG_NP; break;
    case 3: *g = BG_G_C; n = BG_NC; break;
    default: return 0;
    }
    if (k == 0 || k - 1 >= n) return 0;
    *i = k - 1;
    return 1;
}

static const char *bg_name(bg_group g, size_t i) {
    switch (g) {
    case BG_G_Y: return bg_y_name[i];
    case BG_G_U: return bg_u_name[i];
    case BG_G_P: return bg_p_name[i];
    case BG_G_C: return bg_c_name[i];
    default: return "time";
    }
}

static double *bg_slot(bg_instance *inst, bg_group g, size_t i) {
    switch (g) {
    case BG_G_Y: return &inst->y[i];
    case BG_G_U: return &inst->u[i];
    case BG_G_P: return &inst->p[i];
    case BG_G_C: return &inst->c[i];
    default: return &inst->time;
    }
}

/* states in which a variable of group g may be written */
static int bg_writable_in(bg_group g) {
    switch (g) {
    case BG_G_Y: return BG_SETTABLE;
    case BG_G_P: return BG_PARAMS_TUNABLE ? BG_SETTABLE : (BG_INSTANTIATED | BG_INIT_MODE);
    default: return 0; /* outputs, captured values and time are computed */
    }
}

/* ---- lifecycle ---- */

/* Until initialisation ends, each captured value follows its source input. */
static void bg_follow_inputs(bg_instance *inst) {
    size_t k;
    if (!(inst->state & (BG_INSTANTIATED | BG_INIT_MODE))) return;
    for (k = 0; k < BG_NC; k++) inst->c[k] = inst->y[bg_c_source[k]];
}

static void bg_set_start_values(bg_instance *inst) {
    memcpy(inst->y, bg_y_start, sizeof inst->y);
    memcpy(inst->p, bg_p_start, sizeof inst->p);
    memset(inst->u, 0, sizeof inst->u);
    inst->time = 0.0;
    inst->state = BG_INSTANTIATED;
    inst->dirty = 1;
    bg_follow_inputs(inst);
}

static void bg_destroy(bg_instance *inst) {
    struct bg_host host = inst->host;
    if (inst->mem >= 0) {
        BG_LAW_RELEASE(inst->mem);
        BG_LAW_DECREF();
    }
    if (inst->mem_jac >= 0) {
        BG_JAC_RELEASE(inst->mem_jac);
        BG_JAC_DECREF();
    }
    bg_host_free(&host, (void *)inst->arg);
    bg_host_free(&host, inst->res);
    bg_host_free(&host, inst->iw);
    bg_host_free(&host, inst->w);
    bg_host_free(&host, inst->name);
    bg_host_free(&host, inst);
}

/* fmiXFreeInstance: NULL, foreign and already freed pointers are ignored */
static void bg_free_instance(void *p) {
    if (bg_unregister(p)) bg_destroy((bg_instance *)p);
}

/* model_exchange: always 0 (Co-Simulation only), the plant core's signature */
static bg_instance *bg_create(const struct bg_host *host, const char *name, int logging_on, int model_exchange) {
    casadi_int n_arg = 0, n_res = 0, n_iw = 0, n_w = 0, j_arg = 0, j_res = 0, j_iw = 0, j_w = 0;
    size_t len = strlen(name);
    bg_instance *inst = (bg_instance *)bg_host_alloc(host, 1, sizeof(bg_instance));
    (void)model_exchange;
    if (!inst) {
        bg_host_log(host, name, BG_ERROR, "logStatusError", "instantiate: out of memory");
        return NULL;
    }
    inst->host = *host;
    inst->mem = -1;
    inst->mem_jac = -1;
    inst->log_mask = logging_on ? (BG_LOG_WARNING | BG_LOG_CALLS) : 0u;
    BG_LAW_WORK(&n_arg, &n_res, &n_iw, &n_w);
    BG_JAC_WORK(&j_arg, &j_res, &j_iw, &j_w); /* one set of work arrays serves both functions */
    if (j_arg > n_arg) n_arg = j_arg;
    if (j_res > n_res) n_res = j_res;
    if (j_iw > n_iw) n_iw = j_iw;
    if (j_w > n_w) n_w = j_w;
    inst->name = (char *)bg_host_alloc(host, len + 1, 1);
    inst->arg = (const casadi_real **)bg_host_alloc(host, (size_t)BG_DIM(n_arg), sizeof(casadi_real *));
    inst->res = (casadi_real **)bg_host_alloc(host, (size_t)BG_DIM(n_res), sizeof(casadi_real *));
    inst->iw = (casadi_int *)bg_host_alloc(host, (size_t)BG_DIM(n_iw), sizeof(casadi_int));
    inst->w = (casadi_real *)bg_host_alloc(host, (size_t)BG_DIM(n_w), sizeof(casadi_real));
    if (!inst->name || !inst->arg || !inst->res || !inst->iw || !inst->w || n_arg < 3 || n_res < 1) {
        bg_host_log(host, name, BG_ERROR, "logStatusError", "instantiate: out of memory");
        bg_destroy(inst);
        return NULL;
    }
    memcpy(inst->name, name, len + 1);
    BG_LAW_INCREF();
    inst->mem = BG_LAW_CHECKOUT();
    if (inst->mem >= 0) {
        BG_JAC_INCREF();
        inst->mem_jac = BG_JAC_CHECKOUT();
        if (inst->mem_jac < 0) BG_JAC_DECREF();
    }
    if (inst->mem < 0 || inst->mem_jac < 0) {
        if (inst->mem >= 0) {
            BG_LAW_RELEASE(inst->mem);
            inst->mem = -1;
        }
        BG_LAW_DECREF();
        bg_log(inst, BG_ERROR, 0, "instantiate: no CasADi memory available");
        bg_destroy(inst);
        return NULL;
    }
    bg_set_start_values(inst);
    bg_register(inst);
    return inst;
}

/* ---- evaluation ---- */

static bg_status bg_evaluate(bg_instance *inst, const char *fn) {
    size_t k;
    int rc;
    if (!inst->dirty) return BG_OK;
    bg_follow_inputs(inst);
    inst->arg[0] = inst->y;
    inst->arg[1] = inst->p;
    inst->arg[2] = inst->c;
    inst->res[0] = inst->u;
    rc = BG_LAW(inst->arg, inst->res, inst->iw, inst->w, inst->mem);
    if (rc != 0) {
        bg_log(inst, BG_ERROR, 0, "%s: evaluation of the control law failed (CasADi code %d)", fn, rc);
        return BG_ERROR;
    }
    for (k = 0; k < BG_NU; k++) {
        if (!isfinite(inst->u[k])) {
            bg_log(inst, BG_ERROR, 0, "%s: output '%s' (vr %u) evaluated to %g", fn, bg_u_name[k],
                   (unsigned)(BG_VR_U + k), inst->u[k]);
            return BG_ERROR;
        }
    }
    inst->dirty = 0;
    return BG_OK;
}

/* ---- checked access ---- */

/* what fmi_access.inc needs to know of the groups: inputs and parameters have start values; an
 * output is computed by the law; no value has a sign constraint; every access lets the captured
 * values follow the inputs until initialisation ends */
#define BG_COMPUTED(g) ((g) != BG_G_Y && (g) != BG_G_P)
#define BG_NEEDS_EVAL(g) ((g) == BG_G_U)
#define BG_POSITIVE(g) 0
#define BG_ACCESSED(inst) bg_follow_inputs(inst)
#include "fmi_access.inc"

/* Directional derivative of outputs w.r.t. inputs (FMI 2.0 3.2.1 / 4.2.2
 * fmi2GetDirectionalDerivative, FMI 3.0 3.2.1 / 4.2.1 fmi3GetDirectionalDerivative):
 * sensitivity[i] = sum_j du_unknown[i]/dy_known[j] seed[j], at the current inputs,
 * parameters and captured values; du/dy is the CasADi Jacobian of the law, generated
 * into this unit (exact, not finite differences). The unknowns must be outputs and
 * the knowns inputs: the outputs depend on nothing else that varies in Step Mode. */
static bg_status bg_directional(bg_instance *inst, const char *fn, const unsigned unknown[], size_t n_unknown,
                                const unsigned known[], size_t n_known, const double seed[], double sens[]) {
    size_t k, l, iu = 0, iy = 0;
    bg_group g;
    int rc;
    if (!bg_derivative_args(inst, fn, unknown, n_unknown, known, n_known, seed, sens, 1u << BG_G_U,
                            "an output (derivatives are of outputs only)", 1u << BG_G_Y,
                            "an input (derivatives are with respect to inputs only)"))
        return BG_ERROR;
    bg_follow_inputs(inst);
    inst->arg[0] = inst->y;
    inst->arg[1] = inst->p;
    inst->arg[2] = inst->c;
    inst->res[0] = inst->jac;
    rc = BG_JAC(inst->arg, inst->res, inst->iw, inst->w, inst->mem_jac);
    if (rc != 0) {
        bg_log(inst, BG_ERROR, 0, "%s: evaluation of du/dy failed (CasADi code %d)", fn, rc);
        return BG_ERROR;
    }
    for (k = 0; k < n_unknown; k++) {
        double acc = 0.0;
        bg_decode(unknown[k], &g, &iu);
        for (l = 0; l < n_known; l++) {
            bg_decode(known[l], &g, &iy);
            acc += inst->jac[iy * BG_NU + iu] * seed[l];
        }
        if (!isfinite(acc)) {
            bg_log(inst, BG_ERROR, 0, "%s: derivative of '%s' evaluated to %g", fn, bg_u_name[iu], acc);
            return BG_ERROR;
        }
        sens[k] = acc;
    }
    return BG_OK;
}

static bg_status bg_exit_init(bg_instance *inst, const char *fn) {
    if (!bg_allowed(inst, BG_INIT_MODE, fn)) return BG_ERROR;
    bg_follow_inputs(inst); /* last chance: freeze the captured values now */
    inst->state = BG_STEP_MODE;
    bg_log(inst, BG_OK, BG_LOG_CALLS, "%s: captured values frozen, entering Step Mode", fn);
    return BG_OK;
}

/* Communication points: doStep advances from t = the FMU's current time (FMI 2.0
 * 4.2.2, FMI 3.0 4.2.1: t_{i+1} = currentCommunicationPoint + communicationStepSize).
 * FMI 3.0 requires communicationStepSize > 0; FMI 2.0 gives a zero step no meaning
 * for an FMU without event handling, so both versions refuse h <= 0 here.
 * A t that differs from the FMU's time by more
 * than rounding would make it go back (a repeated step without fmiXSetFMUState,
 * which this FMU cannot do) or skip: refused. The tolerance allows for an importer
 * that forms its communication points otherwise than by adding step sizes (e.g.
 * t0 + k h): some hundred ulps of the times involved. */
#define BG_TIME_TOLERANCE(a, b) (256.0 * DBL_EPSILON * fmax(fabs(a), fabs(b)))

static bg_status bg_do_step(bg_instance *inst, const char *fn, double t, double h) {
    if (!bg_allowed(inst, BG_STEP_MODE, fn)) return BG_ERROR;
    if (!isfinite(t) || !isfinite(h) || !(h > 0.0)) {
        bg_log(inst, BG_ERROR, 0, "%s: invalid communication point %.17g or step size %.17g (must be > 0)", fn,
               t, h);
        return BG_ERROR;
    }
    if (fabs(t - inst->time) > BG_TIME_TOLERANCE(t, inst->time)) {
        bg_log(inst, BG_ERROR, 0,
               "%s: currentCommunicationPoint %.17g is not the FMU's time %.17g: communication points must "
               "follow each other (t_{i+1} = t_i + h_i), without going back or skipping",
               fn, t, inst->time);
        return BG_ERROR;
    }
#if defined(BG_TEST_DISCARD_FROM)
    /* test hook for importers (-DBG_TEST_DISCARD_FROM=t): every step ending after t is
     * rejected, the instance unchanged, as Discard means (FMI 3.0 4.2.1) */
    if (t + h > BG_TEST_DISCARD_FROM) {
        bg_log(inst, BG_DISCARD, 0, "%s: step to %.17g rejected (built with BG_TEST_DISCARD_FROM)", fn, t + h);
        return BG_DISCARD;
    }
#endif
    if (bg_evaluate(inst, fn) != BG_OK) return BG_ERROR;
    inst->time = t + h;
    bg_log(inst, BG_OK, BG_LOG_CALLS, "%s(%.17g, %.17g)", fn, t, h);
    return BG_OK;
}
