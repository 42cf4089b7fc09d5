/* The FMI 3.0 functions of what the plant shell's FMUs (fmi3_shell.c) do not have: variables of
   other types than Float64 and String, clocks, directional and adjoint derivatives, run-time
   dependencies, configuration mode.  A call asking for any of them is an error (logged); an empty
   one does nothing. */
#include "fmi3_shell.h"

#define fail fmi3_shell_fail

/* the variable types this FMU has none of: any non-empty call is an error */
#define NO_TYPE(NAME, CTYPE)                                                                   \
    fmi3Status fmi3Get##NAME(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,     \
                             CTYPE value[], size_t nv) {                                        \
        (void)vr; (void)value; (void)nv;                                                       \
        return nvr ? fail((Instance *)inst, "this FMU has no " #NAME " variables") : fmi3OK;   \
    }                                                                                          \
    fmi3Status fmi3Set##NAME(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,     \
                             const CTYPE value[], size_t nv) {                                  \
        (void)vr; (void)value; (void)nv;                                                       \
        return nvr ? fail((Instance *)inst, "this FMU has no " #NAME " variables") : fmi3OK;   \
    }
NO_TYPE(Float32, fmi3Float32)
NO_TYPE(Int8, fmi3Int8)
NO_TYPE(UInt8, fmi3UInt8)
NO_TYPE(Int16, fmi3Int16)
NO_TYPE(UInt16, fmi3UInt16)
NO_TYPE(Int32, fmi3Int32)
NO_TYPE(UInt32, fmi3UInt32)
NO_TYPE(Int64, fmi3Int64)
NO_TYPE(UInt64, fmi3UInt64)
NO_TYPE(Boolean, fmi3Boolean)

fmi3Status fmi3GetBinary(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         size_t sizes[], fmi3Binary value[], size_t nv) {
    (void)vr; (void)sizes; (void)value; (void)nv;
    return nvr ? fail((Instance *)inst, "this FMU has no Binary variables") : fmi3OK;
}
fmi3Status fmi3SetBinary(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                         const size_t sizes[], const fmi3Binary value[], size_t nv) {
    (void)vr; (void)sizes; (void)value; (void)nv;
    return nvr ? fail((Instance *)inst, "this FMU has no Binary variables") : fmi3OK;
}

/* ---------------------------------------------------------------- what this FMU does not have */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance inst, fmi3ValueReference vr, size_t *n) {
    (void)vr; (void)n;
    return fail((Instance *)inst, "no variable dependencies at run time (see the model description)");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance inst, fmi3ValueReference dep, size_t ed[],
                                       fmi3ValueReference ind[], size_t ei[], fmi3DependencyKind k[],
                                       size_t n) {
    (void)dep; (void)ed; (void)ind; (void)ei; (void)k; (void)n;
    return fail((Instance *)inst, "no variable dependencies at run time (see the model description)");
}
#define NO_DERIVATIVE(NAME)                                                                     \
    fmi3Status fmi3Get##NAME(fmi3Instance inst, const fmi3ValueReference u[], size_t nu,        \
                             const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[], \
                             size_t ns, fmi3Float64 out[], size_t no) {                         \
        (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)out; (void)no;        \
        return fail((Instance *)inst, "no " #NAME "s");                                         \
    }
NO_DERIVATIVE(DirectionalDerivative)
NO_DERIVATIVE(AdjointDerivative)

fmi3Status fmi3EnterConfigurationMode(fmi3Instance inst) { return fail((Instance *)inst, "no structural parameters"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance inst) { return fail((Instance *)inst, "no structural parameters"); }

/* clocks (none): parameters after the value references are left unused */
#define NO_CLOCK(NAME, ...)                                                                    \
    fmi3Status fmi3##NAME(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, __VA_ARGS__) { \
        (void)vr;                                                                              \
        return n ? fail((Instance *)inst, "this FMU has no clocks") : fmi3OK;                 \
    }
NO_CLOCK(GetClock, fmi3Clock v[])
NO_CLOCK(SetClock, const fmi3Clock v[])
NO_CLOCK(GetIntervalDecimal, fmi3Float64 iv[], fmi3IntervalQualifier q[])
NO_CLOCK(GetIntervalFraction, fmi3UInt64 c[], fmi3UInt64 r[], fmi3IntervalQualifier q[])
NO_CLOCK(GetShiftDecimal, fmi3Float64 s[])
NO_CLOCK(GetShiftFraction, fmi3UInt64 c[], fmi3UInt64 r[])
NO_CLOCK(SetIntervalDecimal, const fmi3Float64 iv[])
NO_CLOCK(SetIntervalFraction, const fmi3UInt64 c[], const fmi3UInt64 r[])
NO_CLOCK(SetShiftDecimal, const fmi3Float64 s[])
NO_CLOCK(SetShiftFraction, const fmi3UInt64 c[], const fmi3UInt64 r[])
fmi3Status fmi3ActivateModelPartition(fmi3Instance inst, fmi3ValueReference clock, fmi3Float64 t) {
    (void)clock; (void)t; return fail((Instance *)inst, "this FMU has no model partitions");
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance inst, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 v[], size_t nv) {
    (void)vr; (void)orders; (void)v; (void)nv;
    return nvr ? fail((Instance *)inst, "no output derivatives") : fmi3OK;
}

