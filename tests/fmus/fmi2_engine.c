/* A minimal FMI 2.0 FMU (Model Exchange and Co-Simulation) around a small model, for the master's
 * tests. The model file (MODEL_FILE) defines N_REAL, N_INT, N_BOOL, N_STR, N_STATES, N_INDICATORS,
 * state_vr[], der_vr[], model_start, model_calc (derivatives and outputs from states and inputs),
 * model_indicators, model_event (Event Mode: returns 1 if states changed), model_discrete_step
 * (Co-Simulation: after each communication step) and model_strings; optionally model_terminate
 * (the model asks to end the simulation) and model_real_discrete (Reals of discrete variability).
 * Value references are per type (FMI 2.0, 2.2.7): Real vr k is r[k], Integer (and Enumeration) vr k
 * is i[k], ...
 * The calling sequence of Model Exchange is enforced where importers get it wrong: in
 * Continuous-Time Mode only continuous Real inputs may be set (FMI 2.0, 3.2.3: fmi2SetInteger /
 * fmi2SetBoolean are not allowed there, fmi2SetReal only for continuous variables); such a call
 * is refused with fmi2Error and a log message. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include "fmi2Functions.h"

#define MODEL_PART 1
#include MODEL_FILE
#undef MODEL_PART
#define MODEL_PART 2

typedef struct {
    double r[N_REAL > 0 ? N_REAL : 1];
    long long i[N_INT > 0 ? N_INT : 1];
    int b[N_BOOL > 0 ? N_BOOL : 1];
    double time;
    int next_event_defined;
    double next_event_time;
    int cs, mode, terminated;
    fmi2CallbackFunctions cb;
    char name[64];
} Model;
enum { M_INSTANTIATED, M_INIT, M_EVENT, M_CONTINUOUS, M_STEP };

#include MODEL_FILE

static void log_msg(Model *m, fmi2Status s, const char *msg) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, s, "log", "%s", msg);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean vis, fmi2Boolean log) {
    (void)guid; (void)res; (void)vis; (void)log;
    Model *m = calloc(1, sizeof(Model));
    if (!m) return NULL;
    m->cs = type == fmi2CoSimulation;
    m->mode = M_INSTANTIATED;
    if (cb) m->cb = *cb;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "");
    model_start(m);
    return m;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_def, fmi2Real tol, fmi2Real t0,
                               fmi2Boolean stop_def, fmi2Real stop) {
    (void)tol_def; (void)tol; (void)stop_def; (void)stop;
    ((Model *)c)->time = t0; return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { ((Model *)c)->mode = M_INIT; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = c; model_calc(m); m->mode = m->cs ? M_STEP : M_EVENT; return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    Model *m = c; model_start(m); m->mode = M_INSTANTIATED; m->terminated = 0; return fmi2OK;
}

#define GETSET(T, F, arr, N, conv, discrete)                                                       \
    fmi2Status fmi2Get##F(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v[]) {       \
        Model *m = c; model_calc(m);                                                               \
        for (size_t k = 0; k < n; k++) { if (vr[k] >= N) return fmi2Error; v[k] = (T)m->arr[vr[k]]; } \
        return fmi2OK; }                                                                           \
    fmi2Status fmi2Set##F(fmi2Component c, const fmi2ValueReference vr[], size_t n, const T v[]) { \
        Model *m = c;                                                                              \
        for (size_t k = 0; k < n; k++) {                                                           \
            if (vr[k] >= N) return fmi2Error;                                                      \
            if (m->mode == M_CONTINUOUS && discrete(vr[k])) {                                      \
                log_msg(m, fmi2Error, "fmi2Set" #F ": a discrete variable cannot be set in Continuous-Time Mode"); \
                return fmi2Error; }                                                                \
            m->arr[vr[k]] = conv(v[k]); }                                                          \
        return fmi2OK; }
#define ID(x) (x)
#define BOOL(x) ((x) != 0)
#define ALWAYS(vr) ((void)(vr), 1)
GETSET(fmi2Real, Real, r, N_REAL, ID, model_real_discrete)
GETSET(fmi2Integer, Integer, i, N_INT, ID, ALWAYS)
GETSET(fmi2Boolean, Boolean, b, N_BOOL, BOOL, ALWAYS)

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    for (size_t k = 0; k < n; k++) { if (vr[k] >= N_STR) return fmi2Error; v[k] = model_strings((Model *)c, vr[k]); }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}

/* ---- Model Exchange ---- */
fmi2Status fmi2EnterEventMode(fmi2Component c) { ((Model *)c)->mode = M_EVENT; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    Model *m = c;
    model_calc(m);
    int changed = model_event(m);
    model_calc(m);
    e->newDiscreteStatesNeeded = fmi2False;
    e->terminateSimulation = model_terminate(m) ? fmi2True : fmi2False;
    e->nominalsOfContinuousStatesChanged = fmi2False;
    e->valuesOfContinuousStatesChanged = changed ? fmi2True : fmi2False;
    e->nextEventTimeDefined = m->next_event_defined ? fmi2True : fmi2False;
    e->nextEventTime = m->next_event_time;
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { ((Model *)c)->mode = M_CONTINUOUS; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean nsp, fmi2Boolean *ev, fmi2Boolean *term) {
    Model *m = c;
    (void)nsp; *ev = model_step_event(m) ? fmi2True : fmi2False; *term = model_terminate(m) ? fmi2True : fmi2False;
    return fmi2OK;
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Model *)c)->time = t; return fmi2OK; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) {
    Model *m = c;
    for (size_t k = 0; k < n && k < N_STATES; k++) m->r[state_vr[k]] = x[k];
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n) {
    Model *m = c; model_calc(m);
    for (size_t k = 0; k < n && k < N_STATES; k++) dx[k] = m->r[der_vr[k]];
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n) {
    Model *m = c; model_calc(m);
    double buf[N_INDICATORS > 0 ? N_INDICATORS : 1];
    model_indicators(m, buf);
    for (size_t k = 0; k < n && k < N_INDICATORS; k++) z[k] = buf[k];
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    Model *m = c;
    for (size_t k = 0; k < n && k < N_STATES; k++) x[k] = m->r[state_vr[k]];
    return fmi2OK;
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) {
    (void)c; for (size_t k = 0; k < n; k++) x[k] = 1.0; return fmi2OK;
}

/* ---- Co-Simulation (cs_advance: common.h) ---- */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
    Model *m = c;
    (void)no_prior;
    if (!(h > 0.0) || fabs(t - m->time) > 1e-9 * (1.0 + fabs(t))) {
        log_msg(m, fmi2Error, "doStep: bad communication point or step");
        return fmi2Error;
    }
    if (m->terminated) {
        log_msg(m, fmi2Error, "doStep: the FMU has asked to terminate");
        return fmi2Error;
    }
    if (cs_advance(m, t, h)) {        /* FMI 2.0, 4.2.3: Discard, then fmi2Terminated and fmi2LastSuccessfulTime */
        m->terminated = 1;
        log_msg(m, fmi2Discard, "doStep: the model asks to terminate the simulation");
        return fmi2Discard;
    }
    model_discrete_step(m);
    model_calc(m);
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)c; (void)s; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    if (s != fmi2LastSuccessfulTime) return fmi2Error;
    *v = ((Model *)c)->time; return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)c; (void)s; (void)v; return fmi2Error; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    if (s != fmi2Terminated) return fmi2Error;
    *v = ((Model *)c)->terminated ? fmi2True : fmi2False; return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)c; (void)s; (void)v; return fmi2Error; }
