/* FMI 3.0 entry points shared by fmi3_cs.c and fmi3_plant.c, identical for both FMUs: logging,
 * mode changes, Float64 get/set, the types, clocks and capabilities declared absent.
 * #included after the core (model_core.inc or plant_core.inc), which provides bg_instance and the
 * checked bg_* helpers (bg_create(host, name, logging_on, model_exchange) among them); each wrapper
 * defines the rest (fmi3InstantiateModelExchange, terminate, event mode, Model Exchange,
 * stepping, ...), so that together they define every function of fmi3Functions.h. */

#define INST ((bg_instance *)instance)
#define CHECK() \
    if (!bg_valid(instance)) return fmi3Error
#define VR const fmi3ValueReference

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    CHECK();
    return (fmi3Status)bg_set_logging(INST, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

/* ---- instantiation ---- */

static fmi3Instance bg_refuse(fmi3InstanceEnvironment env, fmi3LogMessageCallback log, const char *msg) {
    if (log) log(env, fmi3Error, "logStatusError", msg);
    return NULL;
}

/* fmi3Instantiate<fn>'s checks, in this order: the interface (refused: why it is refused, NULL
 * where it is not), instanceName, the instantiation token, eventModeUsed. 1 with *host filled
 * where the instance may be created, else 0 after logging "<fn>: why" through logMessage. */
static int bg_instantiate_ok(struct bg_host *host, const char *fn, fmi3String instanceName,
                             fmi3String instantiationToken, fmi3Boolean eventModeUsed, const char *refused,
                             fmi3InstanceEnvironment instanceEnvironment, fmi3LogMessageCallback logMessage) {
    const char *why = NULL;
    char msg[512];
    if (refused)
        why = refused;
    else if (!instanceName || !*instanceName)
        why = "empty instanceName";
    else if (!instantiationToken || strcmp(instantiationToken, BG_TOKEN) != 0)
        why = "instantiationToken does not match " BG_TOKEN;
    else if (eventModeUsed)
        why = "eventModeUsed requested but hasEventMode=false";
    if (why) {
        snprintf(msg, sizeof msg, "%s: %s", fn, why);
        bg_refuse(instanceEnvironment, logMessage, msg);
        return 0;
    }
    host->log = logMessage;
    host->env = instanceEnvironment;
    return 1;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    struct bg_host host;
    /* never returns early and has no intermediate variables: these are harmless to ignore */
    (void)resourcePath, (void)visible, (void)earlyReturnAllowed, (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables, (void)intermediateUpdate;
#if !defined(BG_HAS_CS) || BG_HAS_CS /* a plant may be Model Exchange only */
    const char *refused = NULL;
#else
    const char *refused = "this " BG_MODEL_IDENTIFIER " FMU was built for Model Exchange only";
#endif
    if (!bg_instantiate_ok(&host, "fmi3InstantiateCoSimulation", instanceName, instantiationToken, eventModeUsed,
                           refused, instanceEnvironment, logMessage))
        return NULL;
    return bg_create(&host, instanceName, loggingOn, 0);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    return bg_refuse(instanceEnvironment, logMessage,
                     "fmi3InstantiateScheduledExecution: " BG_MODEL_IDENTIFIER " supports Co-Simulation only");
}

void fmi3FreeInstance(fmi3Instance instance) { bg_free_instance(instance); }

/* ---- modes ---- */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined, (void)tolerance; /* static law; the plant's inner step is a parameter */
    CHECK();
    if (!bg_allowed(INST, BG_INSTANTIATED, "fmi3EnterInitializationMode")) return fmi3Error;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        bg_log(INST, BG_ERROR, 0, "fmi3EnterInitializationMode: invalid startTime %g / stopTime %g", startTime,
               stopTime);
        return fmi3Error;
    }
    INST->time = startTime;
    INST->state = BG_INIT_MODE;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    CHECK();
    return (fmi3Status)bg_exit_init(INST, "fmi3ExitInitializationMode");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    CHECK();
    bg_set_start_values(INST);
    return fmi3OK;
}

/* ---- values ---- */

static int bg_sizes_match(const bg_instance *inst, const char *fn, size_t nvr, size_t nValues) {
    if (nvr == nValues) return 1; /* all variables are scalars */
    bg_log(inst, BG_ERROR, 0, "%s: nValues = %lu but nValueReferences = %lu (all variables are scalars)", fn,
           (unsigned long)nValues, (unsigned long)nvr);
    return 0;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    CHECK();
    if (!bg_sizes_match(INST, "fmi3GetFloat64", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)bg_get(INST, "fmi3GetFloat64", valueReferences, nValueReferences, values,
                              BG_GETTABLE | BG_INSTANTIATED); /* start values before initialisation */
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    CHECK();
    if (!bg_sizes_match(INST, "fmi3SetFloat64", nValueReferences, nValues)) return fmi3Error;
    return (fmi3Status)bg_set(INST, "fmi3SetFloat64", valueReferences, nValueReferences, values);
}

#define NO_SUCH_TYPE(F, T, MASK, CONST)                                                                 \
    fmi3Status F(fmi3Instance instance, VR valueReferences[], size_t nValueReferences, CONST T values[], \
                 size_t nValues) {                                                                      \
        (void)nValues;                                                                                  \
        CHECK();                                                                                        \
        return (fmi3Status)bg_no_such_type(INST, #F, valueReferences, nValueReferences, values, MASK);  \
    }

#define GET_SET(NAME, T)                                       \
    NO_SUCH_TYPE(fmi3Get##NAME, T, BG_GETTABLE, )              \
    NO_SUCH_TYPE(fmi3Set##NAME, T, BG_SETTABLE, const)

GET_SET(Float32, fmi3Float32)
GET_SET(Int8, fmi3Int8)
GET_SET(UInt8, fmi3UInt8)
GET_SET(Int16, fmi3Int16)
GET_SET(UInt16, fmi3UInt16)
GET_SET(Int32, fmi3Int32)
GET_SET(UInt32, fmi3UInt32)
GET_SET(Int64, fmi3Int64)
GET_SET(UInt64, fmi3UInt64)
GET_SET(Boolean, fmi3Boolean)
GET_SET(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, VR valueReferences[], size_t nValueReferences, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)nValues;
    CHECK();
    return (fmi3Status)bg_no_such_type(INST, "fmi3GetBinary", valueReferences, nValueReferences, values,
                                       BG_GETTABLE);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)nValues;
    CHECK();
    return (fmi3Status)bg_no_such_type(INST, "fmi3SetBinary", valueReferences, nValueReferences, values,
                                       BG_SETTABLE);
}

fmi3Status fmi3GetClock(fmi3Instance instance, VR valueReferences[], size_t nValueReferences, fmi3Clock values[]) {
    CHECK();
    return (fmi3Status)bg_no_such_type(INST, "fmi3GetClock", valueReferences, nValueReferences, values,
                                       BG_ANY_STATE);
}

fmi3Status fmi3SetClock(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    CHECK();
    return (fmi3Status)bg_no_such_type(INST, "fmi3SetClock", valueReferences, nValueReferences, values,
                                       BG_ANY_STATE);
}

/* ---- capabilities declared false in modelDescription.xml ---- */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    return (fmi3Status)bg_unsupported(instance, "fmi3GetNumberOfVariableDependencies",
                                      "providesPerElementDependencies=false; see ModelStructure");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    return (fmi3Status)bg_unsupported(instance, "fmi3GetVariableDependencies",
                                      "providesPerElementDependencies=false; see ModelStructure");
}

#define NO_STATE "canGetAndSetFMUState=false"
#define NO_SERIAL "canSerializeFMUState=false"

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    (void)FMUState;
    return (fmi3Status)bg_unsupported(instance, "fmi3GetFMUState", NO_STATE);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    (void)FMUState;
    return (fmi3Status)bg_unsupported(instance, "fmi3SetFMUState", NO_STATE);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    (void)FMUState;
    return (fmi3Status)bg_unsupported(instance, "fmi3FreeFMUState", NO_STATE);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    (void)FMUState, (void)size;
    return (fmi3Status)bg_unsupported(instance, "fmi3SerializedFMUStateSize", NO_SERIAL);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    (void)FMUState, (void)serializedState, (void)size;
    return (fmi3Status)bg_unsupported(instance, "fmi3SerializeFMUState", NO_SERIAL);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    (void)serializedState, (void)size, (void)FMUState;
    return (fmi3Status)bg_unsupported(instance, "fmi3DeserializeFMUState", NO_SERIAL);
}

#define NO_DERIVATIVE(F, WHY)                                                                           \
    fmi3Status F(fmi3Instance instance, VR unknowns[], size_t nUnknowns, VR knowns[], size_t nKnowns,    \
                 const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) { \
        (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;          \
        (void)sensitivity, (void)nSensitivity;                                                          \
        return (fmi3Status)bg_unsupported(instance, #F, WHY);                                           \
    }

NO_DERIVATIVE(fmi3GetAdjointDerivative, "providesAdjointDerivatives=false")

/* the core's bg_directional (the controller: du/dy; the plant: its states', derivatives' and outputs');
 * FMI 3 passes the array lengths, one value per scalar variable */
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, VR unknowns[], size_t nUnknowns, VR knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    if (!bg_valid(instance)) return fmi3Error;
    if (nSeed != nKnowns || nSensitivity != nUnknowns) {
        bg_log(INST, BG_ERROR, 0, "fmi3GetDirectionalDerivative: nSeed %lu / nSensitivity %lu must equal nKnowns %lu"
               " / nUnknowns %lu (scalar variables)", (unsigned long)nSeed, (unsigned long)nSensitivity,
               (unsigned long)nKnowns, (unsigned long)nUnknowns);
        return fmi3Error;
    }
    return (fmi3Status)bg_directional(INST, "fmi3GetDirectionalDerivative", unknowns, nUnknowns, knowns, nKnowns,
                                      seed, sensitivity);
}

#define NO_MODE(F, WHY) \
    fmi3Status F(fmi3Instance instance) { return (fmi3Status)bg_unsupported(instance, #F, WHY); }

NO_MODE(fmi3EnterConfigurationMode, "no structural parameters")
NO_MODE(fmi3ExitConfigurationMode, "no structural parameters")
NO_MODE(fmi3EvaluateDiscreteStates, "hasEventMode=false")
NO_MODE(fmi3EnterStepMode, "Step Mode follows Initialization Mode directly: hasEventMode=false")

/* ---- clocks: this FMU has none ---- */

#define NO_CLOCKS "the FMU has no clocks"

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences, (void)nValueReferences, (void)intervals, (void)qualifiers;
    return (fmi3Status)bg_unsupported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions, (void)qualifiers;
    return (fmi3Status)bg_unsupported(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                               fmi3Float64 shifts[]) {
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    return (fmi3Status)bg_unsupported(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return (fmi3Status)bg_unsupported(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                                  const fmi3Float64 intervals[]) {
    (void)valueReferences, (void)nValueReferences, (void)intervals;
    return (fmi3Status)bg_unsupported(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return (fmi3Status)bg_unsupported(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                               const fmi3Float64 shifts[]) {
    (void)valueReferences, (void)nValueReferences, (void)shifts;
    return (fmi3Status)bg_unsupported(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)valueReferences, (void)nValueReferences, (void)counters, (void)resolutions;
    return (fmi3Status)bg_unsupported(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

/* ---- Co-Simulation ---- */

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, VR valueReferences[], size_t nValueReferences,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)valueReferences, (void)nValueReferences, (void)orders, (void)values, (void)nValues;
    return (fmi3Status)bg_unsupported(instance, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder=0");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    bg_status st;
    (void)noSetFMUStatePriorToCurrentPoint;
    CHECK();
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime) {
        bg_log(INST, BG_ERROR, 0, "fmi3DoStep: NULL output argument");
        return fmi3Error;
    }
#if !defined(BG_HAS_CS) || BG_HAS_CS /* a plant may be Model Exchange only */
    st = bg_do_step(INST, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
#else
    (void)currentCommunicationPoint, (void)communicationStepSize;
    st = (bg_status)bg_unsupported(instance, "fmi3DoStep", "Model Exchange only");
#endif
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = INST->time;
    return (fmi3Status)st;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    return (fmi3Status)bg_unsupported(instance, "fmi3ActivateModelPartition", "Co-Simulation only");
}
