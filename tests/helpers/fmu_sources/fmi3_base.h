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
/* Model Exchange: every state's nominal value is 1 */
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nx) {
    (void)instance;
    for (size_t i = 0; i < nx; i++) nominals[i] = 1.0;
    return fmi3OK;
}

#ifdef NO_EVENT_INDICATORS
/* Model Exchange without state events */
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t nz) {
    (void)instance; (void)z; (void)nz;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) { (void)instance; *n = 0; return fmi3OK; }
#endif
#endif

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    int logging_on, initialized;
    int event_mode;  /* 1 when discrete inputs may be set (instantiated, initialization, event mode) */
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
    b->env = env; b->log = log; b->logging_on = loggingOn; b->event_mode = 1;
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
    ((Base *)instance)->event_mode = 1;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    ((Base *)instance)->event_mode = 1;
    return fmi3OK;
}
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    ((Base *)instance)->event_mode = 0;
    return fmi3OK;
}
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
/* Model Exchange: every state's nominal value is 1 */
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[], size_t nx) {
    (void)instance;
    for (size_t i = 0; i < nx; i++) nominals[i] = 1.0;
    return fmi3OK;
}

#ifdef NO_EVENT_INDICATORS
/* Model Exchange without state events */
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t nz) {
    (void)instance; (void)z; (void)nz;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) { (void)instance; *n = 0; return fmi3OK; }
#endif
#endif
