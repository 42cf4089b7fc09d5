/* The instance of the generic FMI 3.0 plant shell (fmi3_shell.c), shared with the functions of
   what the shell's FMUs do not have (fmi3_unsupported.c). */
#ifndef COSIM_FMI3_SHELL_H
#define COSIM_FMI3_SHELL_H

#include "fmi3Functions.h"
#include "plant.h"

enum { MODE_INSTANTIATED, MODE_INIT, MODE_STEP, MODE_TERMINATED, MODE_ERROR };

typedef struct {
    PlantData d;
    int mode;
    int me;                         /* instantiated for Model Exchange */
    int stale;                      /* outputs must be recomputed from the start values */
    int dirty;                      /* derivatives (lazy variables) not yet at the current values */
    double time;
    char *name;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback logger;
} Instance;

/* logs msg with fmi3Error through the instance's logger; returns fmi3Error */
fmi3Status fmi3_shell_fail(Instance *c, const char *msg);

#endif
