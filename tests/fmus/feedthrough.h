/* Feedthrough of every kind of input (like the Modelica Reference FMU "Feedthrough"): each output
 * equals its input; the state x integrates the continuous input (x' = real_c_in, x(0) = 0).
 * Real vr: 0 x, 1 der(x), 2 real_c_in, 3 real_d_in (discrete), 4 real_c_out, 5 real_d_out;
 * Integer vr: 0 int_in, 1 int_out, 2 enum_in, 3 enum_out (Enumeration); Boolean vr: 0 bool_in,
 * 1 bool_out. FMI 3 vr: the Reals as above, 6 int_in, 7 int_out, 8 enum_in, 9 enum_out,
 * 10 bool_in, 11 bool_out */
#if MODEL_PART == 1
#define N_REAL 6
#define N_INT 4
#define N_BOOL 2
#define N_STR 0
#define N_STATES 1
#define N_INDICATORS 0
#else
static const int state_vr[] = {0}, der_vr[] = {1};
static void model_start(Model *m) {
    for (int k = 0; k < N_REAL; k++) m->r[k] = 0.0;
    m->i[0] = m->i[1] = 0; m->i[2] = m->i[3] = 1; m->b[0] = m->b[1] = 0;
}
static void model_calc(Model *m) {
    m->r[1] = m->r[2]; m->r[4] = m->r[2]; m->r[5] = m->r[3];
    m->i[1] = m->i[0]; m->i[3] = m->i[2]; m->b[1] = m->b[0];
}
#define HAS_DISCRETE_REALS
static int model_real_discrete(unsigned vr) { return vr == 3 || vr == 5; }
#ifdef FMI3
static const Var3 vars3[] = {{0, V_FLOAT64, 0, 1}, {1, V_FLOAT64, 1, 1}, {2, V_FLOAT64, 2, 1}, {3, V_FLOAT64, 3, 1},
                             {4, V_FLOAT64, 4, 1}, {5, V_FLOAT64, 5, 1}, {6, V_INT, 0, 1}, {7, V_INT, 1, 1},
                             {8, V_INT, 2, 1}, {9, V_INT, 3, 1}, {10, V_BOOL, 0, 1}, {11, V_BOOL, 1, 1}};
#endif
#include "common.h"
#endif
