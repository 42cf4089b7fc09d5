/* FMI 2.0 Co-Simulation mass on a wall spring, pulled by a coupling spring towards an input
   position: half of a two-mass oscillator split across two FMUs (displacement coupling), written
   for the step-size control tests and benchmark (tests/test_step_control.py,
   benchmarks/step_control.py).

   m der(v) = -k_w x - d_w v + k_c (x_in - x) + d_c (v_in - v),  der(x) = v,
   x(0) = x0, v(0) = v0 (m in kg, k in N/m, d in N s/m).  Each input is a polynomial in the time
   tau since the communication point, u(tau) = u + u' tau + u'' tau^2 / 2, whose derivatives the
   importer may set with fmi2SetRealInputDerivatives (canInterpolateInputs; unset: 0, cleared by
   every doStep).  doStep integrates with classical Runge-Kutta 4 in ceil(h / max_substep) equal
   sub-steps.  Value references: 0 x, 1 v (outputs, states), 2 x_in, 3 v_in (inputs), 4 m,
   5 k_w, 6 d_w, 7 k_c, 8 d_c, 9 x0, 10 v0, 11 max_substep (parameters, fixed).  The whole
   instance is its FMU state (fmi2GetFMUstate copies it). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_trivial.h"

#ifndef GUID
#error "compile with -DGUID=\"...\""
#endif

enum { VR_X, VR_V, VR_XIN, VR_VIN, VR_M, VR_KW, VR_DW, VR_KC, VR_DC, VR_X0, VR_V0, VR_DT, N_VR };

typedef struct {
    fmi2CallbackFunctions cb;
    double v[N_VR];
    double der[2][2]; /* [input x_in, v_in][order 1, 2] */
    double time;
    int initialized;
} Mass;

static const double START[N_VR] = {0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1e-4};

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)instanceName; (void)fmuResourceLocation; (void)visible; (void)loggingOn;
    if (!functions || fmuType != fmi2CoSimulation || !fmuGUID || strcmp(fmuGUID, GUID) != 0)
        return NULL;
    Mass *m = calloc(1, sizeof(Mass));
    if (!m) return NULL;
    m->cb = *functions;
    memcpy(m->v, START, sizeof(START));
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
FMI2_TRIVIAL_CALLS(Mass)

static fmi2Status bad(Mass *m, const char *message) {
    if (m->cb.logger)
        m->cb.logger(m->cb.componentEnvironment, "coupled_mass", fmi2Error, "logStatusError", message);
    return fmi2Error;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Mass *m = c;
    m->v[VR_X] = m->v[VR_X0];
    m->v[VR_V] = m->v[VR_V0];
    if (!(m->v[VR_M] > 0) || !(m->v[VR_DT] > 0)) return bad(m, "m and max_substep must be positive");
    m->initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Mass *m = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VR) return bad(m, "unknown value reference");
        value[i] = (!m->initialized && vr[i] <= VR_V) ? m->v[VR_X0 + vr[i]] : m->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Mass *m = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VR || vr[i] < VR_XIN) return bad(m, "variable cannot be set");
        if (m->initialized && vr[i] > VR_VIN) return bad(m, "parameter is fixed");
        m->v[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Mass *m = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_XIN && vr[i] != VR_VIN) return bad(m, "not an input");
        if (order[i] < 1 || order[i] > 2) return bad(m, "derivative order must be 1 or 2");
        m->der[vr[i] - VR_XIN][order[i] - 1] = value[i];
    }
    return fmi2OK;
}

/* der(x, v) at tau after the communication point */
static void rhs(const Mass *m, double tau, const double s[2], double ds[2]) {
    const double *p = m->v;
    double xin = p[VR_XIN] + tau * (m->der[0][0] + 0.5 * tau * m->der[0][1]);
    double vin = p[VR_VIN] + tau * (m->der[1][0] + 0.5 * tau * m->der[1][1]);
    ds[0] = s[1];
    ds[1] = (-p[VR_KW] * s[0] - p[VR_DW] * s[1] + p[VR_KC] * (xin - s[0]) + p[VR_DC] * (vin - s[1])) / p[VR_M];
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Mass *m = c;
    (void)noSetPrior;
    if (!(h >= 0)) return bad(m, "negative step");
    int n = (int)ceil(h / m->v[VR_DT] - 1e-9);
    if (n < 1) n = 1;
    double dt = h / n, s[2] = {m->v[VR_X], m->v[VR_V]}, k1[2], k2[2], k3[2], k4[2], y[2];
    for (int j = 0; j < n; j++) {
        double tau = j * dt;
        rhs(m, tau, s, k1);
        for (int i = 0; i < 2; i++) y[i] = s[i] + 0.5 * dt * k1[i];
        rhs(m, tau + 0.5 * dt, y, k2);
        for (int i = 0; i < 2; i++) y[i] = s[i] + 0.5 * dt * k2[i];
        rhs(m, tau + 0.5 * dt, y, k3);
        for (int i = 0; i < 2; i++) y[i] = s[i] + dt * k3[i];
        rhs(m, tau + dt, y, k4);
        for (int i = 0; i < 2; i++) s[i] += dt / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    m->v[VR_X] = s[0];
    m->v[VR_V] = s[1];
    memset(m->der, 0, sizeof(m->der));
    m->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Mass *copy = *state ? (Mass *)*state : malloc(sizeof(Mass));
    if (!copy) return fmi2Error;
    *copy = *(Mass *)c;
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    *(Mass *)c = *(Mass *)state;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    free(*state);
    *state = NULL;
    return fmi2OK;
}
