/* The native FMU's states (see model.h): the bytes of fmi2GetFMUstate / fmi2SerializeFMUstate, and
 * the check that refuses, with the reason, any state this instance could not have reached itself
 * (the rules of fmu_src/fmi_states.py and of AeroelasticAirfoil.check_session, issue 20 section 3).
 *
 * Layout (the host's byte order, little-endian on every platform built; 8-byte fields aligned):
 *   0   8  magic "AFNATFS\x1a"          36  4  zero
 *   8   4  format version (2)          40  8  start time
 *   12  4  header size (64)            48  4  number of values (the parameters and inputs)
 *   16  8  total size                  52  4  1 if a run follows (the kernel's state), else 0
 *   24  8  FNV-1a of the GUID          56  8  size of the kernel's state
 *   32  4  phase (FmuPhase)
 *   64  ... the values (doubles, by value reference), the 4 input derivatives (set since the last
 *           set of each value), the uniform gust's hold (on 0/1, target), the kernel's state
 *           (ak_state_save), the CRC-32 of every byte before it, 4 zero bytes.
 * The CRC is a damage check (truncation, corruption), not a proof of origin: anyone can recompute
 * it. What makes a state acceptable is the content: every field is checked against this instance
 * (its fixed parameters, the model's validation, the speed, the inputs and the kernel's own state
 * check, ak_state_check, against the model at the state's parameters and U).
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "status.h"

#define HEADER 64
static const char MAGIC[8] = {'A', 'F', 'N', 'A', 'T', 'F', 'S', 0x1a};

typedef struct {
    char magic[8];
    uint32_t version, header;
    uint64_t total, guid;
    int32_t phase, zero;
    double start_time;
    uint32_t n_values, has_run;
    uint64_t kernel_bytes;
} header_t;

static const int input_slot[AK_CHANNELS] = {NV_force_ext, NV_moment_ext, NV_gust, NV_flap_cmd};

static int stored(int slot)
{
    int c = nat_variables[slot].causality;
    return c == FMU_PARAMETER || c == FMU_INPUT;
}

static uint32_t n_stored(void)
{
    uint32_t n = 0;
    for (int i = 0; i < NATIVE_N_VARIABLES; ++i) {
        n += (uint32_t)stored(i);
    }
    return n;
}

static uint64_t guid_hash(void)
{
    uint64_t h = 1469598103934665603ull;
    for (const char *p = NATIVE_GUID; *p; ++p) {
        h = (h ^ (unsigned char)*p) * 1099511628211ull;
    }
    return h;
}

#define INPUT_WORDS (AK_CHANNELS + 2) /* the derivatives, the hold's flag and target */
static size_t total_size(size_t kernel_bytes)
{
    return HEADER + 8 * ((size_t)n_stored() + INPUT_WORDS) + kernel_bytes + 8;
}

size_t nat_state_size_max(const nat_model *m)
{
    /* every R and the flap; the convected gust's points and knots unless the instance runs without
     * it (gust_convected is then a fixed parameter that a state must share) */
    int pre_run = m->phase == FMU_INSTANTIATED || m->phase == FMU_INITIALIZATION;
    size_t n = NATIVE_N_WAKE + 6, M = pre_run || m->v[NV_gust_convected] != 0.0 ? NATIVE_N_CHORD : 0;
    size_t line = M ? 5 + 3 * M + (size_t)AK_KNOT_SIZE * AK_STATE_MAX_KNOTS + 2 + M : 0; /* + rate window */
    return total_size(32 + 8 * (2 + 2 * n + 2 * (AK_CHANNELS + M) + line));
}

void nat_state_free(nat_state *s)
{
    if (s != NULL) {
        free(s->bytes);
        free(s);
    }
}

nat_state *nat_state_from_bytes(const void *bytes, size_t size)
{
    nat_state *s = calloc(1, sizeof *s);
    if (s == NULL || (s->bytes = malloc(size ? size : 1)) == NULL) {
        free(s);
        return NULL;
    }
    memcpy(s->bytes, bytes, size);
    s->size = size;
    return s;
}

nat_state *nat_state_get(nat_model *m)
{
    size_t kb = m->run != NULL ? ak_state_size(m->run->k) : 0, size = total_size(kb);
    nat_state *s = calloc(1, sizeof *s);
    if (s == NULL || (s->bytes = calloc(1, size)) == NULL) {
        free(s);
        nat_error(m, "getFMUstate failed: out of memory for %.0f bytes", (double)size);
        return NULL;
    }
    s->size = size;
    header_t h = {{0}, 2, HEADER, size, guid_hash(), m->phase, 0, m->start_time, n_stored(), m->run != NULL, kb};
    memcpy(h.magic, MAGIC, sizeof MAGIC);
    memcpy(s->bytes, &h, sizeof h);
    double *d = (double *)(void *)(s->bytes + HEADER);
    for (int i = 0; i < NATIVE_N_VARIABLES; ++i) {
        if (stored(i)) {
            *d++ = m->v[i];
        }
    }
    memcpy(d, m->du, sizeof m->du);
    d[AK_CHANNELS] = m->hold;
    d[AK_CHANNELS + 1] = m->hold_target;
    d += INPUT_WORDS;
    if (m->run != NULL && ak_state_save(m->run->k, d, kb, NULL) != AK_OK) {
        nat_state_free(s);
        nat_error(m, "getFMUstate failed: more than %d changes of the convected gust in flight", AK_STATE_MAX_KNOTS);
        return NULL;
    }
    uint32_t crc = (uint32_t)nat_crc32(s->bytes, size - 8);
    memcpy(s->bytes + size - 8, &crc, 4);
    return s;
}

/* ---- the check ---- */

typedef struct {
    header_t h;
    double v[NATIVE_N_VARIABLES]; /* the state's values by slot (NaN where not stored) */
    double du[AK_CHANNELS];
    double hold, hold_target;
    const unsigned char *kernel;
} decoded;

static int refuse(char *msg, size_t len, const char *fmt, ...) NAT_PRINTF(3, 4);
static int refuse(char *msg, size_t len, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, len, fmt, ap);
    va_end(ap);
    return NAT_EINVAL;
}

static int valid_phase(int p)
{
    return p == FMU_INSTANTIATED || p == FMU_INITIALIZATION || p == FMU_STEP_COMPLETE || p == FMU_STEP_FAILED ||
           p == FMU_TERMINATED || p == FMU_ERROR;
}

/* the form: sizes (before anything else is read), magic, version, CRC, the model, each value's type */
static int decode(const nat_state *s, decoded *o, char *msg, size_t len)
{
    const size_t size = s->size;
    if (size < total_size(0)) {
        return refuse(msg, len, "%.0f bytes are not a state of this FMU (its states have at least %.0f)",
                      (double)size, (double)total_size(0));
    }
    memcpy(&o->h, s->bytes, sizeof o->h);
    const header_t *h = &o->h;
    if (memcmp(h->magic, MAGIC, sizeof MAGIC) != 0 || h->version != 2 || h->header != HEADER || h->zero != 0) {
        return refuse(msg, len, "not a state of this FMU (magic, format version %u or header size %u)", h->version,
                      h->header);
    }
    if (h->total != size || h->n_values != n_stored() || h->has_run > 1 || (!h->has_run && h->kernel_bytes) ||
        h->kernel_bytes > size || total_size((size_t)h->kernel_bytes) != size) {
        return refuse(msg, len, "the state's sizes do not fit its %.0f bytes (total %.0f, %u values, kernel %.0f)",
                      (double)size, (double)h->total, h->n_values, (double)h->kernel_bytes);
    }
    uint32_t crc;
    memcpy(&crc, s->bytes + size - 8, 4);
    if (crc != (uint32_t)nat_crc32(s->bytes, size - 8) || memcmp(s->bytes + size - 4, "\0\0\0", 4) != 0) {
        return refuse(msg, len, "the state is damaged (its CRC-32 does not match)");
    }
    if (h->guid != guid_hash()) {
        return refuse(msg, len, "not a state of this FMU (another model description's GUID)");
    }
    if (!valid_phase(h->phase) || !isfinite(h->start_time)) {
        return refuse(msg, len, "the state's phase %d or start time %g is not valid", h->phase, h->start_time);
    }
    const double *d = (const double *)(const void *)(s->bytes + HEADER);
    for (int i = 0; i < NATIVE_N_VARIABLES; ++i) {
        o->v[i] = stored(i) ? *d++ : NAN;
        const nat_variable *var = &nat_variables[i];
        double x = o->v[i];
        int ok = !stored(i) || (var->type == FMU_REAL && (var->causality != FMU_INPUT || isfinite(x))) ||
                 (var->type == FMU_INTEGER && x == floor(x) && fabs(x) <= 2147483647.0) ||
                 (var->type == FMU_BOOLEAN && (x == 0.0 || x == 1.0));
        if (!ok) {
            return refuse(msg, len, "the state's %s = %g is not of the variable's type", var->name, x);
        }
    }
    memcpy(o->du, d, sizeof o->du);
    o->hold = d[AK_CHANNELS];
    o->hold_target = d[AK_CHANNELS + 1];
    o->kernel = (const unsigned char *)(d + INPUT_WORDS);
    if (!((o->hold == 0.0 && o->hold_target == 0.0) || (o->hold == 1.0 && fabs(o->hold_target) <= NATIVE_GUST_LIMIT))) {
        return refuse(msg, len, "the state's hold of the gust (%g, target %g) is not valid", o->hold, o->hold_target);
    }
    if (!h->has_run && o->hold != 0.0) {
        return refuse(msg, len, "the state holds the gust's first-order hold but no run");
    }
    for (int c = 0; c < AK_CHANNELS; ++c) {
        if (!isfinite(o->du[c])) {
            return refuse(msg, len, "the state's derivative of %s is not finite", nat_variables[input_slot[c]].name);
        }
    }
    return NAT_OK;
}

static int same(double a, double b) { return a == b || (isnan(a) && isnan(b)); }

/* the instance's part: the phase and the fixed parameters (fmi_states.StateMixin._check_meta) */
static int check_meta(const nat_model *m, const decoded *o, char *msg, size_t len)
{
    char a[40], b[40];
    int pre_run = m->phase == FMU_INSTANTIATED || m->phase == FMU_INITIALIZATION;
    for (int i = 0; i < NATIVE_N_VARIABLES; ++i) {
        const nat_variable *var = &nat_variables[i];
        if (var->causality != FMU_PARAMETER) {
            continue;
        }
        if ((i == NV_n_chord || i == NV_n_wake || i == NV_relaxation) && o->v[i] != m->v[i] && pre_run) {
            double built = i == NV_n_chord ? NATIVE_N_CHORD : i == NV_n_wake ? NATIVE_N_WAKE : NATIVE_RELAXATION;
            if ((i == NV_relaxation ? nat_relaxation(o->v[i]) : o->v[i]) != built) {
                return refuse(msg, len, "the state's %s = %s is not this FMU's lattice (%s)", var->name,
                              nat_repr(o->v[i], a, sizeof a), nat_repr(built, b, sizeof b));
            }
        }
        if (!pre_run && !var->tunable && !same(o->v[i], m->v[i])) {
            return refuse(msg, len, "the state's %s = %s differs from this instance's fixed parameter %s = %s (a state "
                          "can change only tunable parameters)", var->name, nat_repr(o->v[i], a, sizeof a), var->name,
                          nat_repr(m->v[i], b, sizeof b));
        }
    }
    int state_pre_run = o->h.phase == FMU_INSTANTIATED || o->h.phase == FMU_INITIALIZATION;
    if (!o->h.has_run && !state_pre_run && o->h.phase != FMU_TERMINATED) {
        return refuse(msg, len, "a state in the %s phase must hold the model's state", fmu_phase_name(o->h.phase));
    }
    if (o->h.has_run && state_pre_run) {
        return refuse(msg, len, "a state in the %s phase has no model state", fmu_phase_name(o->h.phase));
    }
    return NAT_OK;
}

/* the run's part, in the kernel k that holds the state: time, inputs (CoSimSession's), the gust */
static int check_loaded(const nat_run *r, ak_kernel *k, const decoded *o, char *msg, size_t len)
{
    char a[40], b[40];
    double t = ak_time(k), sc[5] = {0.0, 0.0, 0.0, 0.0, 0.0}, u[AK_CHANNELS];
    if (t < o->h.start_time) {
        return refuse(msg, len, "the state's time %s is before its start time %s", nat_repr(t, a, sizeof a),
                      nat_repr(o->h.start_time, b, sizeof b));
    }
    ak_get_inputs(k, r->u0, r->u1);
    if (r->convected) {
        ak_line_get(k, sc, NULL, NULL);
    }
    for (int c = 0; c < AK_CHANNELS; ++c) {
        double held = r->convected && c == 2 ? sc[2] + sc[3] * (t - sc[1]) : r->u0[c];
        if (c == 2 && o->hold != 0.0) {
            if (r->convected) {
                return refuse(msg, len, "the state holds the uniform gust's first-order hold with the convected gust");
            }
            held = o->hold_target; /* the value set, which the hold takes the gust to */
        }
        u[c] = o->v[input_slot[c]];
        if (r->convected && c == 2 && (r->u0[2] != 0.0 || r->u1[2] != 0.0)) {
            return refuse(msg, len, "the state's uniform gust is not 0 with the convected gust");
        }
        if (u[c] != held) {
            return refuse(msg, len, "the state's input %s = %s is not the one its model holds",
                          nat_variables[input_slot[c]].name, nat_repr(u[c], a, sizeof a));
        }
    }
    if (!r->flap && o->du[3] != 0.0) {
        return refuse(msg, len, "the state's derivative %g of flap_cmd needs the flap (valid without it: 0)", o->du[3]);
    }
    for (int c = 0; c < AK_CHANNELS; ++c) {
        double lim = nat_input_limit[c];
        if (!(fabs(u[c]) <= lim) || (c == 3 && !r->flap && u[c] != 0.0)) {
            return refuse(msg, len, "the state's input %s = %s is outside its valid range [%g, %g]",
                          nat_variables[input_slot[c]].name, nat_repr(u[c], a, sizeof a), c == 3 && !r->flap ? 0 : -lim,
                          c == 3 && !r->flap ? 0 : lim);
        }
    }
    int nk = r->convected ? ak_line_knot_count(k) : 0;
    if (nk > 0) {
        double *knots = malloc(sizeof(double) * AK_KNOT_SIZE * (size_t)nk);
        int rc = NAT_OK;
        if (knots == NULL) {
            return refuse(msg, len, "out of memory for the state's %d changes of the gust in flight", nk);
        }
        ak_line_get(k, NULL, NULL, knots);
        for (int j = 0; j < nk && rc == NAT_OK; ++j) {
            double value = knots[j * AK_KNOT_SIZE + 2], jump = knots[j * AK_KNOT_SIZE + 4];
            if (!(fabs(value) <= NATIVE_GUST_LIMIT && fabs(jump) <= 2 * NATIVE_GUST_LIMIT)) {
                rc = refuse(msg, len, "the state's change of the gust in flight to %g is outside the gust's valid "
                            "range [%g, %g]", value, -NATIVE_GUST_LIMIT, NATIVE_GUST_LIMIT);
            }
        }
        free(knots);
        return rc;
    }
    return NAT_OK;
}

static int same_parameters(const double *a, const double *b)
{
    for (int i = 0; i < NATIVE_N_VARIABLES; ++i) {
        if (nat_variables[i].causality == FMU_PARAMETER && !same(a[i], b[i])) {
            return 0;
        }
    }
    return 1;
}

/* The whole check; for a state with a run, *fresh is a new run holding it, or NULL when the
 * instance's run has the state's parameters and its probe kernel holds it. */
static int check(nat_model *m, const nat_state *s, decoded *o, nat_run **fresh, char *msg, size_t len)
{
    char a[40];
    int rc = decode(s, o, msg, len);
    *fresh = NULL;
    if (rc != NAT_OK || (rc = check_meta(m, o, msg, len)) != NAT_OK || !o->h.has_run) {
        return rc;
    }
    double U = o->v[NV_U], ratio = o->v[NV_speed_ratio], U_ratio;
    if ((rc = nat_validate(m, o->v, U, msg, len)) != NAT_OK) {
        return rc;
    }
    if (ratio != 0.0) {
        if ((rc = nat_resolve_speed(m, o->v, ratio, &U_ratio, msg, len)) != NAT_OK) {
            return rc;
        }
        if (U_ratio != U) {
            return refuse(msg, len, "the state's U = %s is not speed_ratio U_L (speed_ratio = %g)",
                          nat_repr(U, a, sizeof a), ratio);
        }
    }
    nat_run *r = m->run;
    ak_kernel *k;
    if (r != NULL && same_parameters(o->v, m->v)) {
        if ((k = nat_run_probe(r)) == NULL) {
            return refuse(msg, len, "out of memory for checking the state");
        }
    } else {
        int code;
        if ((r = *fresh = nat_run_new(m, o->v, U, o->h.start_time, &code, msg, len)) == NULL) {
            return code == NAT_EINVAL ? code : refuse(msg, len, "the state's model cannot be set up: %s", msg);
        }
        k = r->k;
    }
    char why[1024];
    if (ak_state_load(k, o->kernel, (size_t)o->h.kernel_bytes, why, sizeof why) != AK_OK ||
        check_loaded(r, k, o, why, sizeof why) != NAT_OK) {
        nat_run_free(*fresh);
        *fresh = NULL;
        return refuse(msg, len, "%s", why);
    }
    return NAT_OK;
}

int nat_state_check(nat_model *m, const nat_state *s, const char *prefix)
{
    decoded o;
    nat_run *fresh;
    char msg[NAT_MSG_LEN];
    int rc = check(m, s, &o, &fresh, msg, sizeof msg);
    nat_run_free(fresh);
    if (rc != NAT_OK) {
        nat_error(m, "%s%s", prefix, msg);
        return -1;
    }
    return 0;
}

fmi2Status nat_state_set(nat_model *m, const nat_state *s)
{
    decoded o;
    nat_run *fresh;
    char msg[NAT_MSG_LEN];
    if (check(m, s, &o, &fresh, msg, sizeof msg) != NAT_OK) {
        return nat_error(m, "setFMUstate: the state is refused: %s", msg);
    }
    if (!o.h.has_run) { /* CoSimSession: none before initialisation */
        nat_run_free(m->run);
        m->run = NULL;
    } else if (fresh != NULL) {
        nat_run_free(m->run);
        m->run = fresh;
    } else { /* the probe holds the state: it becomes the run's kernel */
        ak_kernel *k = m->run->k;
        m->run->k = m->run->probe;
        m->run->probe = k;
    }
    for (int i = 0; i < NATIVE_N_VARIABLES; ++i) {
        if (stored(i)) {
            m->v[i] = o.v[i];
        }
    }
    memcpy(m->du, o.du, sizeof m->du);
    m->hold = o.hold != 0.0;
    m->hold_target = o.hold_target;
    m->start_time = o.h.start_time;
    m->phase = o.h.phase;
    m->out_valid = 0;
    return fmi2OK;
}
