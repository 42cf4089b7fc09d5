/* The FMI 2.0 calls that the simple test models (faulty, lag, stopper, vanderpol_cs) answer alike:
   SetDebugLogging, EnterInitializationMode and Terminate accept and do nothing; SetupExperiment
   records the start time in the model's `time` member (seconds) and ignores tolerance and stop
   time.  FMI2_TRIVIAL_CALLS(Type) defines them once in a model whose instance struct `Type` has a
   `double time`. */
#ifndef FMI2_TRIVIAL_H
#define FMI2_TRIVIAL_H

#include "fmi2Functions.h"

#define FMI2_TRIVIAL_CALLS(Type)                                                                   \
    fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,                      \
                                   const fmi2String cat[]) {                                       \
        (void)c; (void)on; (void)n; (void)cat;                                                     \
        return fmi2OK;                                                                             \
    }                                                                                              \
    fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,          \
                                   fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {       \
        (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;                                \
        ((Type *)c)->time = start;                                                                 \
        return fmi2OK;                                                                             \
    }                                                                                              \
    fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }            \
    fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

#endif
