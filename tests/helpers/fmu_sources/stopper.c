/* FMI 2.0 Co-Simulation "Stopper", written for the cosim tests: a clock that ends the run.

   Output x = t (der(x) = 1, x(0) = 0).  A doStep that would pass stop_time advances only to
   stop_time and returns fmi2Discard; fmi2GetBooleanStatus(fmi2Terminated) is then true and
   fmi2GetRealStatus(fmi2LastSuccessfulTime) is stop_time (the FMI 2.0 way to end a run).
   Value references: 0 x, 1 stop_time.  Every other API function is a weak stub (fmi2_stubs.c). */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_trivial.h"

#ifndef GUID
#error "compile with -DGUID=\"...\""
#endif

typedef struct {
    fmi2CallbackFunctions cb;
    double time, stop_time;
    int terminated;
} Stopper;

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)instanceName; (void)fmuResourceLocation; (void)visible; (void)loggingOn;
    if (!functions || fmuType != fmi2CoSimulation || !fmuGUID || strcmp(fmuGUID, GUID) != 0)
        return NULL;
    Stopper *s = calloc(1, sizeof(Stopper));
    if (!s) return NULL;
    s->cb = *functions;
    s->stop_time = 1e30;
    return s;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
FMI2_TRIVIAL_CALLS(Stopper)

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Stopper *s = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 0) value[i] = s->time;
        else if (vr[i] == 1) value[i] = s->stop_time;
        else return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Stopper *s = c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 1) return fmi2Error;
        s->stop_time = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Stopper *s = c;
    (void)noSetPrior;
    if (s->terminated) return fmi2Error;
    if (t + h > s->stop_time + 1e-12) {
        s->time = s->stop_time > t ? s->stop_time : t;
        s->terminated = 1;
        if (s->cb.logger)
            s->cb.logger(s->cb.componentEnvironment, "Stopper", fmi2Discard, "logStatusDiscard",
                         "stop_time reached: the simulation is over");
        return fmi2Discard;
    }
    s->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (s != fmi2Terminated) return fmi2Discard;
    *value = ((Stopper *)c)->terminated;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = ((Stopper *)c)->time;
    return fmi2OK;
}
