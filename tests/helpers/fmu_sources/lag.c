/* FMI 2.0 Co-Simulation first-order lag, written for the SSP tests (tests/test_ssp*.py).

   tau der(x) = k u - x,  y = x, integrated exactly over each doStep with u held:
   x(t + h) = k u + (x(t) - k u) exp(-h / tau).
   Value references: 0 u (input), 1 y (output), 2 k, 3 tau (s), 4 x0 (parameters, fixed).
   GUID is given at compile time (-DGUID="...") and checked at instantiation. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_trivial.h"

#ifndef GUID
#error "compile with -DGUID=\"...\""
#endif

enum { VR_U, VR_Y, VR_K, VR_TAU, VR_X0, N_VR };

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    double v[N_VR];
    double time;
} Lag;

static fmi2Status bad(Lag *l, const char *message) {
    if (l->cb.logger)
        l->cb.logger(l->cb.componentEnvironment, l->name, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation; (void)visible; (void)loggingOn;
    if (!functions || fmuType != fmi2CoSimulation) return NULL;
    if (!fmuGUID || strcmp(fmuGUID, GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "GUID does not match this binary");
        return NULL;
    }
    Lag *l = calloc(1, sizeof(Lag));
    if (!l) return NULL;
    l->cb = *functions;
    l->name = strdup(instanceName ? instanceName : "lag");
    l->v[VR_K] = 1.0;
    l->v[VR_TAU] = 1.0;
    return l;
}

void fmi2FreeInstance(fmi2Component c) {
    Lag *l = c;
    if (!l) return;
    free(l->name);
    free(l);
}

FMI2_TRIVIAL_CALLS(Lag)

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Lag *l = c;
    if (!(l->v[VR_TAU] > 0)) return bad(l, "tau must be positive");
    l->v[VR_Y] = l->v[VR_X0];
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Lag *l = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VR) return bad(l, "unknown value reference");
        value[i] = l->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Lag *l = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VR || vr[i] == VR_Y) return bad(l, "value reference cannot be set");
        l->v[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Lag *l = c;
    (void)noSetPrior;
    double target = l->v[VR_K] * l->v[VR_U];
    l->v[VR_Y] = target + (l->v[VR_Y] - target) * exp(-h / l->v[VR_TAU]);
    l->time = t + h;
    return fmi2OK;
}

#define UNSUPPORTED(call, ...) fmi2Status call(__VA_ARGS__) { return bad((Lag *)c, #call " is not supported"); }
UNSUPPORTED(fmi2GetInteger, fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
UNSUPPORTED(fmi2GetBoolean, fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
UNSUPPORTED(fmi2GetString, fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
UNSUPPORTED(fmi2SetInteger, fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
UNSUPPORTED(fmi2SetBoolean, fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
UNSUPPORTED(fmi2SetString, fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
UNSUPPORTED(fmi2GetFMUstate, fmi2Component c, fmi2FMUstate *s)
UNSUPPORTED(fmi2SetFMUstate, fmi2Component c, fmi2FMUstate s)
UNSUPPORTED(fmi2FreeFMUstate, fmi2Component c, fmi2FMUstate *s)
UNSUPPORTED(fmi2SerializedFMUstateSize, fmi2Component c, fmi2FMUstate s, size_t *n)
UNSUPPORTED(fmi2SerializeFMUstate, fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
UNSUPPORTED(fmi2DeSerializeFMUstate, fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
UNSUPPORTED(fmi2GetDirectionalDerivative, fmi2Component c, const fmi2ValueReference a[], size_t na,
            const fmi2ValueReference b[], size_t nb, const fmi2Real dv[], fmi2Real df[])
UNSUPPORTED(fmi2SetRealInputDerivatives, fmi2Component c, const fmi2ValueReference vr[], size_t n,
            const fmi2Integer o[], const fmi2Real v[])
UNSUPPORTED(fmi2GetRealOutputDerivatives, fmi2Component c, const fmi2ValueReference vr[], size_t n,
            const fmi2Integer o[], fmi2Real v[])
UNSUPPORTED(fmi2CancelStep, fmi2Component c)
UNSUPPORTED(fmi2GetStatus, fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
UNSUPPORTED(fmi2GetRealStatus, fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
UNSUPPORTED(fmi2GetIntegerStatus, fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
UNSUPPORTED(fmi2GetBooleanStatus, fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
UNSUPPORTED(fmi2GetStringStatus, fmi2Component c, const fmi2StatusKind s, fmi2String *v)
