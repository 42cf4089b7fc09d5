/* Generic FMI 2.0 shell around one plant (plant.h; built by cosim.fmi.cbuild): Co-Simulation,
   and Model Exchange for plants whose table defines PLANT_ME_NX > 0 (the states are variables
   of the plant, the derivatives come from plant_me_update; time events where the plant gives
   them, PLANT_ME_EVENTS).

   Behaviour follows the project's pythonfmu plant slaves (cosim.fmus.runtime.StartOutputs):
   - outputs read in initialisation mode are those of the start values set so far (recomputed
     after any set there), and leaving initialisation mode computes them from the final values;
   - inputs and parameters may be set in any mode (tunable parameters take effect at the next
     step), outputs may not be set;
   - a step that fails (non-finite state, bad parameter) returns fmi2Error, logs why and leaves
     the outputs unchanged;  a negative step size is an error, a zero one does nothing;
   - the FMU state (fmi2GetFMUstate / serialisation) is every variable and the plant's work. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "plant.h"
#include "plant_state.h"

enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED, MODE_ERROR };

typedef struct {
    PlantData d;
    int mode;
    int me;                         /* instantiated for Model Exchange */
    int dirty;                      /* Model Exchange: derivatives not yet at the current values */
    int stale;                      /* outputs must be recomputed from the start values */
    int logging;
    double time;
    char *name;
    fmi2CallbackFunctions cb;
} Instance;

static void log_msg(Instance *c, fmi2Status status, const char *category, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    if (!c->cb.logger) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, "%s", buf);
}

static void reset_data(Instance *c) {
    memset(&c->d, 0, sizeof c->d);
    memcpy(c->d.r, PLANT_START, sizeof c->d.r);
    c->d.me = c->me;
    c->mode = MODE_INSTANTIATED;
    c->stale = 0;
    c->time = 0.0;
}

static fmi2Status refresh(Instance *c) {
    char msg[512] = "";
    if (!c->stale) return fmi2OK;
    c->stale = 0;
    if (plant_start_outputs(&c->d, msg, sizeof msg)) {
        log_msg(c, fmi2Error, "logStatusError", "%s", msg);
        return fmi2Error;
    }
    return fmi2OK;
}

/* Model Exchange outside initialisation: derivatives (and derivative outputs) at the current
   states and inputs, computed once per change; Co-Simulation: the variables from
   PLANT_ME_LAZY_VR on, when one of vr[0..n-1] is among them */
static fmi2Status me_update(Instance *c, double *xdot) {
    char msg[512] = "";
    c->dirty = 0;
    if (!plant_me_update(&c->d, xdot, msg, sizeof msg)) return fmi2OK;
    log_msg(c, fmi2Error, "logStatusError", "%s", msg);
    return fmi2Error;
}

static fmi2Status me_refresh(Instance *c, const fmi2ValueReference vr[], size_t n) {
    double xdot[PLANT_ME_NX + 1];
    size_t i;
    int wanted = c->me;
    for (i = 0; i < n && !wanted; i++) wanted = vr[i] >= PLANT_ME_LAZY_VR;
    if (!wanted || !c->dirty || c->mode == MODE_INIT || c->mode == MODE_INSTANTIATED) return fmi2OK;
    return me_update(c, xdot);
}

/* ---------------------------------------------------------------- common functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    ((Instance *)comp)->logging = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean logging) {
    Instance *c;
    (void)location; (void)visible;
    if (type != fmi2CoSimulation && !(type == fmi2ModelExchange && PLANT_ME_NX > 0)) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                              "this FMU supports Co-Simulation only");
        return NULL;
    }
    if (guid && strcmp(guid, PLANT_GUID) != 0) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                              "GUID %s does not match this FMU's %s", guid, PLANT_GUID);
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) return NULL;
    c->name = (char *)malloc(strlen(name ? name : "") + 1);
    if (!c->name) { free(c); return NULL; }
    strcpy(c->name, name ? name : "");
    if (functions) c->cb = *functions;
    c->logging = logging;
    c->me = type == fmi2ModelExchange && PLANT_ME_NX > 0;
    reset_data(c);
    return c;
}

void fmi2FreeInstance(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    if (!c) return;
    free(c->name);
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((Instance *)comp)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    c->mode = MODE_INIT;
    c->stale = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component comp) {
    Instance *c = (Instance *)comp;
    char msg[512] = "";
    if (plant_check_parameters(&c->d, msg, sizeof msg)) {
        log_msg(c, fmi2Error, "logStatusError", "%s", msg);
        c->mode = MODE_ERROR;
        return fmi2Error;
    }
    c->stale = 1;
    c->mode = MODE_STEP;
    return refresh(c);
}

fmi2Status fmi2Terminate(fmi2Component comp) {
    ((Instance *)comp)->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component comp) {
    reset_data((Instance *)comp);
    return fmi2OK;
}

/* ---------------------------------------------------------------- values */
fmi2Status fmi2GetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    if (n && c->mode == MODE_INIT && refresh(c) != fmi2OK) return fmi2Error;
    if (n && me_refresh(c, vr, n) != fmi2OK) return fmi2Error;
    for (i = 0; i < n; i++) {
        if (vr[i] >= PLANT_N_REAL || PLANT_SETTABLE[vr[i]] == 2) {
            log_msg(c, fmi2Error, "logStatusError", "no Real variable with value reference %u", vr[i]);
            return fmi2Error;
        }
        value[i] = c->d.r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Instance *c = (Instance *)comp;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] >= PLANT_N_REAL || PLANT_SETTABLE[vr[i]] != 1) {
            log_msg(c, fmi2Error, "logStatusError", "value reference %u cannot be set", vr[i]);
            return fmi2Error;
        }
        c->d.r[vr[i]] = value[i];
    }
    if (n && c->mode == MODE_INIT) c->stale = 1;
    if (n) c->dirty = 1;
    return fmi2OK;
}

static fmi2Status no_such(fmi2Component comp, size_t n, const char *kind) {
    if (!n) return fmi2OK;
    log_msg((Instance *)comp, fmi2Error, "logStatusError", "this FMU has no %s variables", kind);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)vr; (void)v; return no_such(c, n, "Integer");
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)vr; (void)v; return no_such(c, n, "Boolean");
}
static int is_string(const fmi2ValueReference vr) {
    return vr < PLANT_N_REAL && PLANT_SETTABLE[vr] == 2;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (!is_string(vr[i])) return no_such(c, n, "such String");
        v[i] = "";
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)vr; (void)v; return no_such(c, n, "Integer");
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)vr; (void)v; return no_such(c, n, "Boolean");
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (!is_string(vr[i])) return no_such(c, n, "such String");
        if (v[i] && v[i][0]) {
            log_msg((Instance *)c, fmi2Error, "logStatusError", "String parameter %u = '%s': this "
                    "compiled FMU takes only \"\" (use the plant's pythonfmu FMU)", vr[i], v[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* ---------------------------------------------------------------- FMU state (plant_state.c) */
fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    Instance *c = (Instance *)comp;
    PlantState *s = plant_state_save((PlantState *)*state, &c->d, c->stale, c->time);
    if (!s) return fmi2Error;
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state) {
    Instance *c = (Instance *)comp;
    if (plant_state_load((const PlantState *)state, &c->d, &c->stale, &c->time)) return fmi2Error;
    c->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state) {
    (void)comp;
    plant_state_free(state);
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size) {
    (void)comp; (void)state;
    *size = sizeof(PlantState);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    (void)comp;
    return plant_state_serialize((const PlantState *)state, bytes, size) ? fmi2Error : fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    PlantState *s = plant_state_deserialize(bytes, size);
    if (!s) {
        log_msg((Instance *)comp, fmi2Error, "logStatusError", "serialized state of %lu bytes, expected %lu",
                (unsigned long)size, (unsigned long)sizeof(PlantState));
        return fmi2Error;
    }
    *state = s;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component comp, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    log_msg((Instance *)comp, fmi2Error, "logStatusError", "no directional derivatives");
    return fmi2Error;
}

/* ---------------------------------------------------------------- Co-Simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    return no_such(comp, n, "interpolated input");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component comp, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)order; (void)value;
    return no_such(comp, n, "output derivative");
}

fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean new_step) {
    Instance *c = (Instance *)comp;
    char msg[512] = "";
    (void)new_step;
    if (c->mode != MODE_STEP) {
        log_msg(c, fmi2Error, "logStatusError", "fmi2DoStep outside step mode");
        return fmi2Error;
    }
    if (!(h >= 0.0)) {
        log_msg(c, fmi2Error, "logStatusError", "negative step size %g s", h);
        return fmi2Error;
    }
    if (plant_do_step(&c->d, t, h, msg, sizeof msg)) {
        log_msg(c, fmi2Error, "logStatusError", "%s", msg);
        return fmi2Error;
    }
    if (h > 0.0) c->d.stepped = 1;
    c->time = t + h;
    c->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component comp) { (void)comp; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Status *value) {
    (void)comp; (void)s; *value = fmi2OK; return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Real *value) {
    Instance *c = (Instance *)comp;
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = c->time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Integer *value) {
    (void)comp; (void)s; (void)value; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component comp, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)comp; (void)s; *value = fmi2False; return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component comp, const fmi2StatusKind s, fmi2String *value) {
    (void)comp; (void)s; (void)value; return fmi2Discard;
}

/* ---------------------------------------------------------------- Model Exchange */
fmi2Status fmi2EnterEventMode(fmi2Component comp) { (void)comp; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component comp, fmi2EventInfo *info) {
    Instance *c = (Instance *)comp;
    double next = 0.0;
    int defined = c->me && plant_me_event(&c->d, c->time, &next);
    if (c->me) c->dirty = 1;
    info->newDiscreteStatesNeeded = fmi2False;
    info->terminateSimulation = fmi2False;
    info->nominalsOfContinuousStatesChanged = fmi2False;
    info->valuesOfContinuousStatesChanged = fmi2False;
    info->nextEventTimeDefined = defined ? fmi2True : fmi2False;
    info->nextEventTime = next;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component comp) { (void)comp; return fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component comp, fmi2Boolean no_prior, fmi2Boolean *event,
                                       fmi2Boolean *terminate) {
    (void)comp; (void)no_prior;
    *event = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component comp, fmi2Real t) {
    ((Instance *)comp)->time = t;
    return fmi2OK;
}

static fmi2Status me_size(Instance *c, size_t n) {
    if (c->me && n == (size_t)PLANT_ME_NX) return fmi2OK;
    log_msg(c, fmi2Error, "logStatusError", "%lu continuous states asked, this FMU has %d",
            (unsigned long)n, c->me ? PLANT_ME_NX : 0);
    return fmi2Error;
}

fmi2Status fmi2SetContinuousStates(fmi2Component comp, const fmi2Real x[], size_t n) {
    Instance *c = (Instance *)comp;
    if (me_size(c, n) != fmi2OK) return fmi2Error;
    plant_me_set_states(&c->d, x);
    c->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component comp, fmi2Real x[], size_t n) {
    Instance *c = (Instance *)comp;
    if (me_size(c, n) != fmi2OK) return fmi2Error;
    if (c->mode == MODE_INIT && refresh(c) != fmi2OK) return fmi2Error;
    plant_me_get_states(&c->d, x);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component comp, fmi2Real dx[], size_t n) {
    Instance *c = (Instance *)comp;
    if (me_size(c, n) != fmi2OK) return fmi2Error;
    if (c->mode == MODE_INIT && refresh(c) != fmi2OK) return fmi2Error;
    return me_update(c, dx);
}

fmi2Status fmi2GetEventIndicators(fmi2Component comp, fmi2Real z[], size_t n) {
    (void)z;
    return no_such(comp, n, "event indicator");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component comp, fmi2Real x[], size_t n) {
    size_t i;
    if (me_size((Instance *)comp, n) != fmi2OK) return fmi2Error;
    for (i = 0; i < n; i++) x[i] = 1.0;
    return fmi2OK;
}
