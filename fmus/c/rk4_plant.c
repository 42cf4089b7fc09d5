/* Plant glue for an ODE plant  xdot = f(x, u, p)  whose outputs are its states and their
   derivatives (the pendulum): the integration of the pythonfmu twin (cosim.models.integrators
   .rk4_function), written in C around the CasADi-generated functions

     plant_sub(x, u, p, h) -> x(t + h)   one classical RK4 sub-step, u held
     plant_f(x, u, p)      -> xdot

   doStep [t, t + h]: n = max(1, ceil(h / internal_step - 1e-9)) equal sub-steps of h / n, then
   xdot at the end; a non-finite state or derivative is an error (outputs unchanged).
   plant_table.h gives the value references (RK4_VR_*) and the label used in messages.
   Model Exchange: the states are the RK4_VR_X variables, the derivatives plant_f there. */
#include <math.h>
#include <stdio.h>

#include "plant.h"
#include "plant_casadi.h"

#define RK4_MAX(a, b) ((a) > (b) ? (a) : (b))
#define RK4_SZ_ARG RK4_MAX(plant_sub_SZ_ARG, plant_f_SZ_ARG)
#define RK4_SZ_RES RK4_MAX(plant_sub_SZ_RES, plant_f_SZ_RES)
#define RK4_SZ_IW RK4_MAX(plant_sub_SZ_IW, plant_f_SZ_IW)
#define RK4_SZ_W RK4_MAX(plant_sub_SZ_W, plant_f_SZ_W)

static int call(int (*fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int),
                const casadi_real **arg, casadi_real **res) {
    casadi_int iw[RK4_SZ_IW + 1];
    casadi_real w[RK4_SZ_W + 1];
    return fn(arg, res, iw, w, 0);
}

static void gather(const PlantData *d, const int *vr, int n, double *out) {
    int i;
    for (i = 0; i < n; i++) out[i] = d->r[vr[i]];
}

static int derivative(const double *x, const double *u, const double *p, double *xdot) {
    const casadi_real *arg[RK4_SZ_ARG + 1] = {x, u, p};
    casadi_real *res[RK4_SZ_RES + 1] = {xdot};
    return call(plant_f, arg, res);
}

int plant_start_outputs(PlantData *d, char *msg, size_t n) {
    double x[RK4_NX], u[RK4_NU + 1], p[RK4_NP + 1], xdot[RK4_NX];
    int i;
    gather(d, RK4_VR_INIT, RK4_NX, x);
    gather(d, RK4_VR_U, RK4_NU, u);
    gather(d, RK4_VR_P, RK4_NP, p);
    if (derivative(x, u, p, xdot)) {
        snprintf(msg, n, "%s: evaluating the dynamics failed", PLANT_LABEL);
        return 1;
    }
    for (i = 0; i < RK4_NX; i++) {
        d->r[RK4_VR_X[i]] = x[i];
        d->r[RK4_VR_DX[i]] = xdot[i];
    }
    return 0;
}

int plant_check_parameters(const PlantData *d, char *msg, size_t n) {
    double dt = d->r[RK4_VR_INTERNAL_STEP];
    if (!(dt > 0.0)) {
        snprintf(msg, n, "internal_step must be > 0, got %.17g", dt);
        return 1;
    }
    return 0;
}

int plant_do_step(PlantData *d, double t, double h, char *msg, size_t n) {
    double x[RK4_NX], xn[RK4_NX], u[RK4_NU + 1], p[RK4_NP + 1], xdot[RK4_NX], hs;
    const casadi_real *arg[RK4_SZ_ARG + 1];
    casadi_real *res[RK4_SZ_RES + 1];
    long k, steps;
    int i, ok = 1;
    double dt = d->r[RK4_VR_INTERNAL_STEP];
    if (h == 0.0) return 0;
    gather(d, RK4_VR_X, RK4_NX, x);
    gather(d, RK4_VR_U, RK4_NU, u);
    gather(d, RK4_VR_P, RK4_NP, p);
    steps = (long)ceil(h / dt - 1e-9);
    if (steps < 1) steps = 1;
    hs = h / (double)steps;
    arg[0] = x; arg[1] = u; arg[2] = p; arg[3] = &hs;
    res[0] = xn;
    for (k = 0; k < steps; k++) {
        if (call(plant_sub, arg, res)) { ok = 0; break; }
        for (i = 0; i < RK4_NX; i++) x[i] = xn[i];
    }
    if (ok && derivative(x, u, p, xdot)) ok = 0;
    for (i = 0; ok && i < RK4_NX; i++)
        if (!isfinite(x[i]) || !isfinite(xdot[i])) ok = 0;
    if (!ok) {
        snprintf(msg, n, "non-finite %s state at t = %.6g s (%s = %.17g)", PLANT_LABEL, t + h,
                 RK4_INPUT_LABEL, u[0]);
        return 1;
    }
    for (i = 0; i < RK4_NX; i++) {
        d->r[RK4_VR_X[i]] = x[i];
        d->r[RK4_VR_DX[i]] = xdot[i];
    }
    return 0;
}

/* ---------------------------------------------------------------- Model Exchange */
void plant_me_get_states(const PlantData *d, double *x) { gather(d, RK4_VR_X, RK4_NX, x); }

void plant_me_set_states(PlantData *d, const double *x) {
    int i;
    for (i = 0; i < RK4_NX; i++) d->r[RK4_VR_X[i]] = x[i];
}

int plant_me_update(PlantData *d, double *xdot, char *msg, size_t n) {
    double x[RK4_NX], u[RK4_NU + 1], p[RK4_NP + 1];
    int i;
    gather(d, RK4_VR_X, RK4_NX, x);
    gather(d, RK4_VR_U, RK4_NU, u);
    gather(d, RK4_VR_P, RK4_NP, p);
    if (derivative(x, u, p, xdot)) {
        snprintf(msg, n, "%s: evaluating the dynamics failed", PLANT_LABEL);
        return 1;
    }
    for (i = 0; i < RK4_NX; i++) d->r[RK4_VR_DX[i]] = xdot[i];
    return 0;
}
