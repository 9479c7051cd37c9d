/* The native FMU's model: one instance of the Zhao & Hu (2004) aeroelastic airfoil in C, in the
 * shape of the Reference FMUs' model.c (its variables, set-up, step, outputs and state), under
 * the FMI 2.0 entry points of fmi_native.c and the FMI front's shared units (fmu_guard, fmu_log,
 * fmu_registry, fmu_uri). It behaves as the pythonfmu FMU's slave does (aeroelastic_airfoil_fmu.py
 * with airfoil_rom.cosim): the same variables (generated at build time from airfoil_rom.cosim.spec
 * into native_config.h), the same errors with the same messages, the same speed logic (U, and
 * speed_ratio times U_L), divergence as fmi2Discard; in C: the coupled system is assembled from
 * the lattice basis of the FMU's resources (assembly.h), decomposed (linalg.h) and stepped by the
 * shared kernel (airfoil_kernel.h). docs/native.md describes it.
 *
 * Files: model.c (variables, phases, inputs, outputs), model_step.c (the step), model_setup.c
 * (validation in the library's order, the run: assembly, eigen-decomposition, kernel; U_L; a
 * change of U), model_state.c (FMU states: bytes, checks, restore).
 */
#ifndef NATIVE_MODEL_H
#define NATIVE_MODEL_H

#include <stddef.h>

#include "airfoil_kernel.h"
#include "assembly.h"
#include "basis.h"
#include "fmi2Functions.h"
#include "fmu_guard.h"
#include "fmu_log.h"
#include "native_config.h"
#include "status.h"

#define NAT_MSG_LEN 2048

/* A variable of the table (by slot = value reference = index in ModelVariables). */
typedef struct {
    int type;          /* FmuType */
    int causality;     /* FmuCausality */
    int tunable;       /* variability "tunable" (else fixed; inputs and outputs continuous) */
    int session;       /* a parameter of the library's session (speed_ratio, U_L are the FMU's) */
    int checked;       /* the range below is the FMU's check (else the library's own) */
    double start;      /* NaN: computed (U_L) */
    int has_lo, lo_open, has_hi, hi_open;
    double lo, hi;
    const char *name;
} nat_variable;

extern const nat_variable nat_variables[NATIVE_N_VARIABLES];
extern const FmuVariableTable nat_variable_table;

/* One assembled model at one U with its kernel: what a run steps. The regions'
 * eigen-decompositions and the input columns are kept, for a second kernel with the same
 * regions that checks FMU states (nat_run_probe). */
typedef struct {
    nat_system sys;
    ak_kernel *k;      /* the run */
    ak_kernel *probe;  /* the same regions, for checking states (made on first use) */
    ak_config cfg;
    double U, t0;
    int flap, convected, n_inputs, two_regions;
    double *d[2], *V[2], *Vinv[2]; /* by key: 0 the band (A0), 1 outside (A_lin), numpy's layout */
    double *B, *T, *Lu, *Ls;       /* the kernel's input columns and load rows (piecewise._build) */
    double *y, *u0, *u1;           /* work */
    double *block;
} nat_run;

/* The U_L of one configuration (section and ROM; the lattice is the build's). */
typedef struct {
    int valid;
    double key[9];
    double speed;
    char why[256];
} nat_flutter_cache;

typedef struct {
    FmuLog log;
    char name[256];
    nat_basis basis;
    double v[NATIVE_N_VARIABLES]; /* every variable by slot; integers and Booleans exactly */
    double du[AK_CHANNELS];       /* input derivatives (order 1) set since the last set of the value */
    int hold;                     /* the uniform gust's causal first-order hold is on (docs/gust.md 4.3) */
    double hold_target;           /* its target: the value set */
    int phase;                    /* FmuPhase */
    double start_time;
    int warned_time;
    nat_run *run;                 /* the model once initialised (or restored) */
    nat_run *pre;                 /* built before initialisation for the initial outputs */
    double pre_values[NATIVE_N_VARIABLES], pre_t, pre_out[NATIVE_N_VARIABLES];
    double out[NATIVE_N_VARIABLES]; /* the outputs of the current state, if out_valid */
    int out_valid;
    nat_flutter_cache flutter;
    char msg[NAT_MSG_LEN];
} nat_model;

/* ---- model.c ---- */
/* A new instance: the start values, the lattice basis read from resources (the FMU's folder);
 * NULL with the reason in err. */
nat_model *nat_model_new(const char *resources, const char *name, char *err, size_t en);
void nat_model_free(nat_model *m);
/* fmi2Reset: the start values, no run, phase instantiated (logging unchanged). */
void nat_model_reset(nat_model *m);
fmi2Status nat_model_setup(nat_model *m, double start_time);
fmi2Status nat_model_enter(nat_model *m);
fmi2Status nat_model_exit(nat_model *m);
fmi2Status nat_model_terminate(nat_model *m);
/* fmi2Get* of one variable (its value as a double); fmi2Error after logging if it has none now */
fmi2Status nat_model_get(nat_model *m, int slot, double *value);
/* fmi2Set* of one variable (integers and Booleans as doubles) */
fmi2Status nat_model_set(nat_model *m, int slot, double value);
/* fmi2SetRealInputDerivatives of one input (order checked by the caller) */
fmi2Status nat_model_set_derivative(nat_model *m, int slot, double value);
fmi2Status nat_model_step(nat_model *m, double current, double dt);
/* fmi2LastSuccessfulTime */
double nat_model_time(const nat_model *m);
/* a message with the model's categories (logStatusError, logStatusWarning, logInfo, ...) */
fmi2Status nat_error(nat_model *m, const char *fmt, ...) NAT_PRINTF(2, 3);
void nat_warn(nat_model *m, const char *fmt, ...) NAT_PRINTF(2, 3);
void nat_info(nat_model *m, const char *fmt, ...) NAT_PRINTF(2, 3);

/* ---- model_setup.c ---- */
/* the inputs' bounds of session.set_inputs: force_ext, moment_ext, gust, flap_cmd */
extern const double nat_input_limit[AK_CHANNELS];
/* the kernel of r's regions for checking states (NULL if out of memory) */
ak_kernel *nat_run_probe(nat_run *r);
/* the relaxation w in use: 0 is the automatic w of the lattice (LatticeParams) */
double nat_relaxation(double w);
/* validate_parameters(values) with U = the given U: NAT_OK or NAT_EINVAL with the library's
 * message (the first bad parameter in the library's order); then check_mode_count. */
int nat_validate(const nat_model *m, const double *values, double U, char *msg, size_t len);
/* resolve_speed: the U of the values (speed_ratio U_L if speed_ratio > 0); NAT_EINVAL and the message */
int nat_resolve_speed(nat_model *m, const double *values, double ratio, double *U, char *msg, size_t len);
/* U_L of the configuration of values (cached): the speed or NaN with why; NAT_EINVAL if invalid */
int nat_flutter(nat_model *m, const double *values, double *speed, const char **why, char *msg, size_t len);
/* A run of values at U from the start time t0 (initial state from h0, alpha0, ...; inputs of
 * values); NULL with the message: *code is NAT_EINVAL (an invalid parameter or input) or another
 * status (a failed set-up: "RuntimeError: ..."). */
nat_run *nat_run_new(nat_model *m, const double *values, double U, double t0, int *code, char *msg, size_t len);
void nat_run_free(nat_run *r);
/* session.set_inputs: the four inputs' checks and their values in the kernel (the convected gust
 * at the leading edge); NAT_EINVAL with the message, nothing changed */
int nat_run_inputs(nat_run *r, const double *inputs, char *msg, size_t len);
/* CoSimSession.set_input / set_input_rate: one input's value (held; the uniform gust by the hold,
 * done by the caller) or its derivative (linear from now on), in the kernel */
int nat_run_input(nat_run *r, int channel, double value, char *msg, size_t len);
int nat_run_input_rate(nat_run *r, int channel, double rate);
/* The run at another U, continuing from the state of r (set_speed); NULL with the message. */
nat_run *nat_run_at(nat_model *m, const nat_run *r, const double *values, double U, int *code, char *msg,
                    size_t len);
/* the outputs in the order of the table's outputs (h, alpha, hdot, alphadot, lift, ...) into m->out */
void nat_run_outputs(const nat_run *r, double *out);

/* ---- model_state.c ---- */
typedef struct {
    size_t size;
    unsigned char *bytes; /* the serialized state (8-byte aligned) */
} nat_state;

/* fmi2GetFMUstate: the instance's state as bytes; NULL (after logging) if out of memory */
nat_state *nat_state_get(nat_model *m);
void nat_state_free(nat_state *s);
/* the largest serialized state of this instance */
size_t nat_state_size_max(const nat_model *m);
/* fmi2DeSerializeFMUstate's check: 0 if m could have reached the state, else -1 after logging
 * with the prefix (e.g. "deSerializeFMUstate: the state is refused: ...") */
int nat_state_check(nat_model *m, const nat_state *s, const char *prefix);
/* fmi2SetFMUstate: check, then restore (the instance unchanged on refusal) */
fmi2Status nat_state_set(nat_model *m, const nat_state *s);
/* a copy of size bytes as a state object (no check) */
nat_state *nat_state_from_bytes(const void *bytes, size_t size);

#endif
