/* The native FMU's model set-up (see model.h): the parameters' validation in the library's order,
 * the speed (U, or speed_ratio U_L), and a run - the coupled system assembled in C at one U, the
 * eigen-decomposition of its regions and the stepping kernel - as airfoil_rom.cosim does it:
 * validate_parameters, resolve_speed, linear_flutter_speed, CoSimSession (its __init__,
 * set_inputs, set_speed, output_values) and airfoil_rom.piecewise (the regions, the input columns
 * and load rows of the kernel, in its channel order).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "flutter.h"
#include "linalg.h"
#include "model.h"
#include "status.h"

/* session.set_inputs: |force_ext|, |moment_ext| <= INPUT_LIMIT, |gust| <= GUST_LIMIT,
 * |flap_cmd| <= FLAP_CMD_LIMIT (airfoil_rom.cosim.spec) */
const double nat_input_limit[AK_CHANNELS] = {NATIVE_INPUT_LIMIT, NATIVE_INPUT_LIMIT, NATIVE_GUST_LIMIT,
                                            NATIVE_FLAP_CMD_LIMIT};
static const int input_slot[AK_CHANNELS] = {NV_force_ext, NV_moment_ext, NV_gust, NV_flap_cmd};
static const int session_order[] = NATIVE_SESSION_ORDER;

static int table_check(int slot, double x, char *msg, size_t len)
{
    const nat_variable *v = &nat_variables[slot];
    return nat_check_range(msg, len, v->name, x, v->has_lo, v->lo, v->lo_open, v->has_hi, v->hi, v->hi_open);
}

/* parameters.check_parameter of a table entry: a real finite and in its range, an integer in its
 * range (ParameterRangeError's message); Booleans are Booleans here */
static int table_value(int slot, double x, char *msg, size_t len)
{
    const nat_variable *v = &nat_variables[slot];
    if (v->type == FMU_REAL) {
        return nat_check_range(msg, len, v->name, x, v->has_lo, v->lo, v->lo_open, v->has_hi, v->hi, v->hi_open);
    }
    if (v->type == FMU_INTEGER && ((v->has_lo && x < v->lo) || (v->has_hi && x > v->hi))) {
        return nat_fail(msg, len, NAT_EINVAL, "%s = %.0f is outside its valid range [%g, %g]", v->name, x, v->lo,
                        v->hi);
    }
    return NAT_OK;
}

static nat_section section_of(const double *v)
{
    nat_section s = {v[NV_mu], v[NV_a], v[NV_x_alpha], v[NV_r_alpha], v[NV_omega_ratio], v[NV_zeta_h],
                     v[NV_zeta_alpha]};
    return s;
}

static nat_flap flap_of(const double *v)
{
    nat_flap f = {v[NV_flap] != 0.0, v[NV_flap_hinge], v[NV_flap_omega], v[NV_flap_zeta]};
    return f;
}

double nat_relaxation(double w) { return w == 0.0 ? NATIVE_AUTO_RELAXATION : w; }

/* airfoil_rom.cosim.spec.validate_parameters (with U given): every parameter against the table in
 * its order, then FlapParams' and SectionParams' own conditions (the critical-damping gap, r_alpha^2 >
 * x_alpha^2); the lattice this FMU's; then check_mode_count (CoSimSession) */
int nat_validate(const nat_model *m, const double *v, double U, char *msg, size_t len)
{
    char r[40];
    int rc;
    for (size_t i = 0; i < sizeof session_order / sizeof session_order[0]; ++i) {
        int slot = session_order[i];
        if ((rc = table_value(slot, slot == NV_U ? U : v[slot], msg, len)) != NAT_OK) {
            return rc;
        }
    }
    nat_section s = section_of(v);
    nat_flap f = flap_of(v);
    if ((rc = nat_flap_check(&f, msg, len)) != NAT_OK || (rc = nat_section_check(&s, msg, len)) != NAT_OK) {
        return rc;
    }
    if (v[NV_n_chord] != NATIVE_N_CHORD || v[NV_n_wake] != NATIVE_N_WAKE ||
        nat_relaxation(v[NV_relaxation]) != NATIVE_RELAXATION) {
        return nat_fail(msg, len, NAT_EINVAL, "the lattice n_chord = %.0f, n_wake = %.0f, relaxation = %s is not "
                        "this FMU's (n_chord = %d, n_wake = %d, relaxation = %g): another lattice is another build: "
                        "python build_fmu.py --native --n-chord %.0f --n-wake %.0f", v[NV_n_chord], v[NV_n_wake],
                        nat_repr(v[NV_relaxation], r, sizeof r), NATIVE_N_CHORD, NATIVE_N_WAKE, NATIVE_RELAXATION,
                        v[NV_n_chord], v[NV_n_wake]);
    }
    return nat_basis_check_modes(&m->basis, (int)v[NV_n_modes], msg, len); /* check_mode_count */
}

/* airfoil_rom.cosim.speed.linear_flutter_speed, cached per configuration (section and ROM) */
int nat_flutter(nat_model *m, const double *v, double *speed, const char **why, char *msg, size_t len)
{
    int rc = nat_validate(m, v, 1.0, msg, len); /* U does not enter U_L */
    if (rc != NAT_OK) {
        return rc;
    }
    double key[9] = {v[NV_mu], v[NV_a], v[NV_x_alpha], v[NV_r_alpha], v[NV_omega_ratio], v[NV_zeta_h],
                     v[NV_zeta_alpha], v[NV_n_modes], v[NV_static_correction]};
    nat_flutter_cache *c = &m->flutter;
    if (!c->valid || memcmp(c->key, key, sizeof key) != 0) {
        nat_section s = section_of(v);
        nat_rom rom = {(int)v[NV_n_modes], v[NV_static_correction] != 0.0};
        nat_flutter_point p;
        rc = nat_flutter_speed(&m->basis, &s, &rom, NULL, &p, c->why, sizeof c->why);
        if (rc != NAT_OK && rc != NAT_ENOFLUTTER) {
            c->valid = 0;
            return nat_fail(msg, len, rc, "%s", c->why);
        }
        c->speed = rc == NAT_OK ? p.speed : NAN;
        if (rc == NAT_OK) {
            c->why[0] = '\0';
        }
        memcpy(c->key, key, sizeof key);
        c->valid = 1;
    }
    *speed = c->speed;
    *why = c->why;
    return NAT_OK;
}

/* airfoil_rom.cosim.speed.resolve_speed */
int nat_resolve_speed(nat_model *m, const double *v, double ratio, double *U, char *msg, size_t len)
{
    double U_L;
    const char *why;
    int rc = table_check(NV_speed_ratio, ratio, msg, len);
    if (rc != NAT_OK) {
        return rc;
    }
    if (ratio == 0.0) {
        *U = v[NV_U];
        return NAT_OK;
    }
    if ((rc = nat_flutter(m, v, &U_L, &why, msg, len)) != NAT_OK) {
        return rc;
    }
    if (!isfinite(U_L)) {
        return nat_fail(msg, len, NAT_EINVAL, "speed_ratio = %g needs the linear flutter speed U_L of this section, "
                        "lattice and ROM, but the root locus has none (%s); set speed_ratio = 0 and give U directly",
                        ratio, why);
    }
    double speed = ratio * U_L, U_MAX = nat_variables[NV_U].hi;
    if (speed > U_MAX) {
        return nat_fail(msg, len, NAT_EINVAL, "speed_ratio = %g gives U = speed_ratio U_L = %g (U_L = %.10g), "
                        "outside U's valid range (0, %g]; valid range of speed_ratio here [0, %.6g]", ratio, speed,
                        U_L, U_MAX, U_MAX / U_L);
    }
    *U = speed;
    return NAT_OK;
}

/* ---- the run ---- */

void nat_run_free(nat_run *r)
{
    if (r == NULL) {
        return;
    }
    ak_free(r->k);
    ak_free(r->probe);
    nat_system_free(&r->sys);
    free(r->block);
    free(r);
}

/* a kernel with the run's regions (PiecewiseSystem.kernel) */
static ak_kernel *make_kernel(const nat_run *r, int *status)
{
    ak_kernel *k = ak_create(&r->cfg, status);
    if (k == NULL) {
        return NULL;
    }
    const nat_system *s = &r->sys;
    for (int key = 1; key >= (r->two_regions ? 0 : 1) && *status == AK_OK; --key) {
        *status = ak_set_region(k, key, r->d[key], r->V[key], r->Vinv[key], s->e, r->B, r->T, s->Ly, s->Lyd, r->Lu);
    }
    if (*status == AK_OK) {
        *status = ak_set_slope_load_rows(k, r->Ls);
    }
    if (*status == AK_OK && r->convected) { /* the front one element wide: dx/U (gust_front_width) */
        double *width = malloc(sizeof(double) * (size_t)s->n_chord);
        for (int i = 0; width != NULL && i < s->n_chord; ++i) {
            width[i] = s->dx / r->U;
        }
        *status = width == NULL ? AK_NO_MEMORY : ak_line_setup(k, s->x_colloc, width, r->U);
        free(width);
    }
    if (*status != AK_OK) {
        ak_free(k);
        return NULL;
    }
    return k;
}

ak_kernel *nat_run_probe(nat_run *r)
{
    int st = AK_OK;
    if (r->probe == NULL) {
        r->probe = make_kernel(r, &st);
    }
    return r->probe;
}

/* piecewise._build: the kernel's channels force_ext, moment_ext, gust, flap_cmd, the points */
static void input_columns(nat_run *r)
{
    const nat_system *s = &r->sys;
    int n = s->n, ni = r->n_inputs, M = s->n_chord;
    for (int i = 0; i < n; ++i) {
        double *B = r->B + (size_t)i * ni, *T = r->T + (size_t)i * ni;
        B[0] = s->B_in[i * s->n_in];
        B[1] = s->B_in[i * s->n_in + 1];
        B[2] = s->B_ghat[i];
        B[3] = r->flap ? s->B_in[i * s->n_in + 2] : 0.0;
        T[2] = s->T_g[i];
        for (int p = 0; r->convected && p < M; ++p) {
            B[4 + p] = s->B_Ghat[(size_t)i * M + p];
            T[4 + p] = s->T_G[(size_t)i * M + p];
        }
    }
    memcpy(r->Lu + 6, s->Lg, 3 * sizeof(double));
    if (r->convected) {
        memcpy(r->Lu + 12, s->Lg_G, 3 * sizeof(double) * (size_t)M);
    }
    nat_slope_load_rows(s, ni, r->Ls);
}

/* the system at U, its regions and a kernel without a state: CoSimSession._assemble and
 * piecewise_system (the regions' eigen-decompositions, refused above cond(V) = 1e12) */
static nat_run *build_run(nat_model *m, const double *v, double U, int *code, char *msg, size_t len)
{
    nat_config c = {section_of(v), {(int)v[NV_n_modes], v[NV_static_correction] != 0.0}, flap_of(v),
                    v[NV_gust_convected] != 0.0, U};
    nat_run *r = calloc(1, sizeof *r);
    *code = nat_validate(m, v, U, msg, len);
    if (*code != NAT_OK || r == NULL || (*code = nat_system_assemble(&r->sys, &m->basis, &c, msg, len)) != NAT_OK) {
        if (r == NULL) {
            *code = nat_fail(msg, len, NAT_ENOMEM, "MemoryError: out of memory for the model");
        }
        nat_run_free(r);
        return NULL;
    }
    const nat_system *s = &r->sys;
    size_t n = (size_t)s->n, M = (size_t)s->n_chord;
    r->U = U, r->flap = c.flap.enabled, r->convected = c.gust_convected;
    r->two_regions = v[NV_alpha_s] != 0.0;
    r->n_inputs = AK_CHANNELS + (r->convected ? (int)M : 0);
    size_t ni = (size_t)r->n_inputs;
    r->block = calloc(2 * (2 * n + 4 * n * n) + 2 * n * ni + 6 * ni + 3 * n + 2 * ni, sizeof(double));
    if (r->block == NULL) {
        *code = nat_fail(msg, len, NAT_ENOMEM, "MemoryError: out of memory for the model");
        nat_run_free(r);
        return NULL;
    }
    double *p = r->block;
    for (int key = 0; key < 2; ++key) {
        r->d[key] = p, p += 2 * n;
        r->V[key] = p, p += 2 * n * n;
        r->Vinv[key] = p, p += 2 * n * n;
    }
    r->B = p, p += n * ni;
    r->T = p, p += n * ni;
    r->Lu = p, p += 3 * ni;
    r->Ls = p, p += 3 * ni;
    r->y = p, p += n;
    r->u0 = p, p += ni;
    r->u1 = p;
    input_columns(r);
    for (int key = 1; key >= (r->two_regions ? 0 : 1); --key) {
        double cond;
        *code = nat_eig_decompose(s->n, key ? s->A_lin : s->A0, 1e12, r->d[key], r->V[key], r->Vinv[key], &cond,
                                  msg, len);
        if (*code != NAT_OK) {
            char why[512];
            snprintf(why, sizeof why, "%s", msg);
            nat_fail(msg, len, *code, "RuntimeError: %s at U = %g", why, U);
            nat_run_free(r);
            return NULL;
        }
    }
    int flap = r->flap;
    ak_config cfg = {s->n, r->convected ? (int)M : 0, s->i_h, s->i_alpha, s->i_alphadot, flap ? s->i_beta : -1,
                     flap ? s->i_betadot : -1, flap ? (c.flap.zeta < 1.0 ? 1 : 2) : 0, v[NV_alpha_s], v[NV_eta_k],
                     v[NV_max_step], NATIVE_ALPHA_LIMIT, NATIVE_H_LIMIT};
    r->cfg = cfg;
    int st = AK_OK;
    r->k = make_kernel(r, &st);
    if (r->k == NULL) {
        *code = nat_fail(msg, len, NAT_EDEFECTIVE, "RuntimeError: the stepping kernel refused the system at U = %g "
                         "(status %d)", U, st);
        nat_run_free(r);
        return NULL;
    }
    return r;
}

/* session.set_inputs: the inputs' ranges, flap_cmd only with a flap, their values in the kernel */
int nat_run_inputs(nat_run *r, const double *u, char *msg, size_t len)
{
    for (int c = 0; c < AK_CHANNELS; ++c) {
        int rc = nat_check_range(msg, len, nat_variables[input_slot[c]].name, u[c], 1, -nat_input_limit[c], 0, 1,
                                 nat_input_limit[c], 0);
        if (rc != NAT_OK) {
            return rc;
        }
    }
    if (u[3] != 0.0 && !r->flap) {
        return nat_fail(msg, len, NAT_EINVAL, "flap_cmd = %g needs the flap: set the parameter flap = true (flap = "
                        "false is the paper's model without a flap, where flap_cmd must be 0)", u[3]);
    }
    if (!r->convected) {
        ak_set_inputs(r->k, u, NULL);
        return NAT_OK;
    }
    /* the leading-edge gust: the kernel's delay line carries it to the points */
    ak_get_inputs(r->k, r->u0, r->u1);
    for (int c = 0; c < AK_CHANNELS; ++c) {
        r->u0[c] = c == 2 ? 0.0 : u[c];
        r->u1[c] = 0.0;
    }
    ak_set_inputs(r->k, r->u0, r->u1);
    if (ak_line_leading_edge(r->k, u[2], 0.0) != AK_OK) {
        return nat_fail(msg, len, NAT_ENOMEM, "out of memory for the convected gust's delay line");
    }
    return NAT_OK;
}

int nat_run_input(nat_run *r, int c, double value, char *msg, size_t len)
{
    int rc = nat_check_range(msg, len, nat_variables[input_slot[c]].name, value, 1, -nat_input_limit[c], 0, 1,
                             nat_input_limit[c], 0);
    if (rc != NAT_OK) {
        return rc;
    }
    if (c == 3 && value != 0.0 && !r->flap) {
        return nat_fail(msg, len, NAT_EINVAL, "flap_cmd = %g needs the flap: set the parameter flap = true (flap = "
                        "false is the paper's model without a flap, where flap_cmd must be 0)", value);
    }
    if (c == 2 && r->convected) {
        return ak_line_leading_edge(r->k, value, 0.0) == AK_OK
                   ? NAT_OK
                   : nat_fail(msg, len, NAT_ENOMEM, "out of memory for the convected gust's delay line");
    }
    ak_get_inputs(r->k, r->u0, r->u1);
    r->u0[c] = value;
    r->u1[c] = 0.0;
    ak_set_inputs(r->k, r->u0, r->u1);
    return NAT_OK;
}

int nat_run_input_rate(nat_run *r, int c, double rate)
{
    if (c == 2 && r->convected) { /* the leading-edge gust's: from its value now */
        double sc[5];
        ak_line_get(r->k, sc, NULL, NULL);
        return ak_line_leading_edge(r->k, sc[2] + sc[3] * (ak_time(r->k) - sc[1]), rate) == AK_OK ? NAT_OK
                                                                                                  : NAT_ENOMEM;
    }
    ak_get_inputs(r->k, r->u0, r->u1);
    r->u1[c] = rate;
    ak_set_inputs(r->k, r->u0, r->u1);
    return NAT_OK;
}

nat_run *nat_run_new(nat_model *m, const double *v, double U, double t0, int *code, char *msg, size_t len)
{
    nat_run *r = build_run(m, v, U, code, msg, len);
    if (r == NULL) {
        return NULL;
    }
    const nat_system *s = &r->sys;
    double u[AK_CHANNELS];
    memset(r->y, 0, sizeof(double) * (size_t)s->n); /* AeroelasticSystem.initial_state */
    r->y[s->i_h] = v[NV_h0];
    r->y[s->i_alpha] = v[NV_alpha0];
    r->y[s->i_hdot] = v[NV_hdot0];
    r->y[s->i_alphadot] = v[NV_alphadot0];
    ak_set_time(r->k, t0);
    ak_set_physical_state(r->k, t0, r->y);
    r->t0 = t0;
    for (int c = 0; c < AK_CHANNELS; ++c) {
        u[c] = v[input_slot[c]];
    }
    if ((*code = nat_run_inputs(r, u, msg, len)) != NAT_OK) {
        nat_run_free(r);
        return NULL;
    }
    return r;
}

/* CoSimSession.set_speed (PiecewiseIntegrator.set_system): the state, the inputs and the delay
 * line carried over; the fronts in flight keep their positions and move on at the new U */
nat_run *nat_run_at(nat_model *m, const nat_run *old, const double *v, double U, int *code, char *msg, size_t len)
{
    nat_run *r = build_run(m, v, U, code, msg, len);
    if (r == NULL) {
        return NULL;
    }
    double t = ak_time(old->k), sc[5];
    ak_get_state(old->k, r->y, NULL);
    ak_get_inputs(old->k, r->u0, r->u1);
    ak_set_time(r->k, t);
    ak_set_inputs(r->k, r->u0, r->u1);
    if (r->convected) {
        int nk = ak_line_knot_count(old->k), M = r->sys.n_chord;
        double *buf = malloc(sizeof(double) * ((size_t)3 * M + (size_t)AK_KNOT_SIZE * nk + 1));
        int st = buf == NULL ? AK_NO_MEMORY : AK_OK;
        if (st == AK_OK) {
            ak_line_get(old->k, sc, buf, buf + 3 * M);
            st = ak_line_set(r->k, sc, buf, buf + 3 * M, nk);
            st = st == AK_OK ? ak_line_speed(r->k, U) : st;
        }
        free(buf);
        if (st != AK_OK) {
            *code = nat_fail(msg, len, NAT_ENOMEM, "MemoryError: the convected gust's delay line (status %d)", st);
            nat_run_free(r);
            return NULL;
        }
    }
    ak_set_physical_state(r->k, t, r->y);
    ak_set_events(r->k, ak_events(old->k));
    r->t0 = old->t0;
    return r;
}

/* CoSimSession.output_values: the kernel's output map (ak_outputs, kernel/outputs.c), the one both
 * FMUs use, into the variables' slots */
void nat_run_outputs(const nat_run *r, double *out)
{
    static const int slot[AK_N_OUTPUTS] = {NV_h,    NV_alpha, NV_hdot, NV_alphadot, NV_lift,
                                           NV_moment, NV_Qh,  NV_Qa,   NV_beta,     NV_hinge_moment};
    const nat_system *s = &r->sys;
    ak_output_map map = {s->i_h, s->i_alpha, s->i_hdot, s->i_alphadot, r->flap ? s->i_beta : -1, r->U,
                         s->inv_inertia};
    double v[AK_N_OUTPUTS];
    ak_outputs(r->k, &map, r->u0, v); /* u0: n_inputs doubles of work space */
    for (int i = 0; i < AK_N_OUTPUTS; ++i)
        out[slot[i]] = v[i];
}
