/* The native FMU's model: its variables, phases, inputs, step and outputs (see model.h).
 *
 * Every function follows the pythonfmu FMU's slave (fmu_src/aeroelastic_airfoil_fmu.py over
 * fmu_src/fmi_layer.py, airfoil_rom.cosim) and names the method it mirrors; the messages are
 * that slave's, word for word, so that an importer sees the same errors from both FMUs
 * (tests/test_native_fmu_errors.py compares them). Values are kept as doubles by slot (the
 * value reference); integers and Booleans are exact in a double.
 */
#include "model.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "status.h"

const nat_variable nat_variables[NATIVE_N_VARIABLES] = NATIVE_VARIABLE_SPECS;
static const FmuVariable table_rows[] = NATIVE_VARIABLE_TABLE; /* sorted by (vr, type) */
const FmuVariableTable nat_variable_table = {table_rows, sizeof table_rows / sizeof table_rows[0]};

/* the kernel's input channels 0..3 (airfoil_kernel.h) */
static const int input_slot[AK_CHANNELS] = {NV_force_ext, NV_moment_ext, NV_gust, NV_flap_cmd};

/* ---- messages (fmi_layer.Slave.fail / warn / info) ---- */

static void logv(nat_model *m, fmi2Status st, const char *category, const char *fmt, va_list ap)
{
    vsnprintf(m->msg, sizeof m->msg, fmt, ap);
    fmu_log_text(&m->log, st, category, m->msg);
}

fmi2Status nat_error(nat_model *m, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    logv(m, fmi2Error, "logStatusError", fmt, ap);
    va_end(ap);
    return fmi2Error;
}

void nat_warn(nat_model *m, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    logv(m, fmi2Warning, "logStatusWarning", fmt, ap);
    va_end(ap);
}

void nat_info(nat_model *m, const char *fmt, ...)
{
    if (!fmu_log_wants(&m->log, fmi2OK, "logInfo")) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    logv(m, fmi2OK, "logInfo", fmt, ap);
    va_end(ap);
}

/* Python's repr of a variable's value: a float, an int or True/False */
static const char *repr_of(int slot, double x, char *buf, size_t n)
{
    int type = nat_variables[slot].type;
    if (type == FMU_BOOLEAN) {
        snprintf(buf, n, "%s", x != 0.0 ? "True" : "False");
    } else if (type == FMU_INTEGER) {
        snprintf(buf, n, "%.0f", x);
    } else {
        nat_repr(x, buf, n);
    }
    return buf;
}

/* ---- life cycle ---- */

static void start_values(nat_model *m)
{
    for (int i = 0; i < NATIVE_N_VARIABLES; ++i) {
        m->v[i] = nat_variables[i].start;
    }
    memset(m->du, 0, sizeof m->du);
    m->hold = 0;
    m->hold_target = 0.0;
    m->phase = FMU_INSTANTIATED;
    m->start_time = 0.0;
    m->warned_time = 0;
    m->out_valid = 0;
}

nat_model *nat_model_new(const char *resources, const char *name, char *err, size_t en)
{
    char path[4096];
    nat_model *m = calloc(1, sizeof *m);
    if (m == NULL) {
        snprintf(err, en, "out of memory for a new instance");
        return NULL;
    }
    snprintf(m->name, sizeof m->name, "%s", name != NULL ? name : "");
    snprintf(path, sizeof path, "%s/%s", resources, NATIVE_BASIS_FILE);
    if (nat_basis_load(path, &m->basis, err, en) != NAT_OK) {
        free(m);
        return NULL;
    }
    const nat_basis *b = &m->basis;
    if (b->n_chord != NATIVE_N_CHORD || b->n_wake != NATIVE_N_WAKE || b->relaxation != NATIVE_RELAXATION ||
        b->shedding != NATIVE_SHEDDING_CODE) {
        snprintf(err, en, "%s holds the lattice n_chord = %d, n_wake = %d, relaxation = %g, not this binary's "
                 "n_chord = %d, n_wake = %d, relaxation = %g: the FMU's files do not belong together",
                 path, b->n_chord, b->n_wake, b->relaxation, NATIVE_N_CHORD, NATIVE_N_WAKE, NATIVE_RELAXATION);
        nat_basis_free(&m->basis);
        free(m);
        return NULL;
    }
    start_values(m);
    return m;
}

void nat_model_free(nat_model *m)
{
    if (m == NULL) {
        return;
    }
    nat_run_free(m->run);
    nat_run_free(m->pre);
    nat_basis_free(&m->basis);
    free(m);
}

void nat_model_reset(nat_model *m)
{
    nat_run_free(m->run);
    nat_run_free(m->pre);
    m->run = m->pre = NULL;
    start_values(m);
}

/* fmi_layer.Slave.setup_experiment */
fmi2Status nat_model_setup(nat_model *m, double start_time)
{
    char r[40];
    if (!isfinite(start_time)) {
        return nat_error(m, "setupExperiment: start time must be finite, got %s", nat_repr(start_time, r, sizeof r));
    }
    m->start_time = start_time;
    return fmi2OK;
}

fmi2Status nat_model_enter(nat_model *m)
{
    m->phase = FMU_INITIALIZATION;
    return fmi2OK;
}

/* AeroelasticAirfoil.initialize (fmi2ExitInitializationMode) */
fmi2Status nat_model_exit(nat_model *m)
{
    clock_t c0 = clock();
    char msg[NAT_MSG_LEN], r[40];
    double U, U_set = m->v[NV_U], ratio = m->v[NV_speed_ratio], U_L;
    const char *why = "";
    int code;
    if (nat_resolve_speed(m, m->v, ratio, &U, msg, sizeof msg) != NAT_OK) {
        return nat_error(m, "invalid parameter: %s", msg);
    }
    nat_run *run = nat_run_new(m, m->v, U, m->start_time, &code, msg, sizeof msg);
    if (run == NULL) {
        return code == NAT_EINVAL ? nat_error(m, "invalid parameter: %s", msg)
                                  : nat_error(m, "model set-up failed: %s", msg);
    }
    nat_run_free(m->run);
    nat_run_free(m->pre);
    m->pre = NULL;
    m->run = run;
    m->v[NV_U] = run->U;
    for (int c = 0; c < AK_CHANNELS; ++c) { /* derivatives given before initialization (they stay) */
        if (m->du[c] != 0.0 && nat_run_input_rate(run, c, m->du[c]) != NAT_OK) {
            return nat_error(m, "model set-up failed: out of memory for the convected gust's delay line");
        }
    }
    m->out_valid = 0;
    fmi2Status st = fmi2OK;
    if (nat_flutter(m, m->v, &U_L, &why, msg, sizeof msg) != NAT_OK) {
        U_L = NAN, why = msg;
    }
    if (ratio > 0 && run->U != U_set) {
        nat_info(m, "speed_ratio = %g sets U = %.10g (the U set, %s, is not used)", ratio, run->U,
                 nat_repr(U_set, r, sizeof r));
    }
    if (!isfinite(U_L)) {
        nat_warn(m, "U_L is NaN: the root locus of this section has no flutter speed (%s)", why);
        st = fmi2Warning;
    }
    nat_info(m, "initialised in %.1f ms: U = %.10g, U_L = %.10g, %d states (R = %d), lattice basis of the "
             "FMU's resources (n_chord = %d, n_wake = %d)", 1e3 * (double)(clock() - c0) / CLOCKS_PER_SEC, run->U,
             U_L, run->sys.n, run->sys.n_aero, NATIVE_N_CHORD, NATIVE_N_WAKE);
    m->phase = FMU_STEP_COMPLETE;
    return st;
}

fmi2Status nat_model_terminate(nat_model *m)
{
    m->phase = FMU_TERMINATED;
    return fmi2OK;
}

double nat_model_time(const nat_model *m) { return m->run != NULL ? ak_time(m->run->k) : m->start_time; }

/* ---- values ---- */

static int is_pre_run(const nat_model *m) { return m->phase == FMU_INSTANTIATED || m->phase == FMU_INITIALIZATION; }

/* the outputs of the current state (CoSimSession.output_values), computed once per state */
static const double *outputs(nat_model *m)
{
    if (!m->out_valid) {
        nat_run_outputs(m->run, m->out);
        m->out_valid = 1;
    }
    return m->out;
}

/* AeroelasticAirfoil._output before initialisation: the initial conditions, or the outputs of
 * the model built for them (the session's _new_session, kept while the values stay) */
static fmi2Status initial_output(nat_model *m, int slot, double *value)
{
    static const int from[4][2] = {{NV_h, NV_h0}, {NV_alpha, NV_alpha0}, {NV_hdot, NV_hdot0},
                                   {NV_alphadot, NV_alphadot0}};
    char msg[NAT_MSG_LEN];
    for (int i = 0; i < 4; ++i) {
        if (from[i][0] == slot) {
            *value = m->v[from[i][1]];
            return fmi2OK;
        }
    }
    if (m->pre == NULL || m->pre_t != m->start_time || memcmp(m->pre_values, m->v, sizeof m->v) != 0) {
        double U;
        int code = NAT_EINVAL;
        nat_run_free(m->pre);
        m->pre = NULL;
        if (nat_resolve_speed(m, m->v, m->v[NV_speed_ratio], &U, msg, sizeof msg) == NAT_OK) {
            m->pre = nat_run_new(m, m->v, U, m->start_time, &code, msg, sizeof msg);
        }
        if (m->pre == NULL) {
            *value = NAN;
            return code == NAT_EINVAL ? nat_error(m, "invalid parameter: %s", msg)
                                      : nat_error(m, "get of Real values failed: %s", msg);
        }
        memcpy(m->pre_values, m->v, sizeof m->v);
        m->pre_t = m->start_time;
        nat_run_outputs(m->pre, m->pre_out);
    }
    *value = m->pre_out[slot];
    return fmi2OK;
}

fmi2Status nat_model_get(nat_model *m, int slot, double *value)
{
    char msg[NAT_MSG_LEN];
    const char *why;
    if (nat_variables[slot].causality == FMU_OUTPUT) {
        if (m->run != NULL) {
            *value = outputs(m)[slot];
            return fmi2OK;
        }
        return initial_output(m, slot, value);
    }
    if (slot == NV_U && m->run == NULL) { /* AeroelasticAirfoil._speed */
        if (nat_resolve_speed(m, m->v, m->v[NV_speed_ratio], value, msg, sizeof msg) != NAT_OK) {
            *value = NAN;
            return nat_error(m, "invalid parameter: %s", msg);
        }
        return fmi2OK;
    }
    if (slot == NV_U_L) { /* AeroelasticAirfoil._flutter_speed: NaN if the root locus has none */
        if (nat_flutter(m, m->v, value, &why, msg, sizeof msg) != NAT_OK) {
            *value = NAN;
            return nat_error(m, "invalid parameter: %s", msg);
        }
        return fmi2OK;
    }
    *value = m->v[slot];
    return fmi2OK;
}

/* AeroelasticAirfoil.tune: U or speed_ratio during the run, re-assembled at the new U */
static fmi2Status tune(nat_model *m, int slot, double value)
{
    char msg[NAT_MSG_LEN], r_old[40], r_val[40];
    nat_run *run = m->run;
    double old = run->U, ratio = m->v[NV_speed_ratio], U = value;
    nat_repr(old, r_old, sizeof r_old);
    if (slot == NV_U && ratio > 0 && value != old) {
        return nat_error(m, "U is set by speed_ratio = %g (U = speed_ratio U_L); set speed_ratio = 0 to give U "
                         "directly; U stays %s", ratio, r_old);
    }
    int code = NAT_EINVAL, rc = NAT_OK;
    if (slot == NV_speed_ratio) {
        double values[NATIVE_N_VARIABLES];
        memcpy(values, m->v, sizeof values);
        values[NV_U] = old;
        rc = nat_resolve_speed(m, values, value, &U, msg, sizeof msg);
    }
    const nat_variable *vu = &nat_variables[NV_U];
    if (rc == NAT_OK) { /* CoSimSession.set_speed */
        rc = nat_check_range(msg, sizeof msg, "U", U, vu->has_lo, vu->lo, vu->lo_open, vu->has_hi, vu->hi,
                             vu->hi_open);
    }
    if (rc == NAT_OK && U != old) {
        nat_run *next = nat_run_at(m, run, m->v, U, &code, msg, sizeof msg);
        rc = next == NULL ? code : NAT_OK;
        if (next != NULL) {
            nat_run_free(run);
            m->run = next;
            m->out_valid = 0;
        }
    }
    if (rc != NAT_OK) {
        if (code == NAT_EINVAL) {
            return nat_error(m, "invalid parameter: %s; U stays %s", msg, r_old);
        }
        return nat_error(m, "re-assembly at %s = %s failed: %s; U stays %s", nat_variables[slot].name,
                         nat_repr(value, r_val, sizeof r_val), msg, r_old);
    }
    m->v[slot] = value;
    m->v[NV_U] = m->run->U;
    if (m->run->U != old) {
        nat_info(m, "U changed from %.10g to %.10g at tau = %.10g", old, m->run->U, ak_time(m->run->k));
    }
    return fmi2OK;
}

/* the lattice variables take the build's values only: another lattice is another FMU */
static fmi2Status lattice_value(nat_model *m, int slot, double value)
{
    double built = slot == NV_n_chord ? NATIVE_N_CHORD : slot == NV_n_wake ? NATIVE_N_WAKE : NATIVE_RELAXATION;
    char r[40], s[40];
    if (value == built || (slot == NV_relaxation && nat_relaxation(value) == built)) {
        return fmi2OK; /* relaxation 0: the automatic w, the built one */
    }
    return nat_error(m, "%s = %s is not this FMU's lattice: it is built for n_chord = %d, n_wake = %d, "
                     "relaxation = %s (shedding '%s'); another lattice is another build: python build_fmu.py "
                     "--native --n-chord %d --n-wake %d (it stays %s)", nat_variables[slot].name,
                     repr_of(slot, value, r, sizeof r), NATIVE_N_CHORD, NATIVE_N_WAKE,
                     nat_repr(NATIVE_RELAXATION, s, sizeof s), NATIVE_SHEDDING,
                     slot == NV_n_chord ? (int)value : NATIVE_N_CHORD,
                     slot == NV_n_wake ? (int)value : NATIVE_N_WAKE, repr_of(slot, m->v[slot], s, sizeof s));
}

static int is_lattice(int slot) { return slot == NV_n_chord || slot == NV_n_wake || slot == NV_relaxation; }

/* fmi_layer.Slave.set_value */
fmi2Status nat_model_set(nat_model *m, int slot, double value)
{
    const nat_variable *var = &nat_variables[slot];
    char msg[NAT_MSG_LEN], r_val[40], r_old[40];
    double old = m->v[slot];
    if (var->type == FMU_BOOLEAN) {
        value = value != 0.0 ? 1.0 : 0.0;
    }
    if (var->causality == FMU_INPUT) {
        if (!isfinite(value)) {
            return nat_error(m, "invalid input: %s must be finite, got %s; it stays %s", var->name,
                             nat_repr(value, r_val, sizeof r_val), nat_repr(old, r_old, sizeof r_old));
        }
        int c = 0;
        while (input_slot[c] != slot) {
            ++c;
        }
        m->v[slot] = value;
        if (m->run != NULL) { /* AeroelasticAirfoil.input_changed: CoSimSession.set_input */
            int uniform_gust = c == 2 && !m->run->convected; /* checked only: the hold takes the gust to it */
            int rc = uniform_gust ? nat_check_range(msg, sizeof msg, var->name, value, 1, -NATIVE_GUST_LIMIT, 0, 1,
                                                    NATIVE_GUST_LIMIT, 0)
                                  : nat_run_input(m->run, c, value, msg, sizeof msg);
            if (rc != NAT_OK) {
                m->v[slot] = old;
                return nat_error(m, "invalid input: %s; it stays %s", msg, nat_repr(old, r_old, sizeof r_old));
            }
            if (uniform_gust) {
                m->hold = 1;
                m->hold_target = value;
            }
            m->out_valid = 0;
        }
        m->du[c] = 0.0; /* a set of the value ends its derivative */
        return fmi2OK;
    }
    if (is_pre_run(m)) {
        if (is_lattice(slot)) {
            return lattice_value(m, slot, value);
        }
        m->v[slot] = value; /* validated at fmi2ExitInitializationMode */
        return fmi2OK;
    }
    if (!var->tunable) {
        if (value == old || (isnan(value) && isnan(old))) {
            return fmi2OK;
        }
        return nat_error(m, "%s is a fixed parameter and cannot be changed after initialization (it stays %s)",
                         var->name, repr_of(slot, old, r_old, sizeof r_old));
    }
    if (m->phase != FMU_STEP_COMPLETE) {
        return nat_error(m, "%s cannot be changed in the %s phase", var->name, fmu_phase_name(m->phase));
    }
    return tune(m, slot, value);
}

fmi2Status nat_model_set_derivative(nat_model *m, int slot, double value)
{
    char r[40];
    for (int c = 0; c < AK_CHANNELS; ++c) {
        if (input_slot[c] == slot) {
            if (!isfinite(value)) {
                return nat_error(m, "fmi2SetRealInputDerivatives: the derivative of %s must be finite, got %s",
                                 nat_variables[slot].name, nat_repr(value, r, sizeof r));
            }
            if (m->run != NULL) { /* CoSimSession.set_input_rate: linear from now on */
                if (c == 3 && value != 0.0 && !m->run->flap) {
                    return nat_error(m, "invalid input derivative: the derivative %g of flap_cmd needs the flap: set "
                                     "the parameter flap = true (flap = false is the paper's model without a flap, "
                                     "where flap_cmd must be 0)", value);
                }
                if (c == 2 && m->hold) { /* the hold ends at the value set, from which the gust goes on */
                    ak_get_inputs(m->run->k, m->run->u0, m->run->u1);
                    m->run->u0[2] = m->hold_target;
                    ak_set_inputs(m->run->k, m->run->u0, m->run->u1);
                    m->hold = 0;
                }
                if (nat_run_input_rate(m->run, c, value) != NAT_OK) {
                    return nat_error(m, "fmi2SetRealInputDerivatives: out of memory for the convected gust's delay line");
                }
                m->out_valid = 0;
            }
            m->du[c] = value;
            return fmi2OK;
        }
    }
    return nat_error(m, "fmi2SetRealInputDerivatives: %s is not an input", nat_variables[slot].name);
}
