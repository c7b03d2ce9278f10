/* Stress/misuse driver for an FMI 3 CS FMU built by blindgrasp.fmu, meant to be
 * compiled together with the FMU sources under -fsanitize=address,undefined or
 * run under valgrind (see blindgrasp/bench/asan.py).  Exit code = number of failed checks. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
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

static long checks, failures, n_log;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String cat, fmi3String message) {
    (void)env, (void)status, (void)cat;
    n_log += (long)(strlen(message) > 0);
}

static fmi3Instance make(const char *name, int debug) {
    return fmi3InstantiateCoSimulation(name, BG_TOKEN, NULL, fmi3False, debug ? fmi3True : fmi3False, fmi3False,
                                       fmi3False, NULL, 0, NULL, logger, NULL);
}

static void misuse(fmi3Instance c, int stepping) {
    fmi3ValueReference bad[] = {BG_NY + 1, 999, 1000, BG_VR_U + BG_NU, 4001, 0xffffffffu};
    fmi3ValueReference out = BG_VR_U, in = BG_VR_Y, t = 0;
    fmi3Float64 v[8], nan = NAN, inf = -INFINITY;
    fmi3Int32 iv[1];
    fmi3Boolean b[1];
    fmi3FMUState st = NULL;
    size_t k, nd = 0;
    for (k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        EXPECT(fmi3GetFloat64(c, &bad[k], 1, v, 1) == fmi3Error);
        EXPECT(fmi3SetFloat64(c, &bad[k], 1, v, 1) == fmi3Error);
    }
    EXPECT(fmi3SetFloat64(c, &in, 1, &nan, 1) == fmi3Error);
    EXPECT(fmi3SetFloat64(c, &in, 1, &inf, 1) == fmi3Error);
    EXPECT(fmi3SetFloat64(c, &out, 1, v, 1) == fmi3Error);
    EXPECT(fmi3SetFloat64(c, &t, 1, v, 1) == fmi3Error); /* time is not settable */
    EXPECT(fmi3SetFloat64(c, NULL, 1, v, 1) == fmi3Error);
    EXPECT(fmi3GetFloat64(c, &out, 1, NULL, 1) == fmi3Error);
    EXPECT(fmi3GetFloat64(c, &out, 1, v, 8) == fmi3Error);
    EXPECT(fmi3GetFloat64(c, NULL, 0, NULL, 0) == fmi3OK); /* readable from Instantiated on */
    EXPECT(fmi3GetInt32(c, &in, 1, iv, 1) == fmi3Error);
    EXPECT(fmi3SetBoolean(c, &in, 1, b, 1) == fmi3Error);
    EXPECT(fmi3GetBinary(c, &in, 1, NULL, NULL, 1) == fmi3Error);
    EXPECT(fmi3GetClock(c, &in, 1, b) == fmi3Error);
    EXPECT(fmi3GetFMUState(c, &st) == fmi3Error);
    EXPECT(fmi3GetNumberOfVariableDependencies(c, out, &nd) == fmi3Error);
    EXPECT(fmi3GetDirectionalDerivative(c, &out, 1, &out, 1, v, 1, v, 1) == fmi3Error); /* knowns: inputs only */
    EXPECT(fmi3EnterEventMode(c) == fmi3Error);
    EXPECT(fmi3EnterStepMode(c) == fmi3Error);
    EXPECT(fmi3UpdateDiscreteStates(c, b, b, b, b, b, v) == fmi3Error);
    EXPECT(fmi3SetDebugLogging(c, fmi3True, 1, NULL) == fmi3Error);
    if (stepping) {
        fmi3Float64 now = -1.0, last = 0.0;
        fmi3Boolean ev, term, early;
        EXPECT(fmi3GetFloat64(c, &t, 1, &now, 1) == fmi3OK && now > 0.0);
        EXPECT(fmi3DoStep(c, now, 0.0, fmi3True, &ev, &term, &early, &last) == fmi3Error); /* h must be > 0 */
        EXPECT(fmi3DoStep(c, now - 0.01, 0.01, fmi3True, &ev, &term, &early, &last) == fmi3Error); /* behind */
        EXPECT(fmi3DoStep(c, now + 0.01, 0.01, fmi3True, &ev, &term, &early, &last) == fmi3Error); /* ahead */
    }
}

/* A second free and calls on a freed instance are undefined in FMI 3; this FMU
 * ignores / refuses them without touching the freed memory (valgrind: no invalid read). */
static void use_after_free(void) {
    fmi3ValueReference vr = BG_VR_U;
    fmi3Float64 v = 0.0, last = 0.0;
    fmi3Boolean ev, term, early;
    fmi3Instance c = make("freed", 0);
    EXPECT(c != NULL);
    fmi3FreeInstance(c);
    fmi3FreeInstance(c);
    EXPECT(fmi3GetFloat64(c, &vr, 1, &v, 1) == fmi3Error);
    EXPECT(fmi3DoStep(c, 0.0, 0.1, fmi3True, &ev, &term, &early, &last) == fmi3Error);
    EXPECT(fmi3Terminate(c) == fmi3Error);
}

int main(int argc, char **argv) {
    long cycles = argc > 1 ? atol(argv[1]) : 10000, i;
    fmi3ValueReference vy[DIM(BG_NY)], vu[DIM(BG_NU)], vp[DIM(BG_NP)];
    fmi3Float64 y[DIM(BG_NY)], u[DIM(BG_NU)], p[DIM(BG_NP)], last = 0.0;
    fmi3Boolean ev = fmi3False, term = fmi3False, early = fmi3False;
    fmi3String cats[] = {"logCalls", "logStatusWarning"};
    char long_name[5000];
    size_t k;
    for (k = 0; k < BG_NY; k++) vy[k] = (fmi3ValueReference)(BG_VR_Y + k);
    for (k = 0; k < BG_NU; k++) vu[k] = (fmi3ValueReference)(BG_VR_U + k);
    for (k = 0; k < BG_NP; k++) vp[k] = (fmi3ValueReference)(BG_VR_P + k);
    memset(long_name, 'n', sizeof long_name - 1);
    long_name[sizeof long_name - 1] = '\0';

    EXPECT(fmi3GetFloat64(NULL, vu, 1, u, 1) == fmi3Error);
    EXPECT(fmi3SetFloat64(NULL, vy, 1, y, 1) == fmi3Error);
    EXPECT(fmi3DoStep(NULL, 0.0, 0.1, fmi3True, &ev, &term, &early, &last) == fmi3Error);
    EXPECT(fmi3Terminate(NULL) == fmi3Error);
    fmi3FreeInstance(NULL);
    EXPECT(fmi3InstantiateCoSimulation("x", "{bad}", NULL, 0, 0, 0, 0, NULL, 0, NULL, logger, NULL) == NULL);
    EXPECT(fmi3InstantiateCoSimulation("x", BG_TOKEN, NULL, 0, 0, 1, 0, NULL, 0, NULL, NULL, NULL) == NULL);
    EXPECT(fmi3InstantiateModelExchange("x", BG_TOKEN, NULL, 0, 0, NULL, logger) == NULL);
    EXPECT(fmi3InstantiateScheduledExecution("x", BG_TOKEN, NULL, 0, 0, NULL, NULL, NULL, NULL, NULL) == NULL);

    for (i = 0; i < cycles; i++) {
        fmi3Instance c = make(i % 1000 == 0 ? long_name : "cycle", i % 97 == 0);
        EXPECT(c != NULL);
        if (!c) continue;
        if (i % 100 == 0) {
            EXPECT(fmi3DoStep(c, 0.0, 0.1, fmi3True, &ev, &term, &early, &last) == fmi3Error);
            EXPECT(fmi3GetFloat64(c, vu, BG_NU, u, BG_NU) == fmi3Error); /* outputs have no start value */
            EXPECT(fmi3GetFloat64(c, vy, BG_NY, y, BG_NY) == fmi3OK);    /* inputs have one */
            EXPECT(BG_NY == 0 || memcmp(y, bg_y_start, BG_NY * sizeof y[0]) == 0);
            EXPECT(fmi3SetDebugLogging(c, fmi3True, 2, cats) == fmi3OK);
            misuse(c, 0);
        }
        EXPECT(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3True, 10.0) == fmi3OK);
        for (k = 0; k < BG_NY; k++) y[k] = sin(0.001 * (double)i + (double)k);
        EXPECT(fmi3SetFloat64(c, vy, BG_NY, y, BG_NY) == fmi3OK);
        EXPECT(fmi3ExitInitializationMode(c) == fmi3OK);
        for (k = 0; k < 3; k++) {
            y[0] += 0.01;
            EXPECT(fmi3SetFloat64(c, vy, BG_NY, y, BG_NY) == fmi3OK);
            EXPECT(fmi3DoStep(c, 0.01 * (double)k, 0.01, fmi3True, &ev, &term, &early, &last) == fmi3OK);
            EXPECT(fmi3GetFloat64(c, vu, BG_NU, u, BG_NU) == fmi3OK);
        }
        for (k = 0; k < BG_NP; k++) p[k] = 1.0 + (double)k;
        EXPECT(fmi3SetFloat64(c, vp, BG_NP, p, BG_NP) == fmi3OK);
        if (i % 100 == 50) misuse(c, 1);
        EXPECT(fmi3Terminate(c) == fmi3OK);
        EXPECT(fmi3GetFloat64(c, vu, BG_NU, u, BG_NU) == fmi3OK);
        if (i % 10 == 0) EXPECT(fmi3Reset(c) == fmi3OK);
        fmi3FreeInstance(c);
    }
    use_after_free();
    printf("fmi3: %ld cycles, %ld checks, %ld failed, %ld log messages\n", cycles, checks, failures, n_log);
    return failures > 100 ? 100 : (int)failures;
}
