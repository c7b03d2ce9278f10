/* Stress/misuse driver for an FMI 2 CS FMU built by blindgrasp.fmu, meant to be
 * compiled together with the FMU sources under -fsanitize=address,undefined or
 * run under valgrind (see blindgrasp/bench/asan.py).  Exit code = number of failed checks. */

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model_config.h"

#define DIM(n) ((n) > 0 ? (n) : 1)
#define EXPECT(cond)                                                              \
    do {                                                                          \
        checks++;                                                                 \
        if (!(cond)) {                                                            \
            fprintf(stderr, "FAILED %s:%d: %s\n", __FILE__, __LINE__, #cond);     \
            failures++;                                                           \
        }                                                                         \
    } while (0)

static long checks, failures, n_alloc, n_free, n_log;

/* a formatting logger, as importers have: unescaped '%' in messages would show up here */
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String cat,
                   fmi2String message, ...) {
    char buf[2048];
    va_list ap;
    (void)env, (void)name, (void)status, (void)cat;
    va_start(ap, message);
    vsnprintf(buf, sizeof buf, message, ap);
    va_end(ap);
    n_log++;
}

static void *counting_calloc(size_t n, size_t size) {
    n_alloc++;
    return calloc(n, size);
}

static void counting_free(void *p) {
    n_free++;
    free(p);
}

static void misuse(fmi2Component c, int stepping) {
    fmi2ValueReference bad[] = {0, BG_NY + 1, 999, 1000, BG_VR_U + BG_NU, 4001, 0xffffffffu};
    fmi2ValueReference out = BG_VR_U, in = BG_VR_Y;
    fmi2Real v[8], nan = NAN, inf = INFINITY;
    fmi2Integer iv[1];
    fmi2FMUstate st = NULL;
    size_t k;
    for (k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        EXPECT(fmi2GetReal(c, &bad[k], 1, v) == fmi2Error);
        EXPECT(fmi2SetReal(c, &bad[k], 1, v) == fmi2Error);
    }
    EXPECT(fmi2SetReal(c, &in, 1, &nan) == fmi2Error);
    EXPECT(fmi2SetReal(c, &in, 1, &inf) == fmi2Error);
    EXPECT(fmi2SetReal(c, &out, 1, v) == fmi2Error); /* outputs are not settable */
    EXPECT(fmi2SetReal(c, NULL, 1, v) == fmi2Error);
    EXPECT(fmi2GetReal(c, &out, 1, NULL) == fmi2Error);
    EXPECT(fmi2GetReal(c, NULL, 0, NULL) == (stepping ? fmi2OK : fmi2Error));
    EXPECT(fmi2GetInteger(c, &in, 1, iv) == fmi2Error);
    EXPECT(fmi2SetString(c, NULL, 1, NULL) == fmi2Error);
    EXPECT(fmi2GetFMUstate(c, &st) == fmi2Error);
    EXPECT(fmi2GetDirectionalDerivative(c, &out, 1, &out, 1, v, v) == fmi2Error); /* knowns: inputs only */
    EXPECT(fmi2SetDebugLogging(c, fmi2True, 1, NULL) == fmi2Error);
    EXPECT(fmi2CancelStep(c) == fmi2Error);
    EXPECT(fmi2DoStep(c, 0.0, -1.0, fmi2True) == fmi2Error);
    if (stepping) {
        fmi2Real now = -1.0;
        EXPECT(fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &now) == fmi2OK && now > 0.0);
        EXPECT(fmi2DoStep(c, now, 0.0, fmi2True) == fmi2Error);         /* step size must be > 0 */
        EXPECT(fmi2DoStep(c, now - 0.01, 0.01, fmi2True) == fmi2Error); /* behind the FMU's time */
        EXPECT(fmi2DoStep(c, now + 0.01, 0.01, fmi2True) == fmi2Error); /* ahead of it */
    }
}

/* A second free and calls on a freed instance are undefined in FMI 2; this FMU
 * ignores / refuses them without touching the freed memory (valgrind: no invalid read). */
static void use_after_free(fmi2CallbackFunctions *cb) {
    fmi2ValueReference vr = BG_VR_U;
    fmi2Real v = 0.0;
    fmi2Component c = fmi2Instantiate("freed", fmi2CoSimulation, BG_TOKEN, "", cb, fmi2False, fmi2False);
    EXPECT(c != NULL);
    fmi2FreeInstance(c);
    fmi2FreeInstance(c);
    EXPECT(fmi2GetReal(c, &vr, 1, &v) == fmi2Error);
    EXPECT(fmi2DoStep(c, 0.0, 0.1, fmi2True) == fmi2Error);
    EXPECT(fmi2Terminate(c) == fmi2Error);
}

int main(int argc, char **argv) {
    long cycles = argc > 1 ? atol(argv[1]) : 10000, i;
    fmi2CallbackFunctions cb = {logger, counting_calloc, counting_free, NULL, NULL};
    fmi2ValueReference vy[DIM(BG_NY)], vu[DIM(BG_NU)], vp[DIM(BG_NP)];
    fmi2Real y[DIM(BG_NY)], u[DIM(BG_NU)], p[DIM(BG_NP)];
    char long_name[5000];
    size_t k;
    for (k = 0; k < BG_NY; k++) vy[k] = (fmi2ValueReference)(BG_VR_Y + k);
    for (k = 0; k < BG_NU; k++) vu[k] = (fmi2ValueReference)(BG_VR_U + k);
    for (k = 0; k < BG_NP; k++) vp[k] = (fmi2ValueReference)(BG_VR_P + k);
    memset(long_name, 'n', sizeof long_name - 1);
    long_name[sizeof long_name - 1] = '\0';

    /* no instance at all */
    EXPECT(fmi2GetReal(NULL, vu, 1, u) == fmi2Error);
    EXPECT(fmi2SetReal(NULL, vy, 1, y) == fmi2Error);
    EXPECT(fmi2DoStep(NULL, 0.0, 0.1, fmi2True) == fmi2Error);
    EXPECT(fmi2Terminate(NULL) == fmi2Error);
    fmi2FreeInstance(NULL);
    EXPECT(fmi2Instantiate("x", fmi2CoSimulation, BG_TOKEN, "", NULL, 0, 0) == NULL);
    EXPECT(fmi2Instantiate("x", fmi2CoSimulation, "{bad}", "", &cb, 0, 0) == NULL);
    EXPECT(fmi2Instantiate("x", fmi2ModelExchange, BG_TOKEN, "", &cb, 0, 0) == NULL);
    EXPECT(fmi2Instantiate(NULL, fmi2CoSimulation, BG_TOKEN, "", &cb, 0, 0) == NULL);

    for (i = 0; i < cycles; i++) {
        int debug = (i % 97 == 0);
        fmi2Component c = fmi2Instantiate(i % 1000 == 0 ? long_name : "cycle", fmi2CoSimulation, BG_TOKEN,
                                          "file:///nowhere", &cb, fmi2False, debug);
        EXPECT(c != NULL);
        if (!c) continue;
        if (i % 100 == 0) {
            EXPECT(fmi2DoStep(c, 0.0, 0.1, fmi2True) == fmi2Error); /* before initialisation */
            EXPECT(fmi2GetReal(c, vu, BG_NU, u) == fmi2Error);
            misuse(c, 0);
        }
        EXPECT(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, 10.0) == fmi2OK);
        EXPECT(fmi2EnterInitializationMode(c) == fmi2OK);
        for (k = 0; k < BG_NY; k++) y[k] = sin(0.001 * (double)i + (double)k);
        EXPECT(fmi2SetReal(c, vy, BG_NY, y) == fmi2OK);
        EXPECT(fmi2ExitInitializationMode(c) == fmi2OK);
        for (k = 0; k < 3; k++) {
            y[0] += 0.01;
            EXPECT(fmi2SetReal(c, vy, BG_NY, y) == fmi2OK);
            EXPECT(fmi2DoStep(c, 0.01 * (double)k, 0.01, fmi2True) == fmi2OK);
            EXPECT(fmi2GetReal(c, vu, BG_NU, u) == fmi2OK);
        }
        for (k = 0; k < BG_NP; k++) p[k] = 1.0 + (double)k;
        EXPECT(fmi2SetReal(c, vp, BG_NP, p) == fmi2OK);
        if (i % 100 == 50) misuse(c, 1);
        EXPECT(fmi2Terminate(c) == fmi2OK);
        EXPECT(fmi2GetReal(c, vu, BG_NU, u) == fmi2OK);
        if (i % 10 == 0) {
            EXPECT(fmi2Reset(c) == fmi2OK);
            EXPECT(fmi2EnterInitializationMode(c) == fmi2OK);
        }
        fmi2FreeInstance(c);
    }
    use_after_free(&cb);
    EXPECT(n_alloc == n_free);
    printf("fmi2: %ld cycles, %ld checks, %ld failed, %ld allocations, %ld frees, %ld log messages\n", cycles,
           checks, failures, n_alloc, n_free, n_log);
    return failures > 100 ? 100 : (int)failures;
}
