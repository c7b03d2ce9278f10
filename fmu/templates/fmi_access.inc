/* The checked get/set over value references of the blindgrasp FMUs, shared by model_core.inc and
 * plant_core.inc. #included by each core after its bg_decode, bg_name, bg_slot, bg_writable_in
 * and bg_evaluate, and after it defined what sets its groups apart:
 *   BG_COMPUTED(g)     g has no start value: readable from Initialization Mode on
 *   BG_NEEDS_EVAL(g)   reading g needs the model evaluated at the current values
 *   BG_POSITIVE(g)     a value of g must be > 0 (besides finite)
 *   BG_ACCESSED(inst)  what follows a valid access (before the evaluation of a get)
 * Not a translation unit of its own. */

/* Values with a start value are readable wherever `readable` says; those of computed
 * variables (BG_COMPUTED) only once the FMU is initialising. FMI 3 (2.3.2, state
 * Instantiated) lets the importer read start values before initialisation; FMI 2 has
 * no get in state instantiated. */
static bg_status bg_get(bg_instance *inst, const char *fn, const unsigned vr[], size_t nvr, double value[],
                        int readable) {
    size_t k, i;
    bg_group g;
    int need_eval = 0;
    if (!bg_allowed(inst, readable, fn) || !bg_arrays_ok(inst, fn, nvr, vr, value)) return BG_ERROR;
    for (k = 0; k < nvr; k++) {
        if (!bg_decode(vr[k], &g, &i)) {
            bg_log(inst, BG_ERROR, 0, "%s: unknown value reference %u", fn, vr[k]);
            return BG_ERROR;
        }
        if (!(inst->state & BG_GETTABLE) && BG_COMPUTED(g)) {
            bg_log(inst, BG_ERROR, 0,
                   "%s: '%s' (vr %u) has no start value: it is computed from Initialization Mode on", fn,
                   bg_name(g, i), vr[k]);
            return BG_ERROR;
        }
        need_eval |= BG_NEEDS_EVAL(g);
    }
    BG_ACCESSED(inst);
    if (need_eval && bg_evaluate(inst, fn) != BG_OK) return BG_ERROR;
    for (k = 0; k < nvr; k++) {
        bg_decode(vr[k], &g, &i);
        value[k] = *bg_slot(inst, g, i);
    }
    return BG_OK;
}

static bg_status bg_set(bg_instance *inst, const char *fn, const unsigned vr[], size_t nvr, const double value[]) {
    size_t k, i;
    bg_group g;
    if (!bg_allowed(inst, BG_SETTABLE, fn) || !bg_arrays_ok(inst, fn, nvr, vr, value)) return BG_ERROR;
    /* validate everything first: a rejected call must not apply a partial update */
    for (k = 0; k < nvr; k++) {
        if (!bg_decode(vr[k], &g, &i)) {
            bg_log(inst, BG_ERROR, 0, "%s: unknown value reference %u", fn, vr[k]);
            return BG_ERROR;
        }
        if (!(bg_writable_in(g) & (int)inst->state)) {
            bg_log(inst, BG_ERROR, 0, "%s: variable '%s' (vr %u) cannot be set %s", fn, bg_name(g, i), vr[k],
                   bg_writable_in(g) ? "in this state" : "(it is computed by the FMU)");
            return BG_ERROR;
        }
        if (!isfinite(value[k]) || (BG_POSITIVE(g) && !(value[k] > 0.0))) {
            bg_log(inst, BG_ERROR, 0, "%s: value %g for '%s' (vr %u) is not %s; not stored", fn, value[k],
                   bg_name(g, i), vr[k], BG_POSITIVE(g) ? "finite and > 0" : "finite");
            return BG_ERROR;
        }
    }
    for (k = 0; k < nvr; k++) {
        bg_decode(vr[k], &g, &i);
        *bg_slot(inst, g, i) = value[k];
    }
    if (nvr > 0) inst->dirty = 1;
    BG_ACCESSED(inst);
    return BG_OK;
}

/* The arguments of fmiXGetDirectionalDerivative (FMI 2.0 3.2.1, FMI 3.0 3.2.1): sensitivity[i] =
 * sum_j d unknown[i] / d known[j] seed[j], unknowns and knowns by value reference. Checks the
 * instance's state, the arrays, that every unknown's group is in the mask `unknowns_in` and every
 * known's in `knowns_in` (bit 1u << group; `*_are` says which in the error), and that the seeds
 * are finite. 1 if the call may go on. */
static int bg_derivative_args(const bg_instance *inst, const char *fn, const unsigned unknown[], size_t n_unknown,
                              const unsigned known[], size_t n_known, const double seed[], const double sens[],
                              unsigned unknowns_in, const char *unknowns_are, unsigned knowns_in,
                              const char *knowns_are) {
    size_t k, i;
    bg_group g;
    if (!bg_allowed(inst, BG_GETTABLE, fn) || !bg_arrays_ok(inst, fn, n_unknown, unknown, sens) ||
        !bg_arrays_ok(inst, fn, n_known, known, seed))
        return 0;
    for (k = 0; k < n_unknown; k++) {
        if (!bg_decode(unknown[k], &g, &i) || !(unknowns_in & (1u << g))) {
            bg_log(inst, BG_ERROR, 0, "%s: unknown %u is not %s", fn, unknown[k], unknowns_are);
            return 0;
        }
    }
    for (k = 0; k < n_known; k++) {
        if (!bg_decode(known[k], &g, &i) || !(knowns_in & (1u << g))) {
            bg_log(inst, BG_ERROR, 0, "%s: known %u is not %s", fn, known[k], knowns_are);
            return 0;
        }
        if (!isfinite(seed[k])) {
            bg_log(inst, BG_ERROR, 0, "%s: seed %g for '%s' is not finite", fn, seed[k], bg_name(g, i));
            return 0;
        }
    }
    return 1;
}
