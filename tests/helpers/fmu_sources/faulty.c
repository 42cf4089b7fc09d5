/* FMI 2.0 Co-Simulation "Faulty" FMU, written for the cosim fault-containment tests
   (tests/test_isolation.py).

   der(x) = -k x + u, output x; doStep integrates exactly over the step with the input held:
   x(t + h) = x e^{-k h} + u (1 - e^{-k h}) / k.  From t >= fault_time on, doStep misbehaves as
   the parameter `fault` says: 1 dereferences a null pointer (segmentation fault), 2 never returns,
   3 calls exit(3), 4 sets x to NaN and returns OK, 5 spins on the CPU for ever, 6 does so
   with SIGXCPU ignored.  A step longer than max_step returns
   fmi2Discard with the state unchanged; the state can be saved and restored (fmi2Get/SetFMUstate).
   Value references: 0 x, 1 u, 2 k, 3 x0, 4 fault_time, 5 max_step; integer 0 fault.
   GUID is given at compile time (-DGUID="...") and checked.  Compiled with
   -DAT_INSTANTIATE=1, fmi2Instantiate never returns; with 2 it forks a process that sleeps for
   10 minutes (an FMU whose helper process would outlive the run) and goes on as usual. */
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"
#include "fmi2_trivial.h"

#ifndef GUID
#error "compile with -DGUID=\"...\""
#endif

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    double time, x, u, k, x0, fault_time, max_step;
    int fault;
} Faulty;

static void say(Faulty *m, fmi2Status status, const char *message) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, status, "logStatusError", message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String resourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)resourceLocation; (void)visible; (void)loggingOn;
#if defined(AT_INSTANTIATE) && AT_INSTANTIATE == 1
    for (;;) sleep(1000);
#elif defined(AT_INSTANTIATE) && AT_INSTANTIATE == 2
    if (fork() == 0) { sleep(600); _exit(0); }
#endif
    if (fmuType != fmi2CoSimulation || !fmuGUID || strcmp(fmuGUID, GUID) != 0) return NULL;
    Faulty *m = calloc(1, sizeof(Faulty));
    if (!m) return NULL;
    m->cb = *functions;
    m->name = strdup(instanceName ? instanceName : "Faulty");
    m->k = 1.0; m->x0 = 1.0; m->fault_time = 1e30; m->max_step = 1e30; m->fault = 0;
    m->x = m->x0;
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Faulty *m = c;
    if (!m) return;
    free(m->name);
    free(m);
}

FMI2_TRIVIAL_CALLS(Faulty)

fmi2Status fmi2ExitInitializationMode(fmi2Component c) { Faulty *m = c; m->x = m->x0; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

static double *real_ref(Faulty *m, fmi2ValueReference vr) {
    switch (vr) {
    case 0: return &m->x;
    case 1: return &m->u;
    case 2: return &m->k;
    case 3: return &m->x0;
    case 4: return &m->fault_time;
    case 5: return &m->max_step;
    default: return NULL;
    }
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    for (size_t i = 0; i < nvr; i++) {
        double *p = real_ref(c, vr[i]);
        if (!p) return fmi2Error;
        value[i] = *p;
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    for (size_t i = 0; i < nvr; i++) {
        double *p = real_ref(c, vr[i]);
        if (!p || vr[i] == 0) return fmi2Error;
        *p = value[i];
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 0) return fmi2Error;
        value[i] = ((Faulty *)c)->fault;
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 0) return fmi2Error;
        ((Faulty *)c)->fault = value[i];
    }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) { (void)c; (void)vr; (void)nvr; (void)value; return fmi2Error; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) { (void)c; (void)vr; (void)nvr; (void)value; return fmi2Error; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) { (void)c; (void)vr; (void)nvr; (void)value; return fmi2Error; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) { (void)c; (void)vr; (void)nvr; (void)value; return fmi2Error; }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    Faulty *m = c;
    if (h > m->max_step * (1 + 1e-12)) {
        say(m, fmi2Discard, "step larger than max_step");
        return fmi2Discard;
    }
    if (t >= m->fault_time - 1e-12) {
        volatile int *nowhere = NULL;
        switch (m->fault) {
        case 1: *nowhere = 1; break;
        case 2: for (;;) sleep(1);
        case 3: exit(3);
        case 4: m->x = NAN; m->time = t + h; return fmi2OK;
        case 6: signal(SIGXCPU, SIG_IGN); /* fall through */
        case 5: for (volatile unsigned long spin = 0;; spin++) {}
        default: break;
        }
    }
    double e = exp(-m->k * h);
    m->x = m->x * e + m->u * (1.0 - e) / m->k;
    m->time = t + h;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)c; (void)s; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) { (void)c; (void)s; (void)v; return fmi2Error; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)c; (void)s; (void)v; return fmi2Error; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { (void)c; (void)s; (void)v; return fmi2Error; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)c; (void)s; (void)v; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], const fmi2Real value[]) { (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer order[], fmi2Real value[]) { (void)c; (void)vr; (void)nvr; (void)order; (void)value; return fmi2Error; }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Faulty *copy = *state ? (Faulty *)*state : malloc(sizeof(Faulty));
    if (!copy) return fmi2Error;
    *copy = *(Faulty *)c;
    *state = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Faulty *m = c, *s = state;
    char *name = m->name;
    *m = *s;
    m->name = name;
    return fmi2OK;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) { (void)c; free(*state); *state = NULL; return fmi2OK; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) { (void)c; (void)s; (void)size; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) { (void)c; (void)s; (void)b; (void)size; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s) { (void)c; (void)b; (void)size; (void)s; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[]) { (void)c; (void)u; (void)nu; (void)k; (void)nk; (void)dk; (void)du; return fmi2Error; }
