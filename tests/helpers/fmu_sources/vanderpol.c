/* FMI 3.0 Model Exchange Van der Pol oscillator, written for the cosim tests and the ME benchmark.

   der(x0) = x1,  der(x1) = mu (1 - x0^2) x1 - x0 + u.
   No event indicators; a time event at stop_time (nextEventTime) where updateDiscreteStates
   asks the importer to terminate the simulation.
   Value references: 0 time, 1 x0, 2 der(x0), 3 x1, 4 der(x1), 5 mu, 6 u, 7 stop_time. */
#define NO_EVENT_INDICATORS
#include "fmi3_base.h"

enum { VR_TIME, VR_X0, VR_DX0, VR_X1, VR_DX1, VR_MU, VR_U, VR_STOP };

typedef struct {
    Base b;
    double x0, x1, mu, u, stop_time;
} VdP;

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback log) {
    (void)instanceName; (void)resourcePath; (void)visible;
    VdP *m = base_new(sizeof(VdP), instantiationToken, loggingOn, env, log);
    if (!m) return NULL;
    m->x0 = 2.0; m->x1 = 0.0; m->mu = 1.0; m->u = 0.0; m->stop_time = 1e30;
    return m;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ((Base *)instance)->initialized = 1;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    VdP *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_TIME: values[i] = m->b.time; break;
        case VR_X0: values[i] = m->x0; break;
        case VR_DX0: values[i] = m->x1; break;
        case VR_X1: values[i] = m->x1; break;
        case VR_DX1: values[i] = m->mu * (1.0 - m->x0 * m->x0) * m->x1 - m->x0 + m->u; break;
        case VR_MU: values[i] = m->mu; break;
        case VR_U: values[i] = m->u; break;
        case VR_STOP: values[i] = m->stop_time; break;
        default: return bad_vr(m, vr[i], "is unknown");
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    VdP *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (m->b.initialized && vr[i] != VR_U && vr[i] != VR_MU) return bad_vr(m, vr[i], "is not tunable");
        switch (vr[i]) {
        case VR_X0: m->x0 = values[i]; break;
        case VR_X1: m->x1 = values[i]; break;
        case VR_MU: m->mu = values[i]; break;
        case VR_U: m->u = values[i]; break;
        case VR_STOP: m->stop_time = values[i]; break;
        default: return bad_vr(m, vr[i], "cannot be set");
        }
    }
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *needUpdate,
                                    fmi3Boolean *terminate, fmi3Boolean *nominalsChanged,
                                    fmi3Boolean *valuesChanged, fmi3Boolean *nextDefined,
                                    fmi3Float64 *nextTime) {
    VdP *m = instance;
    *needUpdate = *nominalsChanged = *valuesChanged = fmi3False;
    *terminate = m->b.time >= m->stop_time - 1e-12;
    *nextDefined = m->stop_time < 1e30 && !*terminate;
    *nextTime = m->stop_time;
    if (*terminate) say(m, fmi3OK, "logEvents", "stop_time reached; please terminate");
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
    VdP *m = instance;
    if (nx != 2) return bad_vr(m, (fmi3ValueReference)nx, "is not the number of states");
    x[0] = m->x0; x[1] = m->x1;
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t nx) {
    VdP *m = instance;
    if (nx != 2) return bad_vr(m, (fmi3ValueReference)nx, "is not the number of states");
    m->x0 = x[0]; m->x1 = x[1];
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 dx[], size_t nx) {
    VdP *m = instance;
    if (nx != 2) return bad_vr(m, (fmi3ValueReference)nx, "is not the number of states");
    dx[0] = m->x1;
    dx[1] = m->mu * (1.0 - m->x0 * m->x0) * m->x1 - m->x0 + m->u;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) { (void)instance; *n = 2; return fmi3OK; }
