/* Generic FMI 3.0 shell around one plant (plant.h; built by cosim.fmi.cbuild with --fmi 3):
   Co-Simulation, and Model Exchange for plants whose table defines PLANT_ME_NX > 0 (time events
   where the plant gives them, PLANT_ME_EVENTS; no state events, no clocks).  The plant glue (rk4_plant.c, turbine_plant.c) is the one of the FMI 2.0 shell
   (fmi2_shell.c), and so is the behaviour:
   - outputs read in initialisation mode are those of the start values set so far, leaving
     initialisation mode computes them from the final values;
   - inputs and parameters may be set in any mode, outputs may not be set;
   - a failing step returns fmi3Error, logs why and leaves the outputs unchanged; a negative
     step size is an error, a zero one does nothing;
   - the FMU state is every variable and the plant's work.
   Every variable is a Float64 (or a String parameter) of the FMI 2.0 FMU's value reference; the
   independent variable ``time`` has value reference PLANT_N_REAL. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "plant.h"
#include "plant_state.h"
#include "fmi3_shell.h"

#define VR_TIME PLANT_N_REAL

static void log_msg(Instance *c, fmi3Status status, const char *fmt, ...) {
    char buf[1024];
    va_list ap;
    if (!c->logger) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    c->logger(c->env, status, status == fmi3OK ? "logAll" : "logStatusError", buf);
}

fmi3Status fmi3_shell_fail(Instance *c, const char *msg) {
    log_msg(c, fmi3Error, "%s", msg);
    return fmi3Error;
}

static void reset_data(Instance *c) {
    memset(&c->d, 0, sizeof c->d);
    memcpy(c->d.r, PLANT_START, sizeof c->d.r);
    c->d.me = c->me;
    c->mode = MODE_INSTANTIATED;
    c->stale = 0;
    c->time = 0.0;
}

static fmi3Status refresh(Instance *c) {
    char msg[512] = "";
    if (!c->stale) return fmi3OK;
    c->stale = 0;
    return plant_start_outputs(&c->d, msg, sizeof msg) ? fmi3_shell_fail(c, msg) : fmi3OK;
}

/* Model Exchange outside initialisation: derivatives (and derivative outputs) at the current
   states and inputs, computed once per change; Co-Simulation: the variables from
   PLANT_ME_LAZY_VR on, when one of vr[0..n-1] is among them (as fmi2_shell.c) */
static fmi3Status me_update(Instance *c, double *xdot) {
    char msg[512] = "";
    c->dirty = 0;
    return plant_me_update(&c->d, xdot, msg, sizeof msg) ? fmi3_shell_fail(c, msg) : fmi3OK;
}

static fmi3Status me_refresh(Instance *c, const fmi3ValueReference vr[], size_t n) {
    double xdot[PLANT_ME_NX + 1];
    size_t i;
    int wanted = c->me;
    for (i = 0; i < n && !wanted; i++) wanted = vr[i] >= PLANT_ME_LAZY_VR && vr[i] != VR_TIME;
    if (!wanted || !c->dirty || c->mode == MODE_INIT || c->mode == MODE_INSTANTIATED) return fmi3OK;
    return me_update(c, xdot);
}

/* ---------------------------------------------------------------- instances */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance inst, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    (void)inst; (void)on; (void)n; (void)cats;
    return fmi3OK;
}

static Instance *instantiate(fmi3String name, fmi3String token, fmi3InstanceEnvironment env,
                             fmi3LogMessageCallback logger, int me) {
    Instance *c;
    if (token && strcmp(token, PLANT_GUID) != 0) {
        if (logger) logger(env, fmi3Error, "logStatusError", "instantiationToken does not match this FMU's");
        return NULL;
    }
    c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) return NULL;
    c->name = (char *)malloc(strlen(name ? name : "") + 1);
    if (!c->name) { free(c); return NULL; }
    strcpy(c->name, name ? name : "");
    c->env = env;
    c->logger = logger;
    c->me = me;
    reset_data(c);
    return c;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources,
                                          fmi3Boolean visible, fmi3Boolean logging,
                                          fmi3InstanceEnvironment env, fmi3LogMessageCallback logger) {
    (void)resources; (void)visible; (void)logging;
    if (PLANT_ME_NX == 0) {
        if (logger) logger(env, fmi3Error, "logStatusError", "this FMU supports Co-Simulation only");
        return NULL;
    }
    return instantiate(name, token, env, logger, 1);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
                                         fmi3Boolean visible, fmi3Boolean logging,
                                         fmi3Boolean event_mode, fmi3Boolean early_return,
                                         const fmi3ValueReference required[], size_t n_required,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback logger,
                                         fmi3IntermediateUpdateCallback update) {
    (void)resources; (void)visible; (void)logging; (void)early_return; (void)required;
    (void)n_required; (void)update;
    if (event_mode) {
        if (logger) logger(env, fmi3Error, "logStatusError", "this FMU has no event mode (hasEventMode=false)");
        return NULL;
    }
    return instantiate(name, token, env, logger, 0);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String res,
                                               fmi3Boolean visible, fmi3Boolean logging,
                                               fmi3InstanceEnvironment env, fmi3LogMessageCallback logger,
                                               fmi3ClockUpdateCallback clock, fmi3LockPreemptionCallback lock,
                                               fmi3UnlockPreemptionCallback unlock) {
    (void)name; (void)token; (void)res; (void)visible; (void)logging; (void)clock; (void)lock; (void)unlock;
    if (logger) logger(env, fmi3Error, "logStatusError", "this FMU has no Scheduled Execution interface");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance inst) {
    Instance *c = (Instance *)inst;
    if (!c) return;
    free(c->name);
    free(c);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance inst, fmi3Boolean tol_defined, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stop_defined, fmi3Float64 stop) {
    Instance *c = (Instance *)inst;
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    c->time = start;
    c->mode = MODE_INIT;
    c->stale = 1;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance inst) {
    Instance *c = (Instance *)inst;
    char msg[512] = "";
    if (plant_check_parameters(&c->d, msg, sizeof msg)) {
        c->mode = MODE_ERROR;
        return fmi3_shell_fail(c, msg);
    }
    c->stale = 1;
    c->mode = MODE_STEP;
    return refresh(c);
}

fmi3Status fmi3EnterEventMode(fmi3Instance inst) { (void)inst; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance inst) { ((Instance *)inst)->mode = MODE_TERMINATED; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance inst) { reset_data((Instance *)inst); return fmi3OK; }

/* ---------------------------------------------------------------- values */
fmi3Status fmi3GetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 value[], size_t nv) {
    Instance *c = (Instance *)inst;
    size_t i;
    if (nv != nvr) return fmi3_shell_fail(c, "fmi3GetFloat64: one value per value reference (no arrays)");
    if (nvr && c->mode == MODE_INIT && refresh(c) != fmi3OK) return fmi3Error;
    if (nvr && me_refresh(c, vr, nvr) != fmi3OK) return fmi3Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] == VR_TIME) { value[i] = c->time; continue; }
        if (vr[i] > VR_TIME || PLANT_SETTABLE[vr[i]] == 2) {
            log_msg(c, fmi3Error, "no Float64 variable with value reference %u", vr[i]);
            return fmi3Error;
        }
        value[i] = c->d.r[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 value[], size_t nv) {
    Instance *c = (Instance *)inst;
    size_t i;
    if (nv != nvr) return fmi3_shell_fail(c, "fmi3SetFloat64: one value per value reference (no arrays)");
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= VR_TIME || PLANT_SETTABLE[vr[i]] != 1) {
            log_msg(c, fmi3Error, "value reference %u cannot be set", vr[i]);
            return fmi3Error;
        }
        c->d.r[vr[i]] = value[i];
    }
    if (nvr && c->mode == MODE_INIT) c->stale = 1;
    if (nvr) c->dirty = 1;
    return fmi3OK;
}

static int is_string(fmi3ValueReference vr) { return vr < VR_TIME && PLANT_SETTABLE[vr] == 2; }

fmi3Status fmi3GetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String value[], size_t nv) {
    size_t i;
    if (nv != nvr) return fmi3_shell_fail((Instance *)inst, "fmi3GetString: one value per value reference");
    for (i = 0; i < nvr; i++) {
        if (!is_string(vr[i])) return fmi3_shell_fail((Instance *)inst, "this FMU has no such String variable");
        value[i] = "";
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String value[], size_t nv) {
    size_t i;
    if (nv != nvr) return fmi3_shell_fail((Instance *)inst, "fmi3SetString: one value per value reference");
    for (i = 0; i < nvr; i++) {
        if (!is_string(vr[i])) return fmi3_shell_fail((Instance *)inst, "this FMU has no such String variable");
        if (value[i] && value[i][0]) {
            log_msg((Instance *)inst, fmi3Error, "String parameter %u = '%s': this compiled FMU "
                    "takes only \"\" (use the plant's pythonfmu FMU)", vr[i], value[i]);
            return fmi3Error;
        }
    }
    return fmi3OK;
}

/* ---------------------------------------------------------------- FMU state (plant_state.c) */
fmi3Status fmi3GetFMUState(fmi3Instance inst, fmi3FMUState *state) {
    Instance *c = (Instance *)inst;
    PlantState *s = plant_state_save((PlantState *)*state, &c->d, c->stale, c->time);
    if (!s) return fmi3Error;
    *state = s;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance inst, fmi3FMUState state) {
    Instance *c = (Instance *)inst;
    if (plant_state_load((const PlantState *)state, &c->d, &c->stale, &c->time)) return fmi3Error;
    c->dirty = 1;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance inst, fmi3FMUState *state) {
    (void)inst;
    plant_state_free(state);
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance inst, fmi3FMUState state, size_t *size) {
    (void)inst; (void)state;
    *size = sizeof(PlantState);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance inst, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
    (void)inst;
    return plant_state_serialize((const PlantState *)state, bytes, size) ? fmi3Error : fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance inst, const fmi3Byte bytes[], size_t size, fmi3FMUState *state) {
    PlantState *s = plant_state_deserialize(bytes, size);
    if (!s) {
        log_msg((Instance *)inst, fmi3Error, "serialized state of %lu bytes, expected %lu",
                (unsigned long)size, (unsigned long)sizeof(PlantState));
        return fmi3Error;
    }
    *state = s;
    return fmi3OK;
}

/* ---------------------------------------------------------------- discrete states (none) */
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance inst) { (void)inst; return fmi3OK; }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance inst, fmi3Boolean *need_update, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals_changed, fmi3Boolean *values_changed,
                                    fmi3Boolean *next_defined, fmi3Float64 *next_time) {
    Instance *c = (Instance *)inst;
    double next = 0.0;
    int defined = c->me && plant_me_event(&c->d, c->time, &next);
    if (c->me) c->dirty = 1;
    *need_update = *terminate = *nominals_changed = *values_changed = fmi3False;
    *next_defined = defined ? fmi3True : fmi3False;
    *next_time = next;
    return fmi3OK;
}

/* ---------------------------------------------------------------- Co-Simulation */
fmi3Status fmi3EnterStepMode(fmi3Instance inst) { (void)inst; return fmi3OK; }

fmi3Status fmi3DoStep(fmi3Instance inst, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_prior,
                      fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early,
                      fmi3Float64 *last) {
    Instance *c = (Instance *)inst;
    char msg[512] = "";
    (void)no_prior;
    *event = *terminate = *early = fmi3False;
    *last = c->time;
    if (c->mode != MODE_STEP || c->me) return fmi3_shell_fail(c, "fmi3DoStep outside step mode");
    if (!(h >= 0.0)) {
        log_msg(c, fmi3Error, "negative step size %g s", h);
        return fmi3Error;
    }
    if (plant_do_step(&c->d, t, h, msg, sizeof msg)) return fmi3_shell_fail(c, msg);
    if (h > 0.0) c->d.stepped = 1;
    c->time = *last = t + h;
    c->dirty = 1;
    return fmi3OK;
}

/* ---------------------------------------------------------------- Model Exchange */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance inst) { (void)inst; return fmi3OK; }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance inst, fmi3Boolean no_prior, fmi3Boolean *event,
                                       fmi3Boolean *terminate) {
    (void)inst; (void)no_prior;
    *event = *terminate = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance inst, fmi3Float64 t) { ((Instance *)inst)->time = t; return fmi3OK; }

static fmi3Status me_size(Instance *c, size_t n) {
    if (c->me && n == (size_t)PLANT_ME_NX) return fmi3OK;
    log_msg(c, fmi3Error, "%lu continuous states asked, this FMU has %d", (unsigned long)n,
            c->me ? PLANT_ME_NX : 0);
    return fmi3Error;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance inst, const fmi3Float64 x[], size_t n) {
    Instance *c = (Instance *)inst;
    if (me_size(c, n) != fmi3OK) return fmi3Error;
    plant_me_set_states(&c->d, x);
    c->dirty = 1;
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance inst, fmi3Float64 x[], size_t n) {
    Instance *c = (Instance *)inst;
    if (me_size(c, n) != fmi3OK) return fmi3Error;
    if (c->mode == MODE_INIT && refresh(c) != fmi3OK) return fmi3Error;
    plant_me_get_states(&c->d, x);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance inst, fmi3Float64 dx[], size_t n) {
    Instance *c = (Instance *)inst;
    if (me_size(c, n) != fmi3OK) return fmi3Error;
    if (c->mode == MODE_INIT && refresh(c) != fmi3OK) return fmi3Error;
    return me_update(c, dx);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance inst, fmi3Float64 z[], size_t n) {
    (void)z; return n ? fmi3_shell_fail((Instance *)inst, "this FMU has no event indicators") : fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance inst, fmi3Float64 x[], size_t n) {
    size_t i;
    if (me_size((Instance *)inst, n) != fmi3OK) return fmi3Error;
    for (i = 0; i < n; i++) x[i] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance inst, size_t *n) { (void)inst; *n = 0; return fmi3OK; }

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance inst, size_t *n) {
    *n = ((Instance *)inst)->me ? (size_t)PLANT_ME_NX : 0;
    return fmi3OK;
}
