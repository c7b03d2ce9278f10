/* Defaults for the parts of the model interface a model does not need (see fmi2_engine.c), and the
 * Co-Simulation integrator both engines share. */
#ifndef HAS_INDICATORS
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
#endif
#ifndef HAS_EVENT
static int model_event(Model *m) { (void)m; return 0; }
#endif
#ifndef HAS_DISCRETE_STEP
static void model_discrete_step(Model *m) { (void)m; }
#endif
#ifndef HAS_STRINGS
static const char *model_strings(Model *m, unsigned k) { (void)m; (void)k; return ""; }
#endif
#ifndef HAS_STEP_EVENT
static int model_step_event(Model *m) { (void)m; return 0; }
#endif
#ifndef HAS_TERMINATE
/* 1: the model asks the importer to end the simulation (terminateSimulation / fmi2Terminated) */
static int model_terminate(Model *m) { (void)m; return 0; }
#endif
#ifndef HAS_DISCRETE_REALS
/* 1: the Real (Float64) value reference vr has variability discrete (set only in Event Mode) */
static int model_real_discrete(unsigned vr) { (void)vr; return 0; }
#endif

/* ---- Co-Simulation: classical Runge-Kutta with the inputs held over the step ---- */
static void rk4(Model *m, double h) {
    double x0[N_STATES > 0 ? N_STATES : 1], k[4][N_STATES > 0 ? N_STATES : 1];
    static const double a[4] = {0.0, 0.5, 0.5, 1.0}, w[4] = {1.0, 2.0, 2.0, 1.0};
    if (N_STATES == 0) return;
    for (int j = 0; j < N_STATES; j++) x0[j] = m->r[state_vr[j]];
    for (int s = 0; s < 4; s++) {
        for (int j = 0; j < N_STATES; j++) m->r[state_vr[j]] = x0[j] + (s ? a[s] * h * k[s - 1][j] : 0.0);
        model_calc(m);
        for (int j = 0; j < N_STATES; j++) k[s][j] = m->r[der_vr[j]];
    }
    for (int j = 0; j < N_STATES; j++) {
        double dx = 0.0;
        for (int s = 0; s < 4; s++) dx += w[s] * k[s][j];
        m->r[state_vr[j]] = x0[j] + h / 6.0 * dx;
    }
}
/* From t to t_end = t + h in RK4 substeps of at most 1 ms, stopping at each time event
 * (next_event_time) to run model_event there. Returns 1 if the model asks to terminate; m->time is
 * then the time it asked at. */
static int cs_advance(Model *m, double t, double h_step) {
    double t_end = t + h_step, eps = 1e-12 * (1.0 + fabs(t_end));
    m->time = t;
    while (m->time < t_end - eps) {
        double target = t_end;
        if (m->next_event_defined && m->next_event_time > m->time + eps && m->next_event_time < t_end - eps)
            target = m->next_event_time;
        double h = target == t_end && m->time == t ? h_step : target - m->time;
        int n = (int)ceil(h / 1e-3);
        for (int s = 0; s < n; s++) rk4(m, h / n);
        m->time = target;
        if (m->next_event_defined && fabs(m->time - m->next_event_time) <= eps) model_event(m);
        model_calc(m);
        if (model_terminate(m)) return 1;
    }
    m->time = t_end;
    return 0;
}
