/* FMI 3.0 Co-Simulation "AllTypes", written for the cosim tests: a feedthrough of every FMI 3
   variable type.  For each type T in Float32, Float64, Int8, UInt8, Int16, UInt16, Int32, UInt32,
   Int64, UInt64, Boolean, String, Binary and Enumeration (an Int64) there is an input u_T
   (value reference 10 k + 1) and an output y_T = u_T (10 k + 2), k = 0 ... 13 in that order.
   Values are copied when set, so y_T reads the input just written (direct feedthrough). */
#include "fmi3_base.h"

#define MAXLEN 256

typedef struct {
    Base b;
    fmi3Float32 f32; fmi3Float64 f64;
    fmi3Int8 i8; fmi3UInt8 u8; fmi3Int16 i16; fmi3UInt16 u16;
    fmi3Int32 i32; fmi3UInt32 u32; fmi3Int64 i64; fmi3UInt64 u64;
    fmi3Boolean bo; char str[MAXLEN]; fmi3Byte bin[MAXLEN]; size_t bin_size; fmi3Int64 en;
} AllTypes;

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible,
                                         fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)instanceName; (void)resourcePath; (void)visible; (void)eventModeUsed;
    (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    AllTypes *m = base_new(sizeof(AllTypes), instantiationToken, loggingOn, env, log);
    if (m) m->en = 1;
    return m;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ((Base *)instance)->initialized = 1;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    AllTypes *m = instance;
    (void)noSetPrior;
    m->b.time = t + h;
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    *lastSuccessfulTime = m->b.time;
    return fmi3OK;
}

/* get/set of a numeric type stored in `field`, type index k (value references 10 k + 1, 10 k + 2) */
#define NUMERIC(T, field, k)                                                                       \
fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,            \
                      fmi3##T values[], size_t nValues) {                                          \
    AllTypes *m = instance;                                                                        \
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");                                 \
    for (size_t i = 0; i < nvr; i++) {                                                             \
        if (vr[i] != 10 * (k) + 1 && vr[i] != 10 * (k) + 2) return bad_vr(m, vr[i], "is not " #T); \
        values[i] = m->field;                                                                      \
    }                                                                                              \
    return fmi3OK;                                                                                 \
}                                                                                                  \
fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,            \
                      const fmi3##T values[], size_t nValues) {                                    \
    AllTypes *m = instance;                                                                        \
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");                                 \
    for (size_t i = 0; i < nvr; i++) {                                                             \
        if (vr[i] != 10 * (k) + 1) return bad_vr(m, vr[i], "cannot be set as " #T);               \
        m->field = values[i];                                                                      \
    }                                                                                              \
    return fmi3OK;                                                                                 \
}

NUMERIC(Float32, f32, 0)
NUMERIC(Float64, f64, 1)
NUMERIC(Int8, i8, 2)
NUMERIC(UInt8, u8, 3)
NUMERIC(Int16, i16, 4)
NUMERIC(UInt16, u16, 5)
NUMERIC(Int32, i32, 6)
NUMERIC(UInt32, u32, 7)
NUMERIC(Boolean, bo, 10)

/* Int64 carries two variables: Int64 (k = 8) and Enumeration (k = 13) */
fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int64 values[], size_t nValues) {
    AllTypes *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 81 || vr[i] == 82) values[i] = m->i64;
        else if (vr[i] == 131 || vr[i] == 132) values[i] = m->en;
        else return bad_vr(m, vr[i], "is not Int64");
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int64 values[], size_t nValues) {
    AllTypes *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == 81) m->i64 = values[i];
        else if (vr[i] == 131) {
            if (values[i] < 1 || values[i] > 3) return bad_vr(m, vr[i], "is not an item of Mode");
            m->en = values[i];
        } else return bad_vr(m, vr[i], "cannot be set as Int64");
    }
    return fmi3OK;
}

fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3UInt64 values[], size_t nValues) {
    AllTypes *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 91 && vr[i] != 92) return bad_vr(m, vr[i], "is not UInt64");
        values[i] = m->u64;
    }
    return fmi3OK;
}

fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3UInt64 values[], size_t nValues) {
    AllTypes *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 91) return bad_vr(m, vr[i], "cannot be set as UInt64");
        m->u64 = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3String values[], size_t nValues) {
    AllTypes *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 111 && vr[i] != 112) return bad_vr(m, vr[i], "is not String");
        values[i] = m->str;
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3String values[], size_t nValues) {
    AllTypes *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 111) return bad_vr(m, vr[i], "cannot be set as String");
        if (strlen(values[i]) >= MAXLEN) return bad_vr(m, vr[i], "string too long");
        strcpy(m->str, values[i]);
    }
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    AllTypes *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 121 && vr[i] != 122) return bad_vr(m, vr[i], "is not Binary");
        values[i] = m->bin;
        valueSizes[i] = m->bin_size;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    AllTypes *m = instance;
    if (nValues != nvr) return bad_vr(m, 0, "array sizes differ");
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != 121) return bad_vr(m, vr[i], "cannot be set as Binary");
        if (valueSizes[i] > MAXLEN) return bad_vr(m, vr[i], "binary too long");
        memcpy(m->bin, values[i], valueSizes[i]);
        m->bin_size = valueSizes[i];
    }
    return fmi3OK;
}
