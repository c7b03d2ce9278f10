/* Asks to end the simulation at t_stop (a time event): x' = 1, x(0) = 0, so x = t; at t_stop
 * `stopped` becomes true and the model asks to terminate (Model Exchange: terminateSimulation from
 * the event update; Co-Simulation: FMI 3 doStep's terminateSimulation, FMI 2 fmi2Discard with
 * fmi2Terminated). With the parameter by_step there is no time event: the model asks once an
 * integration has reached t_stop (Model Exchange: terminateSimulation of
 * fmi*CompletedIntegratorStep).
 * Parameters of the other types (for the master's checks; the model does not use them): Integer
 * code, Enumeration level, Boolean verbose.
 * Real vr: 0 x, 1 der(x), 2 t_stop; Integer vr: 0 code, 1 level; Boolean vr: 0 stopped, 1 verbose,
 * 2 by_step (FMI 3 vr: 3 stopped, 4 code, 5 level, 6 verbose, 7 by_step) */
#if MODEL_PART == 1
#define N_REAL 3
#define N_INT 2
#define N_BOOL 3
#define N_STR 0
#define N_STATES 1
#define N_INDICATORS 0
#else
static const int state_vr[] = {0}, der_vr[] = {1};
static void model_calc(Model *m) {
    m->r[1] = 1.0;
    if (!m->b[0]) { m->next_event_defined = !m->b[2]; m->next_event_time = m->r[2]; }
}
static void model_start(Model *m) {
    m->r[0] = 0.0; m->r[2] = 9.0; m->b[0] = 0; m->i[0] = 0; m->i[1] = 1; m->b[1] = m->b[2] = 0; model_calc(m);
}
#define HAS_EVENT
static int model_event(Model *m) {
    if (!m->b[0] && m->time >= m->r[2] - 1e-12) { m->b[0] = 1; m->next_event_defined = 0; }
    return 0;
}
#define HAS_TERMINATE
static int model_terminate(Model *m) {
    if (m->b[2] && m->time >= m->r[2] - 1e-12) m->b[0] = 1;
    return m->b[0];
}
#ifdef FMI3
static const Var3 vars3[] = {{0, V_FLOAT64, 0, 1}, {1, V_FLOAT64, 1, 1}, {2, V_FLOAT64, 2, 1}, {3, V_BOOL, 0, 1},
                             {4, V_INT, 0, 1}, {5, V_INT, 1, 1}, {6, V_BOOL, 1, 1}, {7, V_BOOL, 2, 1}};
#endif
#include "common.h"
#endif
