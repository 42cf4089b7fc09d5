/* The FMU state of a plant shell (fmi2_shell.c, fmi3_shell.c): every variable and the plant's
   work (PlantData), whether the outputs are to be recomputed from the start values, and the
   time; serialised as its bytes (the same machine and build read them back). */
#ifndef COSIM_PLANT_STATE_H
#define COSIM_PLANT_STATE_H

#include <stddef.h>
#include "plant.h"

typedef struct { PlantData d; int stale; double time; } PlantState;

/* the state saved into old (a new block when old is NULL); NULL when out of memory */
PlantState *plant_state_save(PlantState *old, const PlantData *d, int stale, double time);
/* back to s: 0, or 1 when s is NULL */
int plant_state_load(const PlantState *s, PlantData *d, int *stale, double *time);
/* the bytes of s into bytes[size]: 0, or 1 when size is too small or s is NULL */
int plant_state_serialize(const PlantState *s, void *bytes, size_t size);
/* a new state of bytes[size]; NULL when size is not sizeof(PlantState) or out of memory */
PlantState *plant_state_deserialize(const void *bytes, size_t size);
/* frees *state (if any) and sets it to NULL */
void plant_state_free(void **state);

#endif
