/* Interface between the generic FMI 2.0 shell (fmi2_shell.c) and one plant's glue code.

   Every variable of the FMU is a Real with value reference 0 .. PLANT_N_REAL-1 (the table in the
   generated plant_table.h: start values, which ones a master may set).  A plant keeps its
   integrator state in PlantData.work (PLANT_N_WORK doubles, copied by fmi2GetFMUstate). */
#ifndef COSIM_PLANT_H
#define COSIM_PLANT_H

#include <stddef.h>
#include "plant_table.h"

typedef struct {
    double r[PLANT_N_REAL];          /* every variable, indexed by value reference */
    double work[PLANT_N_WORK + 1];   /* plant-private state (e.g. hidden integrator states) */
    int stepped;                     /* 1 after the first successful doStep */
} PlantData;

/* Outputs (and work) from the start values set so far (initialisation mode reads). 0 = ok. */
int plant_start_outputs(PlantData *d, char *msg, size_t n);
/* Checks when leaving initialisation mode (0 = ok, else msg says why). */
int plant_check_parameters(const PlantData *d, char *msg, size_t n);
/* One communication step [t, t + h], h > 0.  0 = ok; else msg says why and d is unchanged. */
int plant_do_step(PlantData *d, double t, double h, char *msg, size_t n);

#endif
