/* FMI 3.0 clocked test model, written for the clock tests (tests/test_fmi3_clocks.py,
   tests/test_fmi3_scheduled.py): one binary with two interfaces, Co-Simulation with event mode
   and Scheduled Execution.

   It follows the schedule that the Reference FMUs' `Clocks` model documents in its model
   description (github.com/modelica/Reference-FMUs, Clocks/FMI3.xml), written anew here:
   - inClock1 (periodic: intervalDecimal, shiftDecimal in the XML) runs partition 1: inClock1Ticks += 1,
     u_sampled := u (a clocked Float64 input), and on its 5th tick sets the countdown clock
     inClock3's interval to 0 (fmi3IntervalChanged);
   - inClock2 (triggered by the importer, or by another FMU's output clock) runs partition 2:
     inClock2Ticks += 1, result2 += input2 (a clocked Int32 input);
   - inClock3 (countdown) runs partition 3: inClock3Ticks += 1, output3 := 1000;
   - every partition adds one to totalInClockTicks and records its activation time in last_tick; outClock
     (an output clock) ticks at the instants where totalInClockTicks reaches a multiple of 5.
   Partitions of one instant run in priority order (inClock1, inClock2, inClock3).

   Co-Simulation: instantiated with eventModeUsed (refused otherwise); in event mode the importer
   sets the input clocks (fmi3SetClock) and fmi3UpdateDiscreteStates runs their partitions;
   fmi3DoStep only advances time, except that with the parameter event_at > 0 it returns early
   there once (eventHandlingNeeded), and the event ticks outClock (an output clock ticking inside
   a communication step, which the importer refuses).  Scheduled Execution: fmi3ActivateModelPartition runs one
   partition and calls clockUpdate when inClock3's interval or outClock changed.
   Value references: 0 time, 1-3 inClock1-3, 4 outClock, 10-13 inClock1Ticks-inClock3Ticks and totalInClockTicks, 14 result2,
   15 input2, 16 output3 (Int32), 20 u, 21 u_sampled, 22 last_tick, 23 event_at (Float64). */
#define NO_EVENT_INDICATORS
#include "fmi3_base.h"

enum { VR_TIME = 0, VR_CLOCK1 = 1, VR_CLOCK2, VR_CLOCK3, VR_OUTCLOCK,
       VR_TICKS1 = 10, VR_TICKS2, VR_TICKS3, VR_TOTAL, VR_RESULT2, VR_INPUT2, VR_OUTPUT3,
       VR_U = 20, VR_U_SAMPLED, VR_LAST_TICK, VR_EVENT_AT };

typedef struct {
    Base b;
    fmi3ClockUpdateCallback clock_update;  /* Scheduled Execution only */
    int active[3];                         /* Co-Simulation: input clocks set in event mode */
    int ticks[3], total, result2, input2, output3, out_clock, cd_qualifier;
    double cd_interval, u, u_sampled, last_tick, event_at;
    int event_pending, event_done;
} Clocks;

static void partition(Clocks *m, int k, double t) {
    m->ticks[k]++;
    m->total++;
    m->last_tick = t;
    if (k == 0) {
        m->u_sampled = m->u;
        if (m->ticks[0] == 5) { m->cd_interval = 0.0; m->cd_qualifier = fmi3IntervalChanged; }
    } else if (k == 1) {
        m->result2 += m->input2;
    } else {
        m->output3 = 1000;
    }
    if (m->total % 5 == 0) m->out_clock = 1;
}

static Clocks *make(fmi3String token, fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                    fmi3LogMessageCallback log) {
    Clocks *m = base_new(sizeof(Clocks), token, loggingOn, env, log);
    if (m) m->cd_qualifier = fmi3IntervalNotYetKnown;
    return m;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)instanceName; (void)resourcePath; (void)visible; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    if (!eventModeUsed) {
        if (log) log(env, fmi3Error, "logStatusError", "clocks need eventModeUsed = true");
        return NULL;
    }
    return make(instantiationToken, loggingOn, env, log);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback log,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)resourcePath; (void)visible; (void)lockPreemption;
    (void)unlockPreemption;
    Clocks *m = make(instantiationToken, loggingOn, env, log);
    if (m) m->clock_update = clockUpdate;
    return m;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Clocks *m = instance;
    m->b.initialized = 1;
    m->b.event_mode = 1;  /* Co-Simulation with eventModeUsed: Event Mode follows */
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    Clocks *m = instance;
    if (!m->b.event_mode) { say(m, fmi3Error, "logStatusError", "fmi3EnterStepMode outside event mode"); return fmi3Error; }
    m->b.event_mode = 0;
    return fmi3OK;
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Clock values[]) {
    Clocks *m = instance;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] < VR_CLOCK1 || vr[i] > VR_CLOCK3) return bad_vr(m, vr[i], "is not an input clock");
        if (!m->b.event_mode) return bad_vr(m, vr[i], "set outside event mode");
        m->active[vr[i] - VR_CLOCK1] = values[i] ? 1 : 0;
    }
    return fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Clock values[]) {
    Clocks *m = instance;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_OUTCLOCK) return bad_vr(m, vr[i], "is not an output clock");
        values[i] = m->out_clock ? fmi3ClockActive : fmi3ClockInactive;
        m->out_clock = 0;
    }
    return fmi3OK;
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    Clocks *m = instance;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_CLOCK3) return bad_vr(m, vr[i], "has no interval to get");
        qualifiers[i] = m->cd_qualifier;
        intervals[i] = m->cd_interval;
        if (m->cd_qualifier == fmi3IntervalChanged) m->cd_qualifier = fmi3IntervalUnchanged;
    }
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsChanged,
                                    fmi3Boolean *valuesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    Clocks *m = instance;
    *valuesChanged = fmi3False;
    if (m->event_pending) { m->out_clock = 1; m->event_pending = 0; *valuesChanged = fmi3True; }
    for (int k = 0; k < 3; k++) {
        if (m->active[k]) { partition(m, k, m->b.time); m->active[k] = 0; *valuesChanged = fmi3True; }
    }
    *discreteStatesNeedUpdate = fmi3False; *terminateSimulation = fmi3False;
    *nominalsChanged = fmi3False; *nextEventTimeDefined = fmi3False; *nextEventTime = 0.0;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 step,
                      fmi3Boolean noSetFMUStatePriorToCurrentCommunicationPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Clocks *m = instance;
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    if (m->b.event_mode) { say(m, fmi3Error, "logStatusError", "fmi3DoStep in event mode"); return fmi3Error; }
    m->b.time = t + step;
    *eventHandlingNeeded = fmi3False; *terminateSimulation = fmi3False; *earlyReturn = fmi3False;
    if (m->event_at > 0 && !m->event_done && t < m->event_at && m->event_at < t + step) {
        m->b.time = m->event_at;
        m->event_done = m->event_pending = 1;
        *eventHandlingNeeded = fmi3True; *earlyReturn = fmi3True;
    }
    *lastSuccessfulTime = m->b.time;
    return fmi3OK;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    Clocks *m = instance;
    if (clockReference < VR_CLOCK1 || clockReference > VR_CLOCK3)
        return bad_vr(m, clockReference, "is not an input clock");
    m->b.time = activationTime;
    partition(m, (int)(clockReference - VR_CLOCK1), activationTime);
    if ((m->cd_qualifier == fmi3IntervalChanged || m->out_clock) && m->clock_update)
        m->clock_update(m->b.env);
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t nValues) {
    Clocks *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_TICKS1: case VR_TICKS2: case VR_TICKS3: values[i] = m->ticks[vr[i] - VR_TICKS1]; break;
        case VR_TOTAL: values[i] = m->total; break;
        case VR_RESULT2: values[i] = m->result2; break;
        case VR_INPUT2: values[i] = m->input2; break;
        case VR_OUTPUT3: values[i] = m->output3; break;
        default: return bad_vr(m, vr[i], "is unknown");
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t nValues) {
    Clocks *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_INPUT2) return bad_vr(m, vr[i], "cannot be set");
        m->input2 = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    Clocks *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        switch (vr[i]) {
        case VR_TIME: values[i] = m->b.time; break;
        case VR_U: values[i] = m->u; break;
        case VR_U_SAMPLED: values[i] = m->u_sampled; break;
        case VR_LAST_TICK: values[i] = m->last_tick; break;
        case VR_EVENT_AT: values[i] = m->event_at; break;
        default: return bad_vr(m, vr[i], "is unknown");
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Clocks *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_U) m->u = values[i];
        else if (vr[i] == VR_EVENT_AT && !m->b.initialized) m->event_at = values[i];
        else return bad_vr(m, vr[i], "cannot be set");
    }
    return fmi3OK;
}
