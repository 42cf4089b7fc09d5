/* A minimal compiled FMI 2.0 Co-Simulation master for benchmarks/compiled_fmu_step.py: the
   FMU's own cost per step, without a Python master around it.

   fmu_step_driver LIB GUID RESOURCE_URI STEPS H BLOCK IN_VR OUT_VR...
   loads LIB, instantiates it, leaves initialisation mode, then STEPS times sets input IN_VR to
   BIAS + AMPLITUDE sin(0.01 k) ($FMU_DRIVER_INPUT_BIAS, default 0; $FMU_DRIVER_INPUT_AMPLITUDE,
   default 1), calls fmi2DoStep(k H, H) and reads every OUT_VR.  Prints one line:
   "<fastest block, ns per step> <mean over all steps, ns per step>"; exit 1 on an FMI error.
   $FMU_DRIVER_PRELOAD: a library loaded first with its symbols global (the libpython a
   pythonfmu FMU's binary expects from its host process). */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef void *Comp;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*free)(void *);
    void *step_finished;
    void *env;
} Callbacks;

static void logger(void *env, const char *name, int status, const char *cat, const char *msg, ...) {
    va_list ap;
    (void)env; (void)cat;
    if (status < 2) return;
    va_start(ap, msg);
    fprintf(stderr, "%s: ", name);
    vfprintf(stderr, msg, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

typedef Comp (*Instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
typedef int (*Setup)(Comp, int, double, double, int, double);
typedef int (*Mode)(Comp);
typedef int (*SetReal)(Comp, const unsigned *, size_t, const double *);
typedef int (*GetReal)(Comp, const unsigned *, size_t, double *);
typedef int (*DoStep)(Comp, double, double, int);
typedef void (*Free)(Comp);

#define SYM(type, name) type name = (type)dlsym(lib, #name); if (!name) { fprintf(stderr, "no %s\n", #name); return 1; }

int main(int argc, char **argv) {
    void *lib;
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    Comp c;
    long steps, k, block;
    double h, best = INFINITY, t0, start = 0, value, bias = 0.0, amplitude = 1.0;
    unsigned in_vr, *out_vr;
    double *out;
    int n_out, i;
    if (argc < 9) { fprintf(stderr, "usage: %s LIB GUID URI STEPS H BLOCK IN_VR OUT_VR...\n", argv[0]); return 2; }
    if (getenv("FMU_DRIVER_PRELOAD") && !dlopen(getenv("FMU_DRIVER_PRELOAD"), RTLD_NOW | RTLD_GLOBAL)) {
        fprintf(stderr, "%s\n", dlerror());   /* libpython for a pythonfmu FMU */
        return 1;
    }
    if (getenv("FMU_DRIVER_INPUT_BIAS")) bias = atof(getenv("FMU_DRIVER_INPUT_BIAS"));
    if (getenv("FMU_DRIVER_INPUT_AMPLITUDE")) amplitude = atof(getenv("FMU_DRIVER_INPUT_AMPLITUDE"));
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 1; }
    {
        SYM(Instantiate, fmi2Instantiate)
        SYM(Setup, fmi2SetupExperiment)
        SYM(Mode, fmi2EnterInitializationMode)
        SYM(Mode, fmi2ExitInitializationMode)
        SYM(SetReal, fmi2SetReal)
        SYM(GetReal, fmi2GetReal)
        SYM(DoStep, fmi2DoStep)
        SYM(Mode, fmi2Terminate)
        SYM(Free, fmi2FreeInstance)
        steps = atol(argv[4]);
        h = atof(argv[5]);
        block = atol(argv[6]);
        in_vr = (unsigned)atol(argv[7]);
        n_out = argc - 8;
        out_vr = (unsigned *)malloc(sizeof(unsigned) * n_out);
        out = (double *)malloc(sizeof(double) * n_out);
        for (i = 0; i < n_out; i++) out_vr[i] = (unsigned)atol(argv[8 + i]);
        c = fmi2Instantiate("bench", 1, argv[2], argv[3], &cb, 0, 0);
        if (!c || fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) > 1 || fmi2EnterInitializationMode(c) > 1
            || fmi2ExitInitializationMode(c) > 1) { fprintf(stderr, "initialisation failed\n"); return 1; }
        t0 = now();
        for (k = 0; k < steps; k++) {
            if (k % block == 0) start = now();
            value = bias + amplitude * sin(0.01 * k);
            if (fmi2SetReal(c, &in_vr, 1, &value) > 1 || fmi2DoStep(c, k * h, h, 1) > 1
                || fmi2GetReal(c, out_vr, n_out, out) > 1) { fprintf(stderr, "step %ld failed\n", k); return 1; }
            if (k % block == block - 1 && (now() - start) / block < best) best = (now() - start) / block;
        }
        printf("%.1f %.1f\n", best * 1e9, (now() - t0) / steps * 1e9);
        fmi2Terminate(c);
        fmi2FreeInstance(c);
    }
    return 0;
}
