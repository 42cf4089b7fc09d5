/* FMI 3.0 Model Exchange "StateSpace", written for the cosim tests: arrays sized by a structural
   parameter.

   der(x) = A x + u, y = x, with n states (structural parameter n, 1 <= n <= MAXN, settable
   before initialisation), A an n x n matrix (row-major), x0, u and x vectors of n elements.
   Value references: 0 time, 1 n (UInt64), 2 A, 3 x0, 4 x, 5 der(x), 6 u.
   fmi3Get/SetFloat64 serialise each array variable's elements in turn (row-major). */
#define NO_EVENT_INDICATORS
#include "fmi3_base.h"

#define MAXN 8

enum { VR_TIME, VR_N, VR_A, VR_X0, VR_X, VR_DX, VR_U };

typedef struct {
    Base b;
    size_t n;
    double A[MAXN * MAXN], x0[MAXN], x[MAXN], u[MAXN];
} StateSpace;

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback log) {
    (void)instanceName; (void)resourcePath; (void)visible;
    StateSpace *m = base_new(sizeof(StateSpace), instantiationToken, loggingOn, env, log);
    if (!m) return NULL;
    m->n = 2;
    m->A[0] = -1.0; m->A[3] = -2.0;  /* diag(-1, -2) for n = 2 (the XML start values) */
    m->x0[0] = m->x0[1] = 1.0;
    return m;
}

static void derivatives(const StateSpace *m, double dx[]) {
    for (size_t i = 0; i < m->n; i++) {
        dx[i] = m->u[i];
        for (size_t j = 0; j < m->n; j++) dx[i] += m->A[i * m->n + j] * m->x[j];
    }
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    StateSpace *m = instance;
    memcpy(m->x, m->x0, sizeof m->x);
    m->b.initialized = 1;
    return fmi3OK;
}

/* the array behind a Float64 value reference and its number of elements (NULL if none) */
static double *float_array(StateSpace *m, fmi3ValueReference vr, size_t *size, double *scratch) {
    switch (vr) {
    case VR_TIME: *size = 1; scratch[0] = m->b.time; return scratch;
    case VR_A: *size = m->n * m->n; return m->A;
    case VR_X0: *size = m->n; return m->x0;
    case VR_X: *size = m->n; return m->x;
    case VR_DX: *size = m->n; derivatives(m, scratch); return scratch;
    case VR_U: *size = m->n; return m->u;
    default: return NULL;
    }
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    StateSpace *m = instance;
    double scratch[MAXN];
    size_t k = 0, size;
    for (size_t i = 0; i < nvr; i++) {
        double *a = float_array(m, vr[i], &size, scratch);
        if (!a) return bad_vr(m, vr[i], "is not a Float64");
        if (k + size > nValues) return bad_vr(m, vr[i], "needs more values than given");
        memcpy(values + k, a, size * sizeof(double));
        k += size;
    }
    return k == nValues ? fmi3OK : bad_vr(m, 0, "nValues does not match the arrays");
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    StateSpace *m = instance;
    double scratch[MAXN];
    size_t k = 0, size;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_U && vr[i] != VR_A && vr[i] != VR_X0) return bad_vr(m, vr[i], "cannot be set");
        if (m->b.initialized && vr[i] != VR_U) return bad_vr(m, vr[i], "is fixed");
        double *a = float_array(m, vr[i], &size, scratch);
        if (k + size > nValues) return bad_vr(m, vr[i], "needs more values than given");
        memcpy(a, values + k, size * sizeof(double));
        k += size;
    }
    return k == nValues ? fmi3OK : bad_vr(m, 0, "nValues does not match the arrays");
}

fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         fmi3UInt64 values[], size_t nValues) {
    StateSpace *m = instance;
    if (nvr != 1 || nValues != 1 || vr[0] != VR_N) return bad_vr(m, vr[0], "is not n");
    values[0] = m->n;
    return fmi3OK;
}

fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                         const fmi3UInt64 values[], size_t nValues) {
    StateSpace *m = instance;
    if (nvr != 1 || nValues != 1 || vr[0] != VR_N) return bad_vr(m, vr[0], "is not n");
    if (m->b.initialized) return bad_vr(m, VR_N, "is a structural parameter, fixed after initialisation");
    if (values[0] < 1 || values[0] > MAXN) return bad_vr(m, VR_N, "must be in 1 ... 8");
    m->n = values[0];
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *needUpdate,
                                    fmi3Boolean *terminate, fmi3Boolean *nominalsChanged,
                                    fmi3Boolean *valuesChanged, fmi3Boolean *nextDefined,
                                    fmi3Float64 *nextTime) {
    (void)instance;
    *needUpdate = *terminate = *nominalsChanged = *valuesChanged = *nextDefined = fmi3False;
    *nextTime = 0.0;
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 x[], size_t nx) {
    StateSpace *m = instance;
    if (nx != m->n) return bad_vr(m, (fmi3ValueReference)nx, "is not the number of states");
    memcpy(x, m->x, nx * sizeof(double));
    return fmi3OK;
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 x[], size_t nx) {
    StateSpace *m = instance;
    if (nx != m->n) return bad_vr(m, (fmi3ValueReference)nx, "is not the number of states");
    memcpy(m->x, x, nx * sizeof(double));
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 dx[], size_t nx) {
    StateSpace *m = instance;
    if (nx != m->n) return bad_vr(m, (fmi3ValueReference)nx, "is not the number of states");
    derivatives(m, dx);
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *n) {
    *n = ((StateSpace *)instance)->n;
    return fmi3OK;
}
