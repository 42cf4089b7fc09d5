/* FMI 2.0 Model Exchange damped pendulum driven by a torque, written for the reduced-model tests
   (tests/test_fmu_reduced_me.py): a point mass m on a massless rod of length l, angle theta from
   hanging down, viscous damping c at the pivot, torque u:

   der(theta) = omega,   der(omega) = (u - c omega - m g l sin(theta)) / (m l^2).

   fmi2GetDirectionalDerivative gives the exact Jacobian of (der(theta), der(omega)) with respect
   to the states and the input; the XML declares providesDirectionalDerivative as $directional, so
   one source tests both the directional-derivative and the finite-difference path.
   Value references: 0 theta, 1 omega (states, outputs), 2 der(theta), 3 der(omega), 4 u (input),
   5 m, 6 l, 7 c, 8 g (parameters, fixed).  Every other API function is a weak stub. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_trivial.h"

#ifndef GUID
#error "compile with -DGUID=\"...\""
#endif

enum { VR_TH, VR_OM, VR_DTH, VR_DOM, VR_U, VR_M, VR_L, VR_C, VR_G, N_VR };

typedef struct {
    fmi2CallbackFunctions cb;
    double v[N_VR];
    double time;
} Pendulum;

static void rates(Pendulum *p) {
    const double m = p->v[VR_M], l = p->v[VR_L];
    p->v[VR_DTH] = p->v[VR_OM];
    p->v[VR_DOM] = (p->v[VR_U] - p->v[VR_C] * p->v[VR_OM] - m * p->v[VR_G] * l * sin(p->v[VR_TH]))
                   / (m * l * l);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)instanceName; (void)fmuResourceLocation; (void)visible; (void)loggingOn;
    if (!functions || fmuType != fmi2ModelExchange || !fmuGUID || strcmp(fmuGUID, GUID) != 0)
        return NULL;
    Pendulum *p = calloc(1, sizeof(Pendulum));
    if (!p) return NULL;
    p->cb = *functions;
    p->v[VR_M] = 1.0; p->v[VR_L] = 0.5; p->v[VR_C] = 0.1; p->v[VR_G] = 9.81;
    return p;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
FMI2_TRIVIAL_CALLS(Pendulum)

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { rates(c); return fmi2OK; }
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)c;
    memset(info, 0, sizeof(*info));
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminate) {
    (void)c; (void)noSetPrior;
    *enterEventMode = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) { ((Pendulum *)c)->time = time; return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Pendulum *p = c;
    rates(p);
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VR) return fmi2Error;
        value[i] = p->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Pendulum *p = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VR || vr[i] == VR_DTH || vr[i] == VR_DOM) return fmi2Error;
        p->v[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Pendulum *p = c;
    if (nx != 2) return fmi2Error;
    p->v[VR_TH] = x[0];
    p->v[VR_OM] = x[1];
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Pendulum *p = c;
    if (nx != 2) return fmi2Error;
    x[0] = p->v[VR_TH];
    x[1] = p->v[VR_OM];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Pendulum *p = c;
    if (nx != 2) return fmi2Error;
    rates(p);
    dx[0] = p->v[VR_DTH];
    dx[1] = p->v[VR_DOM];
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    (void)c; (void)z;
    return nz == 0 ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)c;
    for (size_t i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}

/* d(rates)/d(known) * seed: the exact Jacobian columns of theta, omega and u */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference unknown[],
                                        size_t nUnknown, const fmi2ValueReference known[],
                                        size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    Pendulum *p = c;
    const double m = p->v[VR_M], l = p->v[VR_L], ml2 = m * l * l;
    double dth = 0.0, dom = 0.0, du = 0.0;
    for (size_t k = 0; k < nKnown; k++) {
        if (known[k] == VR_TH) dth += dvKnown[k];
        else if (known[k] == VR_OM) dom += dvKnown[k];
        else if (known[k] == VR_U) du += dvKnown[k];
        else return fmi2Error;
    }
    for (size_t i = 0; i < nUnknown; i++) {
        if (unknown[i] == VR_DTH) dvUnknown[i] = dom;
        else if (unknown[i] == VR_DOM)
            dvUnknown[i] = (du - p->v[VR_C] * dom - m * p->v[VR_G] * l * cos(p->v[VR_TH]) * dth) / ml2;
        else return fmi2Error;
    }
    return fmi2OK;
}
