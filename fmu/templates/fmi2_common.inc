/* FMI 2.0 entry points shared by fmi2_cs.c and fmi2_plant.c, identical for both FMUs: logging,
 * mode changes, Real get/set, the types and capabilities declared absent, status queries.
 * #included after the core (model_core.inc or plant_core.inc), which provides bg_instance and the
 * checked bg_* helpers; each wrapper defines the rest (instantiation, terminate, stepping, ...). */

#define INST ((bg_instance *)c)
#define CHECK(c) \
    if (!bg_valid(c)) return fmi2Error

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    CHECK(c);
    return (fmi2Status)bg_set_logging(INST, "fmi2SetDebugLogging", loggingOn, nCategories, categories);
}

/* fmi2Instantiate's checks, in this order: the memory callbacks, instanceName, the interface
 * (type_refused: why fmuType is refused, NULL where it is not), the GUID. 1 with *host filled
 * where the instance may be created, else 0 after logging why through the importer's logger. */
static int bg_instantiate_ok(struct bg_host *host, fmi2String instanceName, fmi2String fmuGUID,
                             const fmi2CallbackFunctions *functions, const char *type_refused) {
    const char *why = NULL;
    if (!functions) return 0;
    host->cb = *functions;
    if (!functions->allocateMemory || !functions->freeMemory)
        why = "fmi2Instantiate: allocateMemory and freeMemory callbacks are required";
    else if (!instanceName || !*instanceName)
        why = "fmi2Instantiate: empty instanceName";
    else if (type_refused)
        why = type_refused;
    else if (!fmuGUID || strcmp(fmuGUID, BG_TOKEN) != 0)
        why = "fmi2Instantiate: GUID does not match " BG_TOKEN " (wrong modelDescription.xml?)";
    if (why) bg_host_log(host, instanceName ? instanceName : "?", fmi2Error, "logStatusError", why);
    return why == NULL;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) { bg_free_instance(c); }

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; /* a static law has nothing to integrate; the plant's inner step is a parameter */
    (void)tolerance;
    CHECK(c);
    if (!bg_allowed(INST, BG_INSTANTIATED, "fmi2SetupExperiment")) return fmi2Error;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        bg_log(INST, BG_ERROR, 0, "fmi2SetupExperiment: invalid startTime %g / stopTime %g", startTime, stopTime);
        return fmi2Error;
    }
    INST->time = startTime;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CHECK(c);
    if (!bg_allowed(INST, BG_INSTANTIATED, "fmi2EnterInitializationMode")) return fmi2Error;
    INST->state = BG_INIT_MODE;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CHECK(c);
    return (fmi2Status)bg_exit_init(INST, "fmi2ExitInitializationMode");
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    CHECK(c);
    bg_set_start_values(INST);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    CHECK(c);
    return (fmi2Status)bg_get(INST, "fmi2GetReal", vr, nvr, value, BG_GETTABLE);
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    CHECK(c);
    return (fmi2Status)bg_set(INST, "fmi2SetReal", vr, nvr, value);
}

#define NO_SUCH_TYPE(F, T, MASK, CONST)                                                              \
    FMI2_Export fmi2Status F(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, CONST T value[]) { \
        CHECK(c);                                                                                    \
        return (fmi2Status)bg_no_such_type(INST, #F, vr, nvr, value, MASK);                          \
    }

NO_SUCH_TYPE(fmi2GetInteger, fmi2Integer, BG_GETTABLE, )
NO_SUCH_TYPE(fmi2GetBoolean, fmi2Boolean, BG_GETTABLE, )
NO_SUCH_TYPE(fmi2GetString, fmi2String, BG_GETTABLE, )
NO_SUCH_TYPE(fmi2SetInteger, fmi2Integer, BG_SETTABLE, const)
NO_SUCH_TYPE(fmi2SetBoolean, fmi2Boolean, BG_SETTABLE, const)
NO_SUCH_TYPE(fmi2SetString, fmi2String, BG_SETTABLE, const)

/* ---- capabilities declared false in modelDescription.xml ---- */

#define NO_STATE "canGetAndSetFMUstate=false"

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return (fmi2Status)bg_unsupported(c, "fmi2GetFMUstate", NO_STATE);
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return (fmi2Status)bg_unsupported(c, "fmi2SetFMUstate", NO_STATE);
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return (fmi2Status)bg_unsupported(c, "fmi2FreeFMUstate", NO_STATE);
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s;
    (void)size;
    return (fmi2Status)bg_unsupported(c, "fmi2SerializedFMUstateSize", "canSerializeFMUstate=false");
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size) {
    (void)s;
    (void)bytes;
    (void)size;
    return (fmi2Status)bg_unsupported(c, "fmi2SerializeFMUstate", "canSerializeFMUstate=false");
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *s) {
    (void)bytes;
    (void)size;
    (void)s;
    return (fmi2Status)bg_unsupported(c, "fmi2DeSerializeFMUstate", "canSerializeFMUstate=false");
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return (fmi2Status)bg_unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs=false");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return (fmi2Status)bg_unsupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=0");
}

/* ---- stepping ---- */

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK(c);
#if !defined(BG_HAS_CS) || BG_HAS_CS /* a plant may be Model Exchange only */
    return (fmi2Status)bg_do_step(INST, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
#else
    (void)currentCommunicationPoint, (void)communicationStepSize;
    return (fmi2Status)bg_unsupported(c, "fmi2DoStep", "Model Exchange only");
#endif
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    return (fmi2Status)bg_unsupported(c, "fmi2CancelStep", "fmi2DoStep never runs asynchronously");
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s, (void)value;
    return (fmi2Status)bg_unsupported(c, "fmi2GetStatus", "fmi2DoStep never returns fmi2Pending");
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    CHECK(c);
    if (s != fmi2LastSuccessfulTime || !value) {
        bg_log(INST, BG_ERROR, 0, "fmi2GetRealStatus: only fmi2LastSuccessfulTime with a non-NULL value");
        return fmi2Error;
    }
    *value = INST->time;
    return fmi2OK;
}

/* the core's bg_directional (the controller: du/dy; the plant: its states', derivatives' and outputs') */
FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown[],
                                                    size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    if (!bg_valid(c)) return fmi2Error;
    return (fmi2Status)bg_directional(INST, "fmi2GetDirectionalDerivative", vUnknown, nUnknown, vKnown, nKnown,
                                      dvKnown, dvUnknown);
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s, (void)value;
    return (fmi2Status)bg_unsupported(c, "fmi2GetIntegerStatus", "no integer status is defined");
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    CHECK(c);
    if (s != fmi2Terminated || !value) {
        bg_log(INST, BG_ERROR, 0, "fmi2GetBooleanStatus: only fmi2Terminated with a non-NULL value");
        return fmi2Error;
    }
    *value = fmi2False; /* the FMU never asks to stop the simulation */
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s, (void)value;
    return (fmi2Status)bg_unsupported(c, "fmi2GetStringStatus", "fmi2DoStep never returns fmi2Pending");
}
