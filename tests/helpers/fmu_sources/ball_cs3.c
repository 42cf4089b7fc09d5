/* FMI 3.0 Co-Simulation bouncing ball with event mode, written for the event-mode tests
   (tests/test_fmi3_event_mode.py).

   h'' = -g between bounces, integrated exactly (parabolas); at h = 0 with v < 0 the ball bounces,
   v := -e v, and rests once the rebound speed is below v_min.  Instantiated with eventModeUsed
   and earlyReturnAllowed, fmi3DoStep stops at a bounce (h = 0, v before the reset), returns
   early with eventHandlingNeeded, and the bounce is done by fmi3UpdateDiscreteStates in event
   mode; otherwise the FMU bounces inside doStep.  `bounces_by_importer` counts the bounces done
   in event mode.  Value references: 0 time, 1 h, 2 v (outputs), 3 g, 4 e, 5 h0, 6 v_min
   (parameters), 7 bounces_by_importer (Int32 output). */
#define NO_EVENT_INDICATORS
#include <math.h>
#include "fmi3_base.h"

enum { VR_TIME, VR_H, VR_V, VR_G, VR_E, VR_H0, VR_VMIN, VR_COUNT };

typedef struct {
    Base b;
    double h, v, g, e, h0, v_min;
    int event_mode_used, resting, pending, count;
} Ball;

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)instanceName; (void)resourcePath; (void)visible; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    Ball *m = base_new(sizeof(Ball), instantiationToken, loggingOn, env, log);
    if (!m) return NULL;
    m->g = 9.81; m->e = 0.8; m->h0 = 1.0; m->v_min = 0.1;
    m->event_mode_used = eventModeUsed && earlyReturnAllowed;
    return m;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Ball *m = instance;
    m->h = m->h0; m->v = 0.0;
    m->b.initialized = 1; m->b.event_mode = 0;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { ((Base *)instance)->event_mode = 0; return fmi3OK; }

static void bounce(Ball *m) {
    m->v = -m->e * m->v;
    if (m->v < m->v_min) { m->v = 0.0; m->resting = 1; }
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsChanged,
                                    fmi3Boolean *valuesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    Ball *m = instance;
    *valuesChanged = fmi3False;
    if (m->pending) { bounce(m); m->pending = 0; m->count++; *valuesChanged = fmi3True; }
    *discreteStatesNeedUpdate = fmi3False; *terminateSimulation = fmi3False;
    *nominalsChanged = fmi3False; *nextEventTimeDefined = fmi3False; *nextEventTime = 0.0;
    return fmi3OK;
}

/* time from now to the next contact (h = 0, falling), or INFINITY */
static double to_contact(const Ball *m) {
    if (m->resting) return INFINITY;
    double disc = m->v * m->v + 2.0 * m->g * m->h;
    double tau = (m->v + sqrt(disc)) / m->g;
    return tau > 1e-12 ? tau : INFINITY;
}

static void fly(Ball *m, double tau) {
    m->h += m->v * tau - 0.5 * m->g * tau * tau;
    m->v -= m->g * tau;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 step,
                      fmi3Boolean noSetFMUStatePriorToCurrentCommunicationPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Ball *m = instance;
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    double now = t, end = t + step;
    *eventHandlingNeeded = fmi3False; *terminateSimulation = fmi3False; *earlyReturn = fmi3False;
    while (now < end) {
        double tau = to_contact(m);
        if (now + tau > end) { if (!m->resting) fly(m, end - now); now = end; break; }
        fly(m, tau);
        m->h = 0.0;
        now += tau;
        if (m->event_mode_used) {
            m->pending = 1;
            *eventHandlingNeeded = fmi3True;
            *earlyReturn = now < end;
            break;
        }
        bounce(m);
    }
    m->b.time = now;
    *lastSuccessfulTime = now;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    Ball *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_TIME: values[i] = m->b.time; break;
        case VR_H: values[i] = m->b.initialized ? m->h : m->h0; break;
        case VR_V: values[i] = m->v; break;
        case VR_G: values[i] = m->g; break;
        case VR_E: values[i] = m->e; break;
        case VR_H0: values[i] = m->h0; break;
        case VR_VMIN: values[i] = m->v_min; break;
        default: return bad_vr(m, vr[i], "is unknown");
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Ball *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (m->b.initialized) return bad_vr(m, vr[i], "is fixed");
        switch (vr[i]) {
        case VR_G: m->g = values[i]; break;
        case VR_E: m->e = values[i]; break;
        case VR_H0: m->h0 = values[i]; break;
        case VR_VMIN: m->v_min = values[i]; break;
        default: return bad_vr(m, vr[i], "cannot be set");
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
    Ball *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_COUNT) return bad_vr(m, vr[i], "is unknown");
        values[i] = m->count;
    }
    return fmi3OK;
}
