/* A minimal FMI 3.0 FMU (Model Exchange and Co-Simulation) around a small model, for the master's
 * tests; the FMI 3 twin of fmi2_engine.c. Value references are global (FMI 3.0, 2.4.7): the model
 * file's table vars3[] maps each to its type, offset and size (an array variable has size > 1,
 * its values are stored row-major, FMI 3.0 2.2.6.3). Entry points the model does not use are
 * provided as stubs returning fmi3Error by a generated file (tests/tiny_fmus.py). FMI 3
 * Enumerations are Int64 (fmi3GetInt64 / fmi3SetInt64) and live in the integer storage (V_INT).
 * As in fmi2_engine.c, Model Exchange refuses to set a variable that is not continuous in
 * Continuous-Time Mode (FMI 3.0, 3.2.1: fmi3Set{VariableType} there only for inputs of
 * variability continuous). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include "fmi3Functions.h"

#define MODEL_PART 1
#include MODEL_FILE
#undef MODEL_PART
#define MODEL_PART 2

enum { V_FLOAT64, V_INT, V_BOOL, V_OTHER };
typedef struct { unsigned vr; int kind; int offset; int size; } Var3;

typedef struct {
    double r[N_REAL > 0 ? N_REAL : 1];
    long long i[N_INT > 0 ? N_INT : 1];
    int b[N_BOOL > 0 ? N_BOOL : 1];
    double time;
    int next_event_defined;
    double next_event_time;
    int cs, early_allowed, mode;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    char name[64];
} Model;
enum { M_INSTANTIATED, M_INIT, M_EVENT, M_CONTINUOUS, M_STEP };

#define FMI3 1
#include MODEL_FILE
#ifndef HAS_EARLY_RETURN
static double model_early_return_time(Model *m) { (void)m; return INFINITY; }
#endif

static const Var3 *find(fmi3ValueReference vr, int kind) {
    for (size_t k = 0; k < sizeof vars3 / sizeof vars3[0]; k++)
        if (vars3[k].vr == vr) return vars3[k].kind == kind ? &vars3[k] : NULL;
    return NULL;
}
static void log_msg(Model *m, fmi3Status s, const char *msg) {
    if (m->log) m->log(m->env, s, "log", msg);
}
static int refused_in_continuous_time(Model *m, const char *fn, int discrete) {
    if (m->mode != M_CONTINUOUS || !discrete) return 0;
    char msg[160];
    snprintf(msg, sizeof msg, "%s: a discrete variable cannot be set in Continuous-Time Mode", fn);
    log_msg(m, fmi3Error, msg);
    return 1;
}

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi3OK;
}
static Model *make(fmi3String name, fmi3InstanceEnvironment env, fmi3LogMessageCallback log, int cs) {
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->cs = cs; m->env = env; m->log = log; m->mode = M_INSTANTIATED;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "");
    model_start(m);
    return m;
}
fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean vis,
                                          fmi3Boolean log, fmi3InstanceEnvironment env, fmi3LogMessageCallback cb) {
    (void)token; (void)res; (void)vis; (void)log;
    return make(name, env, cb, 0);
}
fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean vis,
                                         fmi3Boolean log, fmi3Boolean event_mode, fmi3Boolean early,
                                         const fmi3ValueReference req[], size_t nreq, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback cb, fmi3IntermediateUpdateCallback upd) {
    (void)token; (void)res; (void)vis; (void)log; (void)event_mode; (void)req; (void)nreq; (void)upd;
    Model *m = make(name, env, cb, 1);
    if (m) m->early_allowed = early;
    return m;
}
void fmi3FreeInstance(fmi3Instance c) { free(c); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_def, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean stop_def, fmi3Float64 stop) {
    (void)tol_def; (void)tol; (void)stop_def; (void)stop;
    ((Model *)c)->time = t0; ((Model *)c)->mode = M_INIT; return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Model *m = c; model_calc(m); m->mode = m->cs ? M_STEP : M_EVENT; return fmi3OK;
}
fmi3Status fmi3EnterEventMode(fmi3Instance c) { ((Model *)c)->mode = M_EVENT; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { Model *m = c; model_start(m); m->mode = M_INSTANTIATED; return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Model *m = c; size_t j = 0; model_calc(m);
    for (size_t k = 0; k < n; k++) {
        const Var3 *d = find(vr[k], V_FLOAT64);
        if (!d || j + d->size > nv) return fmi3Error;
        for (int e = 0; e < d->size; e++) v[j++] = m->r[d->offset + e];
    }
    return j == nv ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv) {
    Model *m = c; size_t j = 0;
    for (size_t k = 0; k < n; k++) {
        const Var3 *d = find(vr[k], V_FLOAT64);
        if (!d || j + d->size > nv) return fmi3Error;
        if (refused_in_continuous_time(m, "fmi3SetFloat64", model_real_discrete(vr[k]))) return fmi3Error;
        for (int e = 0; e < d->size; e++) m->r[d->offset + e] = v[j++];
    }
    return j == nv ? fmi3OK : fmi3Error;
}
#define INTS(T, F)                                                                                      \
    fmi3Status fmi3Get##F(fmi3Instance c, const fmi3ValueReference vr[], size_t n, T v[], size_t nv) {  \
        Model *m = c; size_t j = 0; model_calc(m);                                                      \
        for (size_t k = 0; k < n; k++) {                                                                \
            const Var3 *d = find(vr[k], V_INT); if (!d || j + d->size > nv) return fmi3Error;          \
            for (int e = 0; e < d->size; e++) v[j++] = (T)m->i[d->offset + e]; }                       \
        return j == nv ? fmi3OK : fmi3Error; }                                                          \
    fmi3Status fmi3Set##F(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const T v[], size_t nv) { \
        Model *m = c; size_t j = 0;                                                                     \
        for (size_t k = 0; k < n; k++) {                                                                \
            const Var3 *d = find(vr[k], V_INT); if (!d || j + d->size > nv) return fmi3Error;          \
            if (refused_in_continuous_time(m, "fmi3Set" #F, 1)) return fmi3Error;                     \
            for (int e = 0; e < d->size; e++) m->i[d->offset + e] = (long long)v[j++]; }               \
        return j == nv ? fmi3OK : fmi3Error; }
INTS(fmi3Int8, Int8) INTS(fmi3UInt8, UInt8) INTS(fmi3Int16, Int16) INTS(fmi3UInt16, UInt16)
INTS(fmi3Int32, Int32) INTS(fmi3UInt32, UInt32) INTS(fmi3Int64, Int64) INTS(fmi3UInt64, UInt64)
fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[], size_t nv) {
    Model *m = c; size_t j = 0; model_calc(m);
    for (size_t k = 0; k < n; k++) {
        const Var3 *d = find(vr[k], V_BOOL);
        if (!d || j + d->size > nv) return fmi3Error;
        for (int e = 0; e < d->size; e++) v[j++] = m->b[d->offset + e] != 0;
    }
    return j == nv ? fmi3OK : fmi3Error;
}
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Boolean v[], size_t nv) {
    Model *m = c; size_t j = 0;
    for (size_t k = 0; k < n; k++) {
        const Var3 *d = find(vr[k], V_BOOL);
        if (!d || j + d->size > nv) return fmi3Error;
        if (refused_in_continuous_time(m, "fmi3SetBoolean", 1)) return fmi3Error;
        for (int e = 0; e < d->size; e++) m->b[d->offset + e] = v[j++] ? 1 : 0;
    }
    return j == nv ? fmi3OK : fmi3Error;
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *need, fmi3Boolean *term, fmi3Boolean *nom,
                                    fmi3Boolean *vals, fmi3Boolean *next_def, fmi3Float64 *next) {
    Model *m = c;
    model_calc(m);
    int changed = model_event(m);
    model_calc(m);
    *need = fmi3False; *term = model_terminate(m) ? fmi3True : fmi3False; *nom = fmi3False;
    *vals = changed ? fmi3True : fmi3False;
    *next_def = m->next_event_defined ? fmi3True : fmi3False;
    *next = m->next_event_time;
    return fmi3OK;
}

/* ---- Model Exchange ---- */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { ((Model *)c)->mode = M_CONTINUOUS; return fmi3OK; }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean nsp, fmi3Boolean *ev, fmi3Boolean *term) {
    Model *m = c;
    (void)nsp; *ev = model_step_event(m) ? fmi3True : fmi3False; *term = model_terminate(m) ? fmi3True : fmi3False;
    return fmi3OK;
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { ((Model *)c)->time = t; return fmi3OK; }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n) {
    Model *m = c;
    for (size_t k = 0; k < n && k < N_STATES; k++) m->r[state_vr[k]] = x[k];
    return fmi3OK;
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t n) {
    Model *m = c; model_calc(m);
    for (size_t k = 0; k < n && k < N_STATES; k++) dx[k] = m->r[der_vr[k]];
    return fmi3OK;
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t n) {
    Model *m = c; model_calc(m);
    double buf[N_INDICATORS > 0 ? N_INDICATORS : 1];
    model_indicators(m, buf);
    for (size_t k = 0; k < n && k < N_INDICATORS; k++) z[k] = buf[k];
    return fmi3OK;
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    Model *m = c;
    for (size_t k = 0; k < n && k < N_STATES; k++) x[k] = m->r[state_vr[k]];
    return fmi3OK;
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) {
    (void)c; for (size_t k = 0; k < n; k++) x[k] = 1.0; return fmi3OK;
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) { (void)c; *n = N_INDICATORS; return fmi3OK; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) { (void)c; *n = N_STATES; return fmi3OK; }

/* ---- Co-Simulation ---- */
fmi3Status fmi3EnterStepMode(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_prior, fmi3Boolean *event,
                      fmi3Boolean *term, fmi3Boolean *early, fmi3Float64 *last) {
    Model *m = c;
    (void)no_prior;
    *event = fmi3False; *term = fmi3False; *early = fmi3False; *last = t;
    if (!(h > 0.0) || fabs(t - m->time) > 1e-9 * (1.0 + fabs(t))) {
        log_msg(m, fmi3Error, "doStep: bad communication point or step");
        return fmi3Error;
    }
    double te = model_early_return_time(m);
    if (m->early_allowed && te > t && te < t + h) { h = te - t; *early = fmi3True; }
    if (cs_advance(m, t, h)) {        /* FMI 3.0, 4.2.1: terminateSimulation, lastSuccessfulTime where it asked */
        *term = fmi3True; *early = fmi3False; *last = m->time;
        return fmi3OK;
    }
    *last = m->time;
    model_discrete_step(m);
    model_calc(m);
    return fmi3OK;
}
