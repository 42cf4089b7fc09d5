/* Plant glue of the rotorcraft plant (cosim.models.rotorcraft.plant, pythonfmu twin
   fmus/helicopter_slave.py), around the CasADi-generated functions (q: the physical parameters
   mass, oei_power, drag_area, download_fraction, ground_effect)

     plant_trim(hover_height, q)            -> (xp, u, p_ff)    closed-form hover trim
     plant_sub(xp, u, failed, p_ff, q, h)   -> xp(t + h)        one classical RK4 sub-step
     plant_out(xp, u, failed, p_ff, q)      -> (outputs, der_reduced, xp')

   Initialisation (the twin's start_outputs): the hover trim of the parameters set so far; the
   states and trim outputs take it, the inputs collective / cyclic are reset to it, the outputs
   are evaluated there with the engines running; the governor feed-forward power p_ff and the
   parameters q are kept in PlantData.work (the twin's _p_ff and _pp: final when leaving
   initialisation mode).  doStep [t, t + h]: failed = t >= failure_time - 1e-12, held over the
   step; n = max(1, ceil(h / internal_step - 1e-9)) RK4 sub-steps of h / n with the inputs held;
   outputs at t + h; a non-finite state or output is an error (outputs unchanged).
   The plant state rate goes into the derivative variables HC_VR_XD (der_x ... der_Omega and
   the locals der(a1) ... der(I_gov)).
   Model Exchange: the 12 plant states (trim as above, but the inputs keep the values set: an
   ODE master sets an input only when it changes); engine_failed is a discrete state set at the events
   (after initialisation and at the time event failure_time - 1e-12), the derivatives and
   outputs follow the inputs as set. */
#include <math.h>
#include <stdio.h>

#include "plant.h"
#include "plant_casadi.h"

#define HC_MAX(a, b) ((a) > (b) ? (a) : (b))
#define HC_SZ_ARG HC_MAX(HC_MAX(plant_trim_SZ_ARG, plant_sub_SZ_ARG), plant_out_SZ_ARG)
#define HC_SZ_RES HC_MAX(HC_MAX(plant_trim_SZ_RES, plant_sub_SZ_RES), plant_out_SZ_RES)
#define HC_SZ_IW HC_MAX(HC_MAX(plant_trim_SZ_IW, plant_sub_SZ_IW), plant_out_SZ_IW)
#define HC_SZ_W HC_MAX(HC_MAX(plant_trim_SZ_W, plant_sub_SZ_W), plant_out_SZ_W)
#define P_FF(d) ((d)->work[0])
#define Q(d) ((d)->work + 1)

typedef int (*casadi_fn)(const casadi_real **, casadi_real **, casadi_int *, casadi_real *, int);

static int call(casadi_fn fn, const casadi_real **arg, casadi_real **res) {
    casadi_int iw[HC_SZ_IW + 1];
    casadi_real w[HC_SZ_W + 1];
    return fn(arg, res, iw, w, 0);
}

static void gather(const PlantData *d, const int *vr, int n, double *out) {
    int i;
    for (i = 0; i < n; i++) out[i] = d->r[vr[i]];
}

static void scatter(PlantData *d, const int *vr, int n, const double *v) {
    int i;
    for (i = 0; i < n; i++) d->r[vr[i]] = v[i];
}

/* outputs, reduced derivatives and the state rate at (x, u, failed); 0 = ok */
static int evaluate(const PlantData *d, const double *x, const double *u, double failed,
                    double *o, double *der, double *xdot) {
    double pff = P_FF(d);
    const casadi_real *arg[HC_SZ_ARG + 1] = {x, u, &failed, &pff, Q(d)};
    casadi_real *res[HC_SZ_RES + 1] = {o, der, xdot};
    return call(plant_out, arg, res);
}

static void store(PlantData *d, const double *x, const double *o, const double *der,
                  double failed) {
    scatter(d, HC_VR_X, HC_NX, x);
    scatter(d, HC_VR_O, HC_NO, o);
    scatter(d, HC_VR_D, HC_ND, der);
    d->r[HC_VR_ENGINE_FAILED] = failed;
}

static void store_rates(PlantData *d, const double *xdot) { scatter(d, HC_VR_XD, HC_NX, xdot); }

int plant_start_outputs(PlantData *d, char *msg, size_t n) {
    double x[HC_NX], u[2], o[HC_NO], der[HC_ND], xdot[HC_NX], height = d->r[HC_VR_HOVER_HEIGHT];
    const casadi_real *arg[HC_SZ_ARG + 1] = {&height, Q(d)};
    casadi_real *res[HC_SZ_RES + 1] = {x, u, &P_FF(d)};
    gather(d, HC_VR_Q, HC_NQ, Q(d));
    if (call(plant_trim, arg, res) || evaluate(d, x, u, 0.0, o, der, xdot)) {
        snprintf(msg, n, "%s: evaluating the hover trim failed", PLANT_LABEL);
        return 1;
    }
    d->r[HC_VR_TRIM_COLLECTIVE] = u[0];
    d->r[HC_VR_TRIM_CYCLIC] = u[1];
    if (!d->me) {        /* Co-Simulation (the twin): the inputs are reset to the trim */
        d->r[HC_VR_COLLECTIVE] = u[0];
        d->r[HC_VR_CYCLIC] = u[1];
    }
    store(d, x, o, der, 0.0);
    store_rates(d, xdot);
    return 0;
}

int plant_check_parameters(const PlantData *d, char *msg, size_t n) {
    double dt = d->r[HC_VR_INTERNAL_STEP];
    if (!(dt > 0.0)) {
        snprintf(msg, n, "internal_step must be > 0, got %.17g", dt);
        return 1;
    }
    return 0;
}

int plant_do_step(PlantData *d, double t, double h, char *msg, size_t n) {
    double x[HC_NX], xn[HC_NX], u[2], o[HC_NO], der[HC_ND], xdot[HC_NX], hs, pff = P_FF(d);
    double failed = t >= d->r[HC_VR_FAILURE_TIME] - 1e-12 ? 1.0 : 0.0;
    const casadi_real *arg[HC_SZ_ARG + 1];
    casadi_real *res[HC_SZ_RES + 1] = {xn};
    long k, steps;
    int i, ok = 1;
    if (h == 0.0) return 0;
    gather(d, HC_VR_X, HC_NX, x);
    u[0] = d->r[HC_VR_COLLECTIVE];
    u[1] = d->r[HC_VR_CYCLIC];
    steps = (long)ceil(h / d->r[HC_VR_INTERNAL_STEP] - 1e-9);
    if (steps < 1) steps = 1;
    hs = h / (double)steps;
    arg[0] = x; arg[1] = u; arg[2] = &failed; arg[3] = &pff; arg[4] = Q(d); arg[5] = &hs;
    for (k = 0; k < steps && ok; k++) {
        ok = !call(plant_sub, arg, res);
        for (i = 0; i < HC_NX; i++) x[i] = xn[i];
    }
    if (ok && evaluate(d, x, u, failed, o, der, xdot)) ok = 0;
    for (i = 0; ok && i < HC_NX; i++) ok = isfinite(x[i]);
    for (i = 0; ok && i < HC_NO; i++) ok = isfinite(o[i]);
    for (i = 0; ok && i < HC_ND; i++) ok = isfinite(der[i]);
    if (!ok) {
        snprintf(msg, n, "non-finite helicopter state at t = %.6g s (collective = %.17g, "
                 "cyclic = %.17g)", t + h, u[0], u[1]);
        return 1;
    }
    store(d, x, o, der, failed);
    store_rates(d, xdot);
    return 0;
}

/* ---------------------------------------------------------------- Model Exchange */
void plant_me_get_states(const PlantData *d, double *x) { gather(d, HC_VR_X, HC_NX, x); }

void plant_me_set_states(PlantData *d, const double *x) { scatter(d, HC_VR_X, HC_NX, x); }

int plant_me_update(PlantData *d, double *xdot, char *msg, size_t n) {
    double x[HC_NX], u[2], o[HC_NO], der[HC_ND], failed = d->r[HC_VR_ENGINE_FAILED];
    gather(d, HC_VR_X, HC_NX, x);
    u[0] = d->r[HC_VR_COLLECTIVE];
    u[1] = d->r[HC_VR_CYCLIC];
    if (evaluate(d, x, u, failed, o, der, xdot)) {
        snprintf(msg, n, "%s: evaluating the dynamics failed", PLANT_LABEL);
        return 1;
    }
    store(d, x, o, der, failed);
    store_rates(d, xdot);
    return 0;
}

int plant_me_event(PlantData *d, double t, double *next) {
    double at = d->r[HC_VR_FAILURE_TIME] - 1e-12;
    d->r[HC_VR_ENGINE_FAILED] = t >= at ? 1.0 : 0.0;
    *next = at;
    return t < at;
}
