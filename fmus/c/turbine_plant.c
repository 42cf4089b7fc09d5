/* Plant glue of the wind-turbine plant (cosim.models.turbine.plant, pythonfmu twin
   fmus/turbine_slave.py), around the CasADi-generated functions

     plant_f(x, u, q)   -> xdot                                   (the expanded rhs)
     plant_out(x, u, q) -> y (OUTPUT_NAMES)
     plant_aux(x, u, q) -> (u_n_qs, u_t_qs, thrust, f_blade, aero_torque)

   The integrator state x (TB_NX) and the inputs it was initialised with live in PlantData.work.
   Initialisation (PlantModel.initial_state): rotor speed, pitch, torque and azimuth from the
   start values; with init_steady and wind >= 0.5 m/s three rounds of the under-relaxed
   induction fixed point (bem.solve_induction: relax 0.3, tol 1e-7, at most 1000 iterations)
   and the tower, flap and shaft statics.  doStep: re-initialised before the first step if the
   inputs changed since; the held rotor speed (hold_rotor_speed); n = ceil(h / internal_step -
   1e-9) classical RK4 sub-steps (cosim.models.integrators.rk4_step); outputs at t + h; a
   non-finite output is an error; the azimuth state wrapped by fmod 2 pi.
   Full-field wind files need the pythonfmu twin (no String parameter is settable here).
   The states are also the locals state.<name> (TB_VR_STATE, after each step) and their
   derivatives der(state.<name>) (TB_VR_DER, computed when read: PLANT_ME_LAZY_VR).
   Model Exchange: the states X(d) as initialised above, xdot = plant_f with the inputs as set,
   outputs plant_out; hold_rotor_speed = 1 holds rotor and generator speed (their rates 0); the
   azimuth is not wrapped. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plant.h"
#include "plant_casadi.h"

#define TB_MAX(a, b) ((a) > (b) ? (a) : (b))
#define TB_SZ_ARG TB_MAX(TB_MAX(plant_f_SZ_ARG, plant_out_SZ_ARG), plant_aux_SZ_ARG)
#define TB_SZ_RES TB_MAX(TB_MAX(plant_f_SZ_RES, plant_out_SZ_RES), plant_aux_SZ_RES)
#define TB_SZ_IW TB_MAX(TB_MAX(plant_f_SZ_IW, plant_out_SZ_IW), plant_aux_SZ_IW)
#define TB_SZ_W TB_MAX(TB_MAX(plant_f_SZ_W, plant_out_SZ_W), plant_aux_SZ_W)
#define X(d) ((d)->work)
#define INIT_U(d) ((d)->work + TB_NX)

typedef int (*casadi_fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);

/* fn(x, u, q) -> res[0..n_res-1]; 0 = ok */
static int call3(casadi_fn fn, const double *x, const double *u, const double *q, double **res,
                 int n_res) {
    const casadi_real *arg[TB_SZ_ARG + 1] = {x, u, q};
    casadi_real *out[TB_SZ_RES + 1] = {0};
    casadi_int *iw = (casadi_int *)malloc(sizeof(casadi_int) * (TB_SZ_IW + 1));
    casadi_real *w = (casadi_real *)malloc(sizeof(casadi_real) * (TB_SZ_W + 1));
    int i, flag = 1;
    for (i = 0; i < n_res; i++) out[i] = res[i];
    if (iw && w) flag = fn(arg, out, iw, w, 0);
    free(iw);
    free(w);
    return flag;
}

static void gather(const PlantData *d, const int *vr, int n, double *out) {
    int i;
    for (i = 0; i < n; i++) out[i] = d->r[vr[i]];
}

/* bem.solve_induction on the quasi-steady inflow of state z (its u_n, u_t blocks replaced) */
static int solve_induction(double *z, const double *u, const double *q, double *u_n, double *u_t) {
    double un_q[TB_N], ut_q[TB_N], res;
    double *out[2] = {un_q, ut_q};
    int it, i;
    for (it = 0; it < 1000; it++) {
        memcpy(z + TB_NS + TB_N, u_n, sizeof un_q);
        memcpy(z + TB_NS + 3 * TB_N, u_t, sizeof ut_q);
        if (call3(plant_aux, z, u, q, out, 2)) return 1;
        res = 0.0;
        for (i = 0; i < TB_N; i++) {
            res = fmax(res, fabs(un_q[i] - u_n[i]));
        }
        for (i = 0; i < TB_N; i++) res = fmax(res, fabs(ut_q[i] - u_t[i]));
        for (i = 0; i < TB_N; i++) {
            u_n[i] = u_n[i] + 0.3 * (un_q[i] - u_n[i]);
            u_t[i] = u_t[i] + 0.3 * (ut_q[i] - u_t[i]);
        }
        if (res < 1e-7) break;
    }
    return 0;
}

/* PlantModel.initial_state into X(d) from the start values and inputs */
static int initial_state(PlantData *d, const double *u, const double *q) {
    double *x = X(d), z[TB_NX], u_n[TB_N], u_t[TB_N], thrust, f_blade[3], torque, kf, om;
    double *out[5] = {0, 0, &thrust, f_blade, &torque};
    int round, i;
    memset(x, 0, sizeof(double) * TB_NX);
    om = d->r[TB_VR_ROTOR_SPEED_0];
    x[0] = d->r[TB_VR_AZIMUTH_0];
    x[1] = om;
    x[2] = om * TB_GEAR_RATIO;
    x[6] = d->r[TB_VR_PITCH_0];
    x[8] = d->r[TB_VR_GEN_TORQUE_0];
    if (d->r[TB_VR_INIT_STEADY] == 0.0 || u[0] < 0.5) return 0;
    for (i = 0; i < TB_N; i++) { u_n[i] = 0.25 * u[0]; u_t[i] = 0.0; }
    for (round = 0; round < 3; round++) {
        memcpy(z, x, sizeof z);
        if (solve_induction(z, u, q, u_n, u_t)) return 1;
        for (i = 0; i < TB_N; i++) {
            x[TB_NS + TB_N + i] = u_n[i];
            x[TB_NS + 3 * TB_N + i] = u_t[i];
            x[TB_NS + i] = (1 - TB_OYE_K) * u_n[i];
            x[TB_NS + 2 * TB_N + i] = (1 - TB_OYE_K) * u_t[i];
        }
        {
            double un_q[TB_N], ut_q[TB_N];
            out[0] = un_q; out[1] = ut_q;
            if (call3(plant_aux, x, u, q, out, 5)) return 1;
        }
        kf = TB_K_F + TB_K_CF * (om * om);
        x[4] = thrust * TB_COS_TILT / TB_K_T;
        for (i = 0; i < 3; i++) x[9 + i] = f_blade[i] / kf;
        x[3] = torque / TB_SHAFT_STIFFNESS;
    }
    return 0;
}

static void store(PlantData *d, const double *y) {
    int i;
    for (i = 0; i < TB_NY; i++) d->r[TB_VR_Y[i]] = y[i];
    for (i = 0; i < TB_NX; i++) d->r[TB_VR_STATE[i]] = X(d)[i];
}

/* xdot at the states X(d) (held speeds' rates zeroed) into the derivative locals; 0 = ok */
static int derivatives(PlantData *d, const double *u, const double *q, double *xdot) {
    double *out[1] = {xdot};
    int i;
    if (call3(plant_f, X(d), u, q, out, 1)) return 1;
    if (q[1] != 0.0) xdot[1] = xdot[2] = 0.0;
    for (i = 0; i < TB_NX; i++) d->r[TB_VR_DER[i]] = xdot[i];
    return 0;
}

static int initialise(PlantData *d, char *msg, size_t n) {
    double u[3], q[5], y[TB_NY], xdot[TB_NX];
    double *out[1] = {y};
    gather(d, TB_VR_U, 3, u);
    gather(d, TB_VR_Q, 5, q);
    if (initial_state(d, u, q) || call3(plant_out, X(d), u, q, out, 1)
        || derivatives(d, u, q, xdot)) {
        snprintf(msg, n, "%s: evaluating the initial state failed", PLANT_LABEL);
        return 1;
    }
    memcpy(INIT_U(d), u, sizeof u);
    store(d, y);
    return 0;
}

int plant_start_outputs(PlantData *d, char *msg, size_t n) { return initialise(d, msg, n); }

int plant_check_parameters(const PlantData *d, char *msg, size_t n) {
    double dt = d->r[TB_VR_INTERNAL_STEP];
    if (!(dt > 0.0)) {
        snprintf(msg, n, "internal_step must be > 0, got %.17g", dt);
        return 1;
    }
    return 0;
}

/* one RK4 step of xdot = f(x, u, q) from x into xn (cosim.models.integrators.rk4_step) */
static int rk4(const double *x, const double *u, const double *q, double h, double *xn) {
    double k1[TB_NX], k2[TB_NX], k3[TB_NX], k4[TB_NX], xs[TB_NX];
    double *out[1];
    int i;
    out[0] = k1; if (call3(plant_f, x, u, q, out, 1)) return 1;
    for (i = 0; i < TB_NX; i++) xs[i] = x[i] + h / 2 * k1[i];
    out[0] = k2; if (call3(plant_f, xs, u, q, out, 1)) return 1;
    for (i = 0; i < TB_NX; i++) xs[i] = x[i] + h / 2 * k2[i];
    out[0] = k3; if (call3(plant_f, xs, u, q, out, 1)) return 1;
    for (i = 0; i < TB_NX; i++) xs[i] = x[i] + h * k3[i];
    out[0] = k4; if (call3(plant_f, xs, u, q, out, 1)) return 1;
    for (i = 0; i < TB_NX; i++) xn[i] = x[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    return 0;
}

int plant_do_step(PlantData *d, double t, double h, char *msg, size_t n) {
    double u[3], q[5], x[TB_NX], y[TB_NY], hs;
    double *out[1] = {y};
    long k, steps;
    int i, ok = 1;
    gather(d, TB_VR_U, 3, u);
    gather(d, TB_VR_Q, 5, q);
    if (!d->stepped && (u[0] != INIT_U(d)[0] || u[1] != INIT_U(d)[1] || u[2] != INIT_U(d)[2])
        && initialise(d, msg, n))
        return 1;
    if (h == 0.0) return 0;
    if (d->r[TB_VR_HOLD] != 0.0) {
        X(d)[1] = d->r[TB_VR_ROTOR_SPEED_0];
        X(d)[2] = X(d)[1] * TB_GEAR_RATIO;
    }
    steps = (long)ceil(h / d->r[TB_VR_INTERNAL_STEP] - 1e-9);
    if (steps < 1) steps = 1;
    hs = h / (double)steps;
    memcpy(x, X(d), sizeof x);
    for (k = 0; k < steps && ok; k++) ok = !rk4(x, u, q, hs, x);
    if (ok && call3(plant_out, x, u, q, out, 1)) ok = 0;
    for (i = 0; ok && i < TB_NY; i++)
        if (!isfinite(y[i])) ok = 0;
    if (!ok) {
        snprintf(msg, n, "non-finite turbine state at t = %.6g s (inputs [%.17g, %.17g, %.17g])",
                 t + h, u[0], u[1], u[2]);
        return 1;
    }
    x[0] = fmod(x[0], TB_TWO_PI);
    memcpy(X(d), x, sizeof x);
    store(d, y);
    return 0;
}

/* ---------------------------------------------------------------- Model Exchange */
void plant_me_get_states(const PlantData *d, double *x) { memcpy(x, X(d), sizeof(double) * TB_NX); }

void plant_me_set_states(PlantData *d, const double *x) {
    int i;
    memcpy(X(d), x, sizeof(double) * TB_NX);
    for (i = 0; i < TB_NX; i++) d->r[TB_VR_STATE[i]] = x[i];
}

int plant_me_update(PlantData *d, double *xdot, char *msg, size_t n) {
    double u[3], q[5], y[TB_NY];
    double *out[1] = {y};
    gather(d, TB_VR_U, 3, u);
    gather(d, TB_VR_Q, 5, q);
    if (derivatives(d, u, q, xdot) || (d->me && call3(plant_out, X(d), u, q, out, 1))) {
        snprintf(msg, n, "%s: evaluating the dynamics failed", PLANT_LABEL);
        return 1;
    }
    if (d->me) store(d, y);
    return 0;
}
