/* FMI 3.0 Model Exchange "Thermostat", written for the cosim tests: a discrete input, state
   events with hysteresis and time events.

   der(T) = -k (T - T_amb) + heater * level * p_unit   (T in degC, k in 1/s)
   heater (Boolean output, a discrete state) switches on when T falls to T_low and off when it
   rises to T_high: state events of the indicator z = heater ? T_high - T : T - T_low.
   level (Int32 input, discrete) may only change before initialisation or in event mode, as FMI 3
   requires of discrete inputs; a change in continuous-time mode is refused (fmi3Error) unless the
   parameter strict is false (fmpy's simulate_fmu sets discrete inputs in the root function too);
   setting the value it already has is always accepted.
   count (Int32 output) counts the samples k * period, k >= 1: time events (nextEventTime).
   Value references: 0 time, 1 T, 2 der(T), 3 heater, 4 level, 5 count, 6 k, 7 T_amb, 8 p_unit,
   9 T_low, 10 T_high, 11 period, 12 T0, 13 strict (Boolean). */
#include <math.h>

#include "fmi3_base.h"

enum { VR_TIME, VR_T, VR_DT, VR_HEATER, VR_LEVEL, VR_COUNT, VR_K, VR_TAMB, VR_PUNIT, VR_TLOW,
       VR_THIGH, VR_PERIOD, VR_T0, VR_STRICT };

typedef struct {
    Base b;
    double T, k, T_amb, p_unit, T_low, T_high, period, T0;
    int heater, level, count, strict;
} Thermostat;

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback log) {
    (void)instanceName; (void)resourcePath; (void)visible;
    Thermostat *m = base_new(sizeof(Thermostat), instantiationToken, loggingOn, env, log);
    if (!m) return NULL;
    m->k = 0.5; m->T_amb = 10.0; m->p_unit = 2.0; m->T_low = 19.0; m->T_high = 21.0;
    m->period = 0.3; m->T0 = 20.0; m->level = 1; m->strict = 1;
    return m;
}

static double der_T(const Thermostat *m) {
    return -m->k * (m->T - m->T_amb) + (m->heater ? m->level * m->p_unit : 0.0);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Thermostat *m = instance;
    m->T = m->T0;
    m->heater = m->T < m->T_low;
    m->b.initialized = 1;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    Thermostat *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_TIME: values[i] = m->b.time; break;
        case VR_T: values[i] = m->T; break;
        case VR_DT: values[i] = der_T(m); break;
        case VR_K: values[i] = m->k; break;
        case VR_TAMB: values[i] = m->T_amb; break;
        case VR_PUNIT: values[i] = m->p_unit; break;
        case VR_TLOW: values[i] = m->T_low; break;
        case VR_THIGH: values[i] = m->T_high; break;
        case VR_PERIOD: values[i] = m->period; break;
        case VR_T0: values[i] = m->T0; break;
        default: return bad_vr(m, vr[i], "is not a Float64");
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Thermostat *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (m->b.initialized) return bad_vr(m, vr[i], "is a fixed parameter");
        switch (vr[i]) {
        case VR_K: m->k = values[i]; break;
        case VR_TAMB: m->T_amb = values[i]; break;
        case VR_PUNIT: m->p_unit = values[i]; break;
        case VR_TLOW: m->T_low = values[i]; break;
        case VR_THIGH: m->T_high = values[i]; break;
        case VR_PERIOD: m->period = values[i]; break;
        case VR_T0: m->T0 = values[i]; break;
        default: return bad_vr(m, vr[i], "cannot be set");
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
    Thermostat *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_LEVEL) values[i] = m->level;
        else if (vr[i] == VR_COUNT) values[i] = m->count;
        else return bad_vr(m, vr[i], "is not an Int32");
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t nValues) {
    Thermostat *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_LEVEL) return bad_vr(m, vr[i], "cannot be set");
        if (m->strict && !m->b.event_mode && values[i] != m->level) {
            say(m, fmi3Error, "logStatusError",
                "level is a discrete input: it can only be set in initialization mode or event mode");
            return fmi3Error;
        }
        m->level = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t nValues) {
    Thermostat *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_HEATER) values[i] = m->heater;
        else if (vr[i] == VR_STRICT) values[i] = m->strict;
        else return bad_vr(m, vr[i], "is not a Boolean");
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
    Thermostat *m = instance;
    if (nvr != 1 || nValues != 1 || vr[0] != VR_STRICT || m->b.initialized)
        return bad_vr(m, vr[0], "cannot be set");
    m->strict = values[0];
    return fmi3OK;
}

static double next_sample(const Thermostat *m) { return (m->count + 1) * m->period; }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *needUpdate,
                                    fmi3Boolean *terminate, fmi3Boolean *nominalsChanged,
                                    fmi3Boolean *valuesChanged, fmi3Boolean *nextDefined,
                                    fmi3Float64 *nextTime) {
    Thermostat *m = instance;
    *needUpdate = *terminate = *nominalsChanged = *valuesChanged = fmi3False;
    if (m->b.time >= next_sample(m) - 1e-9 * (1.0 + m->b.time)) m->count++;
    if (!m->heater && m->T <= m->T_low + 1e-9) m->heater = 1;
    else if (m->heater && m->T >= m->T_high - 1e-9) m->heater = 0;
    *nextDefined = fmi3True;
    *nextTime = next_sample(m);
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
    if (nx != 1) return bad_vr(instance, (fmi3ValueReference)nx, "is not the number of states");
    x[0] = ((Thermostat *)instance)->T;
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t nx) {
    if (nx != 1) return bad_vr(instance, (fmi3ValueReference)nx, "is not the number of states");
    ((Thermostat *)instance)->T = x[0];
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 dx[], size_t nx) {
    if (nx != 1) return bad_vr(instance, (fmi3ValueReference)nx, "is not the number of states");
    dx[0] = der_T(instance);
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 z[], size_t nz) {
    Thermostat *m = instance;
    if (nz != 1) return bad_vr(m, (fmi3ValueReference)nz, "is not the number of event indicators");
    z[0] = m->heater ? m->T_high - m->T : m->T - m->T_low;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *n) { (void)instance; *n = 1; return fmi3OK; }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) { (void)instance; *n = 1; return fmi3OK; }
