/* Interface between the generic FMI 2.0 shell (fmi2_shell.c) and one plant's glue code.

   The FMU's variables have value references 0 .. PLANT_N_REAL-1 (the table in the generated
   plant_table.h: start values; PLANT_SETTABLE 1 for a Real a master may set, 0 for an output,
   2 for a String parameter, which only takes its start value "").  A plant keeps its
   integrator state in PlantData.work (PLANT_N_WORK doubles, copied by fmi2GetFMUstate). */
#ifndef COSIM_PLANT_H
#define COSIM_PLANT_H

#include <stddef.h>
#include "plant_table.h"

typedef struct {
    double r[PLANT_N_REAL];          /* every variable, indexed by value reference */
    double work[PLANT_N_WORK + 1];   /* plant-private state (e.g. hidden integrator states) */
    int stepped;                     /* 1 after the first successful doStep */
    int me;                          /* 1: instantiated for Model Exchange (set by the shell) */
} PlantData;

/* Outputs (and work) from the start values set so far (initialisation mode reads). 0 = ok. */
int plant_start_outputs(PlantData *d, char *msg, size_t n);
/* Checks when leaving initialisation mode (0 = ok, else msg says why). */
int plant_check_parameters(const PlantData *d, char *msg, size_t n);
/* One communication step [t, t + h], h >= 0 (h = 0: no time passes).  0 = ok; else msg says
   why and the outputs are unchanged. */
int plant_do_step(PlantData *d, double t, double h, char *msg, size_t n);

#if PLANT_ME_NX > 0
/* Model Exchange (plants whose table defines PLANT_ME_NX > 0): the continuous states (read and
   written in the variables) and the update of the derivatives (and, d->me set, outputs) at the
   current states and inputs.  Variables from value reference PLANT_ME_LAZY_VR on (default: none)
   are written by plant_me_update only and computed when read, in Co-Simulation too (the
   derivatives of states a Co-Simulation step integrates inside). */
void plant_me_get_states(const PlantData *d, double *x);
void plant_me_set_states(PlantData *d, const double *x);
int plant_me_update(PlantData *d, double *xdot, char *msg, size_t n);
#ifndef PLANT_ME_LAZY_VR
#define PLANT_ME_LAZY_VR PLANT_N_REAL
#endif
#ifndef PLANT_ME_EVENTS
#define PLANT_ME_EVENTS 0
#endif
#if PLANT_ME_EVENTS
/* Time events (tables defining PLANT_ME_EVENTS 1): the discrete update at an event at time t
   (after initialisation and at each time event); returns 1 and sets *next to the next event
   time if there is one, else 0. */
int plant_me_event(PlantData *d, double t, double *next);
#endif
#else   /* Co-Simulation only: the shells' Model Exchange calls do nothing */
#define PLANT_ME_LAZY_VR PLANT_N_REAL
static inline void plant_me_get_states(const PlantData *d, double *x) { (void)d; (void)x; }
static inline void plant_me_set_states(PlantData *d, const double *x) { (void)d; (void)x; }
static inline int plant_me_update(PlantData *d, double *xdot, char *msg, size_t n) {
    (void)d; (void)xdot; (void)msg; (void)n; return 0;
}
#endif
#if !(PLANT_ME_NX > 0 && PLANT_ME_EVENTS)   /* no time events */
static inline int plant_me_event(PlantData *d, double t, double *next) {
    (void)d; (void)t; (void)next; return 0;
}
#endif

#endif
