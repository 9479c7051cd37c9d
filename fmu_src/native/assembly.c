/* The coupled aeroelastic system in C: validation, the section's matrices, the aerodynamic,
 * kinematic and structural rows of A_bar, B_bar (Eqs. 31-38) and the integrator split
 * y' = A0 y + e f(alpha) + B_in F_ext, as airfoil_rom.aeroelastic.aeroelastic_system computes
 * them (read that module's docstring for the derivation and the departures from the printed
 * paper; the function comments below name the Python function each one follows). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "assembly.h"
#include "assembly_internal.h"
#include "linalg.h"
#include "parameter_ranges.h" /* generated from the parameter table (build_native.ranges_header) */
#include "status.h"

#define PI 3.14159265358979323846
#define DEFAULT_HINGE 0.6       /* airfoil_rom.flap.DEFAULT_HINGE */
#define ZETA_CRITICAL_GAP 1e-6  /* airfoil_rom.parameters.ZETA_CRITICAL_GAP */
#define MAX_MODES 4000          /* RomParams: n_modes in [0, 4000], 0 the automatic R */

/* airfoil_rom.flap.flap_geometry: the nearest panel edge -1 + j dx (Python's round: ties to even,
 * which rint gives in the default rounding mode), 1 <= j <= M - 1. */
int nat_flap_geometry(int n_chord, double hinge, double *hinge_used, int *first_panel, char *msg,
                      size_t msg_len)
{
    double dx = 2.0 / n_chord, j;
    int rc = NAT_CHECK_flap_hinge(msg, msg_len, hinge);
    if (rc != NAT_OK) {
        return rc;
    }
    j = rint((hinge + 1.0) / dx);
    if (!(j >= 1.0 && j <= n_chord - 1)) {
        return nat_fail(msg, msg_len, NAT_EINVAL, "flap_hinge = %g leaves no whole chord element on the flap "
                        "or ahead of it for n_chord = %d (panel edges every %g); valid range [%g, %g]",
                        hinge, n_chord, dx, -1 + dx, 1 - dx);
    }
    *hinge_used = -1.0 + j * dx;
    *first_panel = (int)j;
    return NAT_OK;
}

/* SectionParams.__post_init__, in its order. */
int nat_section_check(const nat_section *s, char *msg, size_t len)
{
    int rc;
    if ((rc = NAT_CHECK_mu(msg, len, s->mu)) ||
        (rc = NAT_CHECK_zeta_h(msg, len, s->zeta_h)) ||
        (rc = NAT_CHECK_zeta_alpha(msg, len, s->zeta_alpha)) ||
        (rc = NAT_CHECK_a(msg, len, s->a)) ||
        (rc = NAT_CHECK_x_alpha(msg, len, s->x_alpha)) ||
        (rc = NAT_CHECK_r_alpha(msg, len, s->r_alpha)) ||
        (rc = NAT_CHECK_omega_ratio(msg, len, s->omega_ratio))) {
        return rc;
    }
    if (s->r_alpha * s->r_alpha <= s->x_alpha * s->x_alpha) {
        return nat_fail(msg, len, NAT_EINVAL, "r_alpha^2 = %g must exceed x_alpha^2 = %g (valid range "
                        "|x_alpha| < r_alpha) so that the mass matrix is positive definite",
                        s->r_alpha * s->r_alpha, s->x_alpha * s->x_alpha);
    }
    return NAT_OK;
}

/* FlapParams.__post_init__, in its order. */
int nat_flap_check(const nat_flap *f, char *msg, size_t len)
{
    int rc;
    if ((rc = NAT_CHECK_flap_hinge(msg, len, f->hinge)) ||
        (rc = NAT_CHECK_flap_omega(msg, len, f->omega)) ||
        (rc = NAT_CHECK_flap_zeta(msg, len, f->zeta))) {
        return rc;
    }
    if (fabs(f->zeta - 1.0) < ZETA_CRITICAL_GAP) {
        return nat_fail(msg, len, NAT_EINVAL, "flap_zeta = %g is (too close to) critical damping, where "
                        "the actuator's matrix is defective and the exponential integrator cannot "
                        "diagonalise it; valid range [0, 10] except |flap_zeta - 1| < %g (use 0.999 or "
                        "1.001: the response differs by O(|flap_zeta - 1|))", f->zeta, ZETA_CRITICAL_GAP);
    }
    return NAT_OK;
}

int nat_config_check(const nat_basis *b, const nat_config *c, char *msg, size_t msg_len)
{
    double used;
    int first, rc;
    if (b == NULL || c == NULL || b->block_ == NULL) {
        return nat_fail(msg, msg_len, NAT_EINVAL, "the assembly needs a loaded lattice basis and a "
                        "configuration (NULL given)");
    }
    if ((rc = nat_section_check(&c->section, msg, msg_len)) != NAT_OK) {
        return rc;
    }
    if (c->flap.enabled != 0 && c->flap.enabled != 1) {
        return nat_fail(msg, msg_len, NAT_EINVAL, "flap must be a FlapParams or None, got %d",
                        c->flap.enabled);
    }
    if (c->flap.enabled && (rc = nat_flap_check(&c->flap, msg, msg_len)) != NAT_OK) {
        return rc;
    }
    if (c->rom.n_modes < 0 || c->rom.n_modes > MAX_MODES) {
        return nat_fail(msg, msg_len, NAT_EINVAL, "n_modes = %d is outside its valid range [0, %d]",
                        c->rom.n_modes, MAX_MODES);
    }
    if (c->rom.static_correction != 0 && c->rom.static_correction != 1) {
        return nat_fail(msg, msg_len, NAT_EINVAL, "static_correction must be a bool, got %d",
                        c->rom.static_correction);
    }
    if (c->gust_convected != 0 && c->gust_convected != 1) {
        return nat_fail(msg, msg_len, NAT_EINVAL, "gust_convected must be a Boolean, got %d",
                        c->gust_convected);
    }
    if ((rc = NAT_CHECK_U(msg, msg_len, c->U)) != NAT_OK ||
        (rc = nat_basis_check_modes(b, c->rom.n_modes, msg, msg_len)) != NAT_OK) {
        return rc;
    }
    return nat_flap_geometry(b->n_chord, c->flap.enabled ? c->flap.hinge : fmin(DEFAULT_HINGE, 1.0 - b->dx),
                             &used, &first, msg, msg_len);
}

/* lattice_geometry, load_vectors (Eq. 32), hinge_load_vectors (flap.py), downwash_matrices
 * (Eq. 34) with flap_downwash, and section_coupling's Q1, Q2, M_bar, K_bar, C_bar (structure.py,
 * with _flap_extension's actuator entries). */
static void section_matrices(nat_system *s, nat_coupling_ *w, const nat_config *c)
{
    const nat_section *sec = &c->section;
    int j, M = w->M, nd = w->nd, first;
    double dx = w->dx, a = sec->a, hk = 0.0, harm = 0.0, inv, r2 = sec->r_alpha * sec->r_alpha;
    nat_flap_geometry(M, c->flap.enabled ? c->flap.hinge : fmin(DEFAULT_HINGE, 1.0 - dx), &s->hinge, &first,
                      NULL, 0);
    for (j = 0; j < M; j++) {
        w->xi[j] = -1.0 + dx * ((double)j + 0.25);
        s->x_colloc[j] = -1.0 + dx * ((double)j + 0.75);
    }
    for (j = M - 1; j >= 0; j--) { /* the reversed cumulative sums of load_vectors, hinge_load_vectors */
        double arm = j >= first ? w->xi[j] - s->hinge : 0.0;
        w->F1[j] = 1.0;
        w->F2[j] = dx * (double)(M - j);
        w->G1[j] = -(w->xi[j] - a);
        hk += w->xi[j] - a;
        w->G2[j] = -dx * hk;
        w->H1[j] = -arm;
        harm += arm;
        w->H2[j] = -dx * harm;
    }
    s->inv_inertia = inv = 1.0 / (PI * sec->mu * r2);
    memset(w->Mbar, 0, sizeof(double) * (size_t)nd * nd);
    memset(w->Klin, 0, sizeof(double) * (size_t)nd * nd);
    memset(w->Cbar, 0, sizeof(double) * (size_t)nd * nd);
    for (j = 0; j < M; j++) {
        int on = c->flap.enabled && j >= first;
        AT(w->E1, nd, j, 0) = 1.0;
        AT(w->E1, nd, j, 1) = s->x_colloc[j] - a;
        AT(w->E2, nd, j, 0) = 0.0;
        AT(w->E2, nd, j, 1) = 1.0;
        AT(w->Q1, M, 0, j) = inv * -w->F1[j];
        AT(w->Q1, M, 1, j) = inv * w->G1[j];
        AT(w->Q2, M, 0, j) = inv * -w->F2[j];
        AT(w->Q2, M, 1, j) = inv * w->G2[j];
        if (nd == 3) {
            AT(w->E1, nd, j, 2) = on ? s->x_colloc[j] - s->hinge : 0.0;
            AT(w->E2, nd, j, 2) = on ? 1.0 : 0.0;
            AT(w->Q1, M, 2, j) = 0.0;
            AT(w->Q2, M, 2, j) = 0.0;
        }
    }
    AT(w->Mbar, nd, 0, 0) = 1.0 / r2;
    AT(w->Mbar, nd, 0, 1) = AT(w->Mbar, nd, 1, 0) = sec->x_alpha / r2;
    AT(w->Mbar, nd, 1, 1) = 1.0;
    AT(w->Klin, nd, 0, 0) = sec->omega_ratio * sec->omega_ratio / r2;
    AT(w->Klin, nd, 1, 1) = 1.0;
    AT(w->Cbar, nd, 0, 0) = 2.0 * sec->zeta_h * sec->omega_ratio / r2;
    AT(w->Cbar, nd, 1, 1) = 2.0 * sec->zeta_alpha;
    if (nd == 3) {
        AT(w->Mbar, nd, 2, 2) = 1.0;
        AT(w->Klin, nd, 2, 2) = c->flap.omega * c->flap.omega;
        AT(w->Cbar, nd, 2, 2) = 2.0 * c->flap.zeta * c->flap.omega;
    }
}

/* P K_w K_s C_c = -P K_w B_c^-1 C_c + (P K_w Psi_R) Lam_R^-1 Bq_R (Eq. A.4; reduction.py's
 * static_correction and _reduced), zero without the static correction or for R = n_wake. */
static int static_correction(nat_coupling_ *w, const nat_basis *b, int on, char *msg, size_t len)
{
    int i, j, c, R = w->R, M = w->M;
    if (!on || R >= w->nw) {
        memset(w->PKwKs, 0, sizeof(double) * (size_t)M * M);
        return NAT_OK;
    }
    for (c = 0; c < R; c++) { /* Y = Lam_R^-1 Bq_R, block by block */
        const double *q0 = w->Bq + (size_t)c * M;
        if (c + 1 < R && b->second_of_pair[c + 1]) {
            double re = b->lam_diag[c], im = b->lam_off[c], den = re * re + im * im;
            for (j = 0; j < M; j++) {
                AT(w->Y, M, c, j) = (re * q0[j] - im * q0[j + M]) / den;
                AT(w->Y, M, c + 1, j) = (im * q0[j] + re * q0[j + M]) / den;
            }
            c++;
        } else {
            if (b->lam_diag[c] == 0.0) {
                return nat_fail(msg, len, NAT_ESINGULAR, "Singular matrix (Lam_R has a zero eigenvalue at "
                                "mode %d: no static correction)", c);
            }
            for (j = 0; j < M; j++) {
                AT(w->Y, M, c, j) = q0[j] / b->lam_diag[c];
            }
        }
    }
    for (i = 0; i < M; i++) {
        for (j = 0; j < M; j++) {
            double t = 0.0;
            for (c = 0; c < R; c++) {
                t += AT(w->PKwPsi, w->nw, i, c) * AT(w->Y, M, c, j);
            }
            AT(w->PKwKs, M, i, j) = t - AT(b->PKwBcinvCc, M, i, j);
        }
    }
    return NAT_OK;
}

/* aerodynamic_rows (Eq. 38b), kinematic_rows and structural_rows (Eqs. 31, 36 / Appendix A
 * with U A_c32 moved to the u' column of B_bar). */
static void coupled_rows(nat_system *s, nat_coupling_ *w, const nat_basis *b)
{
    int i, j, k, R = w->R, nd = w->nd, ns = w->ns, M = w->M, u0 = R, v0 = R + nd;
    double U = w->U, dx = w->dx, *A = s->A_bar, *B = s->B_bar;
    memset(A, 0, sizeof(double) * (size_t)ns * ns);
    memset(B, 0, sizeof(double) * (size_t)ns * ns);
    nat_matmul(nd, M, M, w->Q1, w->P, w->Q1P);
    nat_matmul(nd, M, M, w->Q2, w->P, w->Q2P);
    nat_matmul(nd, M, M, w->Q1, w->PKwKs, w->Q1K);
    nat_matmul(nd, M, M, w->Q2, w->PKwKs, w->Q2K);
    for (i = 0; i < R; i++) { /* q' - Bq E1 u'' = (U/dx) Lam q + U Bq E2 u' */
        AT(A, ns, i, i) = 1.0;
        for (k = 0; k < nd; k++) {
            double t1 = 0.0, t2 = 0.0;
            for (j = 0; j < M; j++) {
                t1 += AT(w->Bq, M, i, j) * AT(w->E1, nd, j, k);
                t2 += AT(w->Bq, M, i, j) * AT(w->E2, nd, j, k);
            }
            AT(A, ns, i, v0 + k) = -t1;
            AT(B, ns, i, v0 + k) = U * t2;
        }
        AT(B, ns, i, i) = (U / dx) * b->lam_diag[i];
        if (i + 1 < R && b->second_of_pair[i + 1]) {
            AT(B, ns, i, i + 1) = (U / dx) * b->lam_off[i];
            AT(B, ns, i + 1, i) = (U / dx) * -b->lam_off[i];
        }
    }
    for (k = 0; k < nd; k++) { /* (u)' = u' */
        AT(A, ns, u0 + k, u0 + k) = 1.0;
        AT(B, ns, u0 + k, v0 + k) = 1.0;
    }
    for (i = 0; i < nd; i++) { /* the structural rows */
        for (j = 0; j < R; j++) {
            double t = 0.0;
            for (k = 0; k < M; k++) {
                t += AT(w->Q2, M, i, k) * AT(w->PKwPsi, w->nw, k, j);
            }
            AT(A, ns, v0 + i, j) = t;
            t = 0.0;
            for (k = 0; k < M; k++) {
                t += AT(w->Q1, M, i, k) * AT(w->PKwPsi, w->nw, k, j);
            }
            AT(B, ns, v0 + i, j) = -U * t;
        }
        for (j = 0; j < nd; j++) {
            double q2pe1 = 0.0, q1ke1 = 0.0, q2ke2 = 0.0, q1pe2 = 0.0, q1pe1 = 0.0, q2pe2 = 0.0, q1ke2 = 0.0;
            for (k = 0; k < M; k++) {
                double e1 = AT(w->E1, nd, k, j), e2 = AT(w->E2, nd, k, j);
                q2pe1 += AT(w->Q2P, M, i, k) * e1;
                q1ke1 += AT(w->Q1K, M, i, k) * e1;
                q2ke2 += AT(w->Q2K, M, i, k) * e2;
                q1pe2 += AT(w->Q1P, M, i, k) * e2;
                q1pe1 += AT(w->Q1P, M, i, k) * e1;
                q2pe2 += AT(w->Q2P, M, i, k) * e2;
                q1ke2 += AT(w->Q1K, M, i, k) * e2;
            }
            AT(A, ns, v0 + i, v0 + j) = AT(w->Mbar, nd, i, j) - q2pe1 + dx * (q1ke1 + q2ke2);
            AT(B, ns, v0 + i, u0 + j) = -AT(w->Klin, nd, i, j) + U * U * q1pe2;
            AT(B, ns, v0 + i, v0 + j) = U * (q1pe1 + q2pe2 - dx * q1ke2) - AT(w->Cbar, nd, i, j);
        }
    }
}

/* integrator_split: A_bar^-1 (unit rows of beta, beta'' kept exact with a flap), A0 = A_bar^-1 B0
 * with B0 = B_bar without the linear pitch spring, e = -A_bar^-1 (pitch row), B_in; and A_lin. */
static int integrator_split(nat_system *s, nat_coupling_ *w, const nat_config *c, char *msg, size_t len)
{
    int i, j, ns = w->ns, R = w->R;
    double *Ai = w->A_inv;
    memcpy(w->lu, s->A_bar, sizeof(double) * (size_t)ns * ns);
    if (nat_lu_factor(ns, w->lu, w->piv) != NAT_OK) {
        return nat_fail(msg, len, NAT_ESINGULAR, "Singular matrix (A_bar of Eq. 35 at U = %g)", w->U);
    }
    memset(Ai, 0, sizeof(double) * (size_t)ns * ns);
    for (i = 0; i < ns; i++) {
        AT(Ai, ns, i, i) = 1.0;
    }
    nat_lu_solve(ns, w->lu, w->piv, Ai, ns);
    if (c->flap.enabled) {
        int rows[2] = {R + 2, ns - 1};
        for (i = 0; i < 2; i++) {
            for (j = 0; j < ns; j++) {
                AT(Ai, ns, rows[i], j) = j == rows[i] ? 1.0 : 0.0;
            }
        }
    }
    memcpy(w->lu, s->B_bar, sizeof(double) * (size_t)ns * ns); /* B0 (the LU is no longer needed) */
    AT(w->lu, ns, s->i_alphadot, s->i_alpha) += 1.0;
    nat_matmul(ns, ns, ns, Ai, w->lu, s->A0);
    memcpy(s->A_lin, s->A0, sizeof(double) * (size_t)ns * ns);
    for (i = 0; i < ns; i++) {
        s->e[i] = -AT(Ai, ns, i, s->i_alphadot);
        AT(s->A_lin, ns, i, s->i_alpha) += s->e[i];
        AT(s->B_in, s->n_in, i, 0) = AT(Ai, ns, i, s->i_hdot);
        AT(s->B_in, s->n_in, i, 1) = AT(Ai, ns, i, s->i_alphadot);
        if (c->flap.enabled) {
            AT(s->B_in, s->n_in, i, 2) = c->flap.omega * c->flap.omega * AT(Ai, ns, i, s->i_betadot);
        }
    }
    return NAT_OK;
}

int nat_system_reserve_(nat_system *s, nat_coupling_ *w, const nat_basis *b, const nat_config *c, char *msg,
                        size_t msg_len)
{
    int nd = c->flap.enabled ? 3 : 2, R = c->rom.n_modes, M = b->n_chord;
    size_t need = nat_layout_(s, w, NULL, R, nd, M, c->gust_convected);
    s->n = 0;
    if (s->block_ == NULL || s->capacity_ < need) {
        free(s->block_);
        s->capacity_ = 0;
        s->block_ = malloc(sizeof(double) * need);
        if (s->block_ == NULL) {
            return nat_fail(msg, msg_len, NAT_ENOMEM, "out of memory for the coupled system (%lu doubles)",
                            (unsigned long)need);
        }
        s->capacity_ = need;
    }
    nat_layout_(s, w, (double *)s->block_, R, nd, M, c->gust_convected);
    w->R = R;
    w->nd = nd;
    w->ns = R + 2 * nd;
    w->M = M;
    w->nw = b->n_wake;
    w->U = c->U;
    w->dx = b->dx;
    w->P = b->P;
    w->PKwPsi = b->PKwPsi;
    w->Bq = b->Bq;
    s->n_aero = R;
    s->n_dof = nd;
    s->n_chord = M;
    s->n_in = nd;
    s->i_h = R;
    s->i_alpha = R + 1;
    s->i_beta = nd == 3 ? R + 2 : -1;
    s->i_hdot = R + nd;
    s->i_alphadot = R + nd + 1;
    s->i_betadot = nd == 3 ? R + 5 : -1;
    s->gust_convected = c->gust_convected;
    s->U = c->U;
    s->dx = b->dx;
    return NAT_OK;
}

int nat_assemble_linear_(nat_system *s, nat_coupling_ *w, const nat_basis *b, const nat_config *c, char *msg,
                         size_t msg_len)
{
    int rc = nat_system_reserve_(s, w, b, c, msg, msg_len);
    if (rc != NAT_OK) {
        return rc;
    }
    section_matrices(s, w, c);
    if ((rc = static_correction(w, b, c->rom.static_correction, msg, msg_len)) != NAT_OK) {
        return rc;
    }
    coupled_rows(s, w, b);
    return integrator_split(s, w, c, msg, msg_len);
}

int nat_system_assemble(nat_system *s, const nat_basis *b, const nat_config *c, char *msg, size_t msg_len)
{
    nat_coupling_ w;
    nat_config resolved;
    int rc;
    if (s == NULL) {
        return nat_fail(msg, msg_len, NAT_EINVAL, "nat_system_assemble: the system is NULL");
    }
    s->n = 0;
    if ((rc = nat_config_check(b, c, msg, msg_len)) != NAT_OK) {
        return rc;
    }
    resolved = *c; /* n_modes = 0: the automatic R of this lattice */
    resolved.rom.n_modes = nat_basis_resolve_modes(b, c->rom.n_modes);
    if ((rc = nat_assemble_linear_(s, &w, b, &resolved, msg, msg_len)) != NAT_OK) {
        s->n = 0;
        return rc;
    }
    nat_gust_and_loads_(s, &w);
    s->n = w.ns;
    return NAT_OK;
}

void nat_system_free(nat_system *s)
{
    if (s != NULL) {
        free(s->block_);
        memset(s, 0, sizeof *s);
    }
}
