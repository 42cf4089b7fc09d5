/* The FMU state of the plant shells (plant_state.h). */
#include <stdlib.h>
#include <string.h>

#include "plant_state.h"

PlantState *plant_state_save(PlantState *old, const PlantData *d, int stale, double time) {
    PlantState *s = old ? old : (PlantState *)malloc(sizeof(PlantState));
    if (!s) return NULL;
    s->d = *d;
    s->stale = stale;
    s->time = time;
    return s;
}

int plant_state_load(const PlantState *s, PlantData *d, int *stale, double *time) {
    if (!s) return 1;
    *d = s->d;
    *stale = s->stale;
    *time = s->time;
    return 0;
}

int plant_state_serialize(const PlantState *s, void *bytes, size_t size) {
    if (!s || size < sizeof(PlantState)) return 1;
    memcpy(bytes, s, sizeof(PlantState));
    return 0;
}

PlantState *plant_state_deserialize(const void *bytes, size_t size) {
    PlantState *s;
    if (size != sizeof(PlantState)) return NULL;
    s = (PlantState *)malloc(sizeof(PlantState));
    if (s) memcpy(s, bytes, sizeof(PlantState));
    return s;
}

void plant_state_free(void **state) {
    if (state && *state) { free(*state); *state = NULL; }
}
