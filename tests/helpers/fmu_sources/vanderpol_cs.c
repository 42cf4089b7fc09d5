/* FMI 2.0 Co-Simulation Van der Pol oscillator with diffusive coupling inputs, written for the
   master-overhead benchmark (benchmarks/master_overhead.py) and tests/test_lean_master.py.

   der(x0) = x1 + k (u0 - x0),  der(x1) = mu (1 - x0^2) x1 - x0 + k (u1 - x1),
   x(0) = (2, 0); one classical Runge-Kutta 4 step per doStep with u held (a step costs well under
   a microsecond, so an importer's own overhead is what a benchmark sees).
   Value references: 0 x0, 1 x1 (outputs, no direct feedthrough), 2 u0, 3 u1 (inputs),
   4 mu, 5 k (parameters, fixed).  Every other API function is a weak stub (fmi2_stubs.c). */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_trivial.h"

#ifndef GUID
#error "compile with -DGUID=\"...\""
#endif

enum { VR_X0, VR_X1, VR_U0, VR_U1, VR_MU, VR_K, N_VR };

typedef struct {
    fmi2CallbackFunctions cb;
    double v[N_VR];
    double time;
    int initialized;
} VdP;

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)instanceName; (void)fmuResourceLocation; (void)visible; (void)loggingOn;
    if (!functions || fmuType != fmi2CoSimulation || !fmuGUID || strcmp(fmuGUID, GUID) != 0)
        return NULL;
    VdP *m = calloc(1, sizeof(VdP));
    if (!m) return NULL;
    m->cb = *functions;
    m->v[VR_X0] = 2.0;
    m->v[VR_MU] = 1.0;
    m->v[VR_K] = 0.1;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
FMI2_TRIVIAL_CALLS(VdP)

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { ((VdP *)c)->initialized = 1; return fmi2OK; }

static fmi2Status bad(VdP *m, const char *message) {
    if (m->cb.logger)
        m->cb.logger(m->cb.componentEnvironment, "vanderpol_cs", fmi2Error, "logStatusError", message);
    return fmi2Error;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    VdP *m = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VR) return bad(m, "unknown value reference");
        value[i] = m->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    VdP *m = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VR || vr[i] < VR_U0) return bad(m, "variable cannot be set");
        if (m->initialized && vr[i] > VR_U1) return bad(m, "parameter is fixed");
        m->v[vr[i]] = value[i];
    }
    return fmi2OK;
}

static void rhs(const VdP *m, const double x[2], double dx[2]) {
    const double mu = m->v[VR_MU], k = m->v[VR_K];
    dx[0] = x[1] + k * (m->v[VR_U0] - x[0]);
    dx[1] = mu * (1.0 - x[0] * x[0]) * x[1] - x[0] + k * (m->v[VR_U1] - x[1]);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    VdP *m = c;
    (void)t; (void)noSetPrior;
    double x[2] = {m->v[VR_X0], m->v[VR_X1]}, k1[2], k2[2], k3[2], k4[2], y[2];
    rhs(m, x, k1);
    for (int i = 0; i < 2; i++) y[i] = x[i] + 0.5 * h * k1[i];
    rhs(m, y, k2);
    for (int i = 0; i < 2; i++) y[i] = x[i] + 0.5 * h * k2[i];
    rhs(m, y, k3);
    for (int i = 0; i < 2; i++) y[i] = x[i] + h * k3[i];
    rhs(m, y, k4);
    for (int i = 0; i < 2; i++) m->v[VR_X0 + i] = x[i] + h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    m->time = t + h;
    return fmi2OK;
}
