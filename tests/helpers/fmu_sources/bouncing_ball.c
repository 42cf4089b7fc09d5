/* FMI 2.0 Model Exchange "BouncingBall", written for the cosim tests (tests/test_fmu_c.py).

   States h (m), v (m/s):  der(h) = v,  der(v) = -g.
   One event indicator z = h (z = 1 once the ball rests).  At a state event with h <= 0 and v < 0
   the ball bounces: h := 0, v := -e v; when the rebound speed falls below v_min the ball rests
   (h = v = 0, no gravity), which ends the Zeno sequence of ever shorter flights.
   A time event at t_catch (announced through nextEventTime) catches the ball: it is held where
   it is (v = 0, no gravity) from then on.
   Value references: 0 h, 1 der(h), 2 v, 3 der(v), 4 g, 5 e, 6 h0, 7 v_min, 8 t_catch.
   GUID is given at compile time (-DGUID="...") and checked at instantiation. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef GUID
#error "compile with -DGUID=\"...\""
#endif

enum { VR_H, VR_DER_H, VR_V, VR_DER_V, VR_G, VR_E, VR_H0, VR_VMIN, VR_TCATCH };

#define NEVER 1e30

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    int logging_on, initialized;
    double time, h, v, g, e, h0, v_min, t_catch;
    int resting, caught;
} Ball;

static void say(Ball *b, fmi2Status status, const char *category, const char *message) {
    if (b->cb.logger && (b->logging_on || status > fmi2OK))
        b->cb.logger(b->cb.componentEnvironment, b->name, status, category, message);
}

static fmi2Status bad_vr(Ball *b, fmi2ValueReference vr) {
    char msg[80];
    snprintf(msg, sizeof msg, "unknown value reference %u", (unsigned)vr);
    say(b, fmi2Error, "logStatusError", msg);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation; (void)visible;
    if (!functions || fmuType != fmi2ModelExchange) return NULL;
    if (!fmuGUID || strcmp(fmuGUID, GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "GUID does not match this binary");
        return NULL;
    }
    Ball *b = calloc(1, sizeof(Ball));
    if (!b) return NULL;
    b->cb = *functions;
    b->name = strdup(instanceName ? instanceName : "BouncingBall");
    b->logging_on = loggingOn;
    b->g = 9.81; b->e = 0.7; b->h0 = 1.0; b->v_min = 0.1; b->t_catch = NEVER;
    b->h = b->h0; b->v = 0.0;
    return b;
}

void fmi2FreeInstance(fmi2Component c) {
    Ball *b = c;
    if (!b) return;
    free(b->name);
    free(b);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories; (void)categories;
    ((Ball *)c)->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ((Ball *)c)->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Ball *b = c;
    b->h = b->h0; b->v = 0.0; b->resting = 0; b->caught = 0;
    b->initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c) {
    Ball *b = c;
    b->g = 9.81; b->e = 0.7; b->h0 = 1.0; b->v_min = 0.1;
    b->t_catch = NEVER;
    b->h = b->h0; b->v = 0.0; b->resting = 0; b->caught = 0; b->initialized = 0; b->time = 0.0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Ball *b = c;
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_H: value[i] = b->h; break;
        case VR_DER_H: value[i] = b->resting ? 0.0 : b->v; break;
        case VR_V: value[i] = b->v; break;
        case VR_DER_V: value[i] = b->resting ? 0.0 : -b->g; break;
        case VR_G: value[i] = b->g; break;
        case VR_E: value[i] = b->e; break;
        case VR_H0: value[i] = b->h0; break;
        case VR_VMIN: value[i] = b->v_min; break;
        case VR_TCATCH: value[i] = b->t_catch; break;
        default: return bad_vr(b, vr[i]);
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Ball *b = c;
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_E:
            if (value[i] < 0.0 || value[i] > 1.0) {
                say(b, fmi2Error, "logStatusError", "e must be in [0, 1]");
                return fmi2Error;
            }
            b->e = value[i];
            break;
        case VR_G: case VR_H0: case VR_VMIN: case VR_TCATCH:
            if (b->initialized) {
                say(b, fmi2Error, "logStatusError", "g, h0 and v_min are fixed parameters");
                return fmi2Error;
            }
            if (vr[i] == VR_G) b->g = value[i];
            else if (vr[i] == VR_H0) b->h0 = b->h = value[i];
            else if (vr[i] == VR_VMIN) b->v_min = value[i];
            else b->t_catch = value[i];
            break;
        default:
            say(b, fmi2Error, "logStatusError", "variable cannot be set");
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Ball *b = c;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = fmi2False;
    info->nextEventTime = 0.0;
    if (!b->resting && b->h <= 0.0 && b->v < 0.0) {
        char msg[120];
        b->h = 0.0;
        b->v = -b->e * b->v;
        if (b->v < b->v_min) {
            b->v = 0.0;
            b->resting = 1;
        }
        snprintf(msg, sizeof msg, "bounce at t = %.12g s, rebound speed %.12g m/s", b->time, b->v);
        say(b, fmi2OK, "logEvents", msg);
        info->valuesOfContinuousStatesChanged = fmi2True;
    }
    if (!b->caught && b->t_catch < NEVER && b->time >= b->t_catch - 1e-12 * (1.0 + fabs(b->t_catch))) {
        b->caught = b->resting = 1;
        b->v = 0.0;
        say(b, fmi2OK, "logEvents", "caught");
        info->valuesOfContinuousStatesChanged = fmi2True;
    }
    if (!b->caught && b->t_catch < NEVER) {
        info->nextEventTimeDefined = fmi2True;
        info->nextEventTime = b->t_catch;
    }
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)c; (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) { ((Ball *)c)->time = time; return fmi2OK; }

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Ball *b = c;
    if (nx != 2) return bad_vr(b, (fmi2ValueReference)nx);
    b->h = x[0]; b->v = x[1];
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Ball *b = c;
    if (nx != 2) return bad_vr(b, (fmi2ValueReference)nx);
    x[0] = b->h; x[1] = b->v;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Ball *b = c;
    if (nx != 2) return bad_vr(b, (fmi2ValueReference)nx);
    dx[0] = b->resting ? 0.0 : b->v;
    dx[1] = b->resting ? 0.0 : -b->g;
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    Ball *b = c;
    if (nz != 1) return bad_vr(b, (fmi2ValueReference)nz);
    z[0] = b->resting ? 1.0 : b->h;
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)c;
    for (size_t i = 0; i < nx; i++) x_nominal[i] = 1.0;
    return fmi2OK;
}

/* ---- not needed by this model: present because fmpy binds every fmi2 function ---- */
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) { return fmi2Error; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) { return fmi2Error; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) { return fmi2Error; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) { return fmi2Error; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) { return fmi2Error; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) { return fmi2Error; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) { return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) { return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) { return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t* size) { return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) { return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size, fmi2FMUstate* FMUstate) { return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]) { return fmi2Error; }
