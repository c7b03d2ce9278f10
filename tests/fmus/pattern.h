/* A source whose outputs of every kind change over time (Co-Simulation), from its time t:
 * y_c = cos t, y_d = 0.25 floor(4 t) (discrete), n = 3e8 (k mod 7 - 3) with k = floor(3 t) (Int32,
 * up to +-9e8), mode = 1 + floor(2 t) mod 3 (Enumeration 1..3), flag = floor(5 t) odd (Boolean).
 * Real vr: 0 y_c, 1 y_d; Integer vr: 0 n, 1 mode; Boolean vr: 0 flag.
 * FMI 3 vr: 0 y_c, 1 y_d, 2 n, 3 mode, 4 flag */
#if MODEL_PART == 1
#define N_REAL 2
#define N_INT 2
#define N_BOOL 1
#define N_STR 0
#define N_STATES 0
#define N_INDICATORS 0
#else
static const int state_vr[] = {0}, der_vr[] = {0};
static void model_calc(Model *m) {
    double t = m->time;
    m->r[0] = cos(t);
    m->r[1] = 0.25 * floor(4.0 * t);
    m->i[0] = 300000000LL * ((long long)floor(3.0 * t) % 7 - 3);
    m->i[1] = 1 + (long long)floor(2.0 * t) % 3;
    m->b[0] = (int)((long long)floor(5.0 * t) % 2);
}
static void model_start(Model *m) { model_calc(m); }
#define HAS_DISCRETE_REALS
static int model_real_discrete(unsigned vr) { return vr == 1; }
#ifdef FMI3
static const Var3 vars3[] = {{0, V_FLOAT64, 0, 1}, {1, V_FLOAT64, 1, 1}, {2, V_INT, 0, 1}, {3, V_INT, 1, 1},
                             {4, V_BOOL, 0, 1}};
#endif
#include "common.h"
#endif
