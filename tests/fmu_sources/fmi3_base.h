/* What every hand-written FMI 3.0 test model shares: the instance header (environment, logger,
   time), the token check and logging.  Each model's struct starts with a `Base`. */
#ifndef FMI3_BASE_H
#define FMI3_BASE_H
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#ifndef GUID
#error "compile with -DGUID=\"...\""
#endif

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    int logging_on, initialized;
    double time;
} Base;

static void say(void *instance, fmi3Status status, const char *category, const char *message) {
    Base *b = instance;
    if (b->log && (b->logging_on || status > fmi3OK)) b->log(b->env, status, category, message);
}

static fmi3Status bad_vr(void *instance, fmi3ValueReference vr, const char *what) {
    char msg[100];
    snprintf(msg, sizeof msg, "value reference %u %s", (unsigned)vr, what);
    say(instance, fmi3Error, "logStatusError", msg);
    return fmi3Error;
}

/* calloc a model of `size` bytes after checking the instantiation token; NULL (logged) if wrong */
static void *base_new(size_t size, fmi3String token, fmi3Boolean loggingOn,
                      fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    if (!token || strcmp(token, GUID) != 0) {
        if (log) log(env, fmi3Error, "logStatusError", "instantiationToken does not match this binary");
        return NULL;
    }
    Base *b = calloc(1, size);
    if (!b) return NULL;
    b->env = env; b->log = log; b->logging_on = loggingOn;
    return b;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)nCategories; (void)categories;
    ((Base *)instance)->logging_on = loggingOn;
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    ((Base *)instance)->time = startTime;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    ((Base *)instance)->time = time;
    return fmi3OK;
}
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)instance; (void)noSetFMUStatePriorToCurrentPoint;
    *enterEventMode = fmi3False;
    *terminateSimulation = fmi3False;
    return fmi3OK;
}
#endif
