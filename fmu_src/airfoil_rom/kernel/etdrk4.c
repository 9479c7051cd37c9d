/* ETDRK4 coefficients (phi functions) and the step, as plain functions.
 *
 * Cox, S.M., Matthews, P.C., 2002. Exponential time differencing for stiff systems.
 * J. Comput. Phys. 176, 430-455, Eqs. (26)-(29).
 *
 * In a region's eigen-coordinates z (y_hat = Re(V z)) the system is
 *     z' = D z + e_t g_c(alpha) + c(t),   alpha = Re(c_alpha . z),   c(t) = c0 + c1 s,
 * with g_c the cubic term eta_k d^3 (d = alpha -+ alpha_s; 0 in the band) and c the constant
 * forcing of the region and the inputs (held, c1 = 0, or with slopes). The linear part and the
 * forcing are propagated exactly: their response over h is E z + h phi1(D h) c0 + h^2 phi2(D h) c1.
 * Only the scalar g_c is integrated numerically, so of the stages a_n, b_n, c_n only alpha is
 * formed, from scalar projections:
 *     a_n = E_h u_n + Q N(u_n)                                              (26)
 *     b_n = E_h u_n + Q N(a_n)                                              (27)
 *     c_n = E_h a_n + Q (2 N(b_n) - N(u_n))                                 (28)
 *     u_n+1 = E u_n + h f1 N(u_n) + 2 h f2 (N(a_n) + N(b_n)) + h f3 N(c_n)  (29)
 * with E_h = exp(D h/2), Q = (h/2) phi1(D h/2), f1 = phi1 - 3 phi2 + 4 phi3, f2 = phi2 - 2 phi3,
 * f3 = 4 phi3 - phi2 of D h, N the cubic term through e_t; the forcing enters each stage as its
 * exact response over the stage's interval (half or whole step). For held inputs this is the
 * scheme of Eqs. (26)-(29) with N including the constant forcing, which those weights sum to
 * h phi1(D h) c exactly.
 *
 * The variational mode differentiates the step map: Z = dz/dy0 goes through the same stages with
 * dg = g_c'(alpha) Re(c_alpha . Z) (the exact derivative of the discrete step).
 */
#include <math.h>
#include <stdlib.h>

#include "kernel_internal.h"

double ak_re_dot(const cplx *a, const cplx *b, int m)
{
    double s = 0.0;
    for (int j = 0; j < m; ++j)
        s += creal(a[j] * b[j]);
    return s;
}

/* 1/(j+3)!, j = 11..0: the Taylor series of phi3 (truncation below 1e-17 for |x| < 0.2) */
static const double PHI3_TAYLOR[12] = {
    1.0 / 87178291200.0, 1.0 / 6227020800.0, 1.0 / 479001600.0, 1.0 / 39916800.0,
    1.0 / 3628800.0,     1.0 / 362880.0,     1.0 / 40320.0,     1.0 / 5040.0,
    1.0 / 720.0,         1.0 / 120.0,        1.0 / 24.0,        1.0 / 6.0};

void ak_phi(cplx x, cplx *e, cplx *p1, cplx *p2, cplx *p3)
{
    /* phi3 from its Taylor series where |x| < 0.2, else its closed form (cancellation below
     * ~3e-14 relative); phi2, phi1 from phi_k = x phi_k+1 + 1/k!, stable for small x */
    *e = cexp(x);
    if (cabs(x) < 0.2) {
        cplx t = PHI3_TAYLOR[0];
        for (int j = 1; j < 12; ++j)
            t = t * x + PHI3_TAYLOR[j];
        *p3 = t;
        *p2 = x * t + 0.5;
        *p1 = x * *p2 + 1.0;
    } else {
        cplx x2 = x * x;
        *p1 = (*e - 1.0) / x;
        *p2 = (*e - 1.0 - x) / x2;
        *p3 = (*e - 1.0 - x - 0.5 * x2) / (x2 * x);
    }
}

int ak_step_alloc(ak_step *S, int m)
{
    cplx **arrays[] = {&S->E, &S->P1, &S->P2, &S->Q1, &S->Q2, &S->W1, &S->W2, &S->W3, &S->caE, &S->caEh};
    S->h = 0.0;
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; ++i) {
        *arrays[i] = calloc((size_t)m, sizeof(cplx));
        if (!*arrays[i])
            return AK_NO_MEMORY;
    }
    return AK_OK;
}

void ak_step_release(ak_step *S)
{
    cplx *arrays[] = {S->E, S->P1, S->P2, S->Q1, S->Q2, S->W1, S->W2, S->W3, S->caE, S->caEh};
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; ++i)
        free(arrays[i]);
}

void ak_step_coefficients(const ak_kernel *k, const ak_rdata *R, double h, ak_step *S)
{
    (void)k;
    double k_half = 0.0, k_half_prop = 0.0;
    S->h = h;
    for (int j = 0; j < R->m; ++j) {
        cplx x = R->D[j] * h, E, p1, p2, p3, Eh, q1, q2, q3;
        ak_phi(x, &E, &p1, &p2, &p3);
        S->E[j] = E;
        S->P1[j] = h * p1;
        S->P2[j] = h * h * p2;
        S->caE[j] = R->ca[j] * E;
        if (R->linear) {
            S->Q1[j] = S->Q2[j] = S->W1[j] = S->W2[j] = S->W3[j] = 0.0;
            S->caEh[j] = S->caE[j];
            continue;
        }
        ak_phi(0.5 * x, &Eh, &q1, &q2, &q3);
        S->Q1[j] = 0.5 * h * q1;
        S->Q2[j] = 0.25 * h * h * q2;
        S->caEh[j] = R->ca[j] * Eh;
        S->W1[j] = h * (p1 - 3.0 * p2 + 4.0 * p3) * R->e_t[j];
        S->W2[j] = 2.0 * h * (p2 - 2.0 * p3) * R->e_t[j];
        S->W3[j] = h * (-p2 + 4.0 * p3) * R->e_t[j];
        k_half += creal(R->ca[j] * (S->Q1[j] * R->e_t[j]));
        k_half_prop += creal(R->ca[j] * (Eh * S->Q1[j] * R->e_t[j]));
    }
    S->k_half = k_half;
    S->k_half_prop = k_half_prop;
}

double ak_cubic(const ak_kernel *k, double alpha, int r)
{
    /* the cubic part eta_k d^3 of f(alpha) in region r (Eq. 1; 0 in the freeplay band) */
    if (r == 0)
        return 0.0;
    double d = k->single ? alpha : alpha - r * k->cfg.alpha_s;
    return k->cfg.eta_k * d * d * d;
}

double ak_cubic_slope(const ak_kernel *k, double alpha, int r)
{
    if (r == 0)
        return 0.0;
    double d = k->single ? alpha : alpha - r * k->cfg.alpha_s;
    return 3.0 * k->cfg.eta_k * d * d;
}

static void variational(const ak_kernel *k, const ak_rdata *R, const ak_step *S, int r, const double *a,
                        const cplx *Z, cplx *Z_new, double *dg)
{
    /* Z_new = d(step)/dy0: Eqs. (26)-(29) differentiated, a = alpha of u_n, a_n, b_n, c_n */
    int n = k->n, m = R->m;
    if (R->linear || r == 0) {
        for (int j = 0; j < m; ++j)
            for (int c = 0; c < n; ++c)
                Z_new[j * n + c] = S->E[j] * Z[j * n + c];
        return;
    }
    double su = ak_cubic_slope(k, a[0], r), sa = ak_cubic_slope(k, a[1], r);
    double sb = ak_cubic_slope(k, a[2], r), sc = ak_cubic_slope(k, a[3], r);
    for (int c = 0; c < n; ++c) {
        double du = 0.0, dh = 0.0, df = 0.0;
        for (int j = 0; j < m; ++j) {
            cplx w = Z[j * n + c];
            du += creal(R->ca[j] * w);
            dh += creal(S->caEh[j] * w);
            df += creal(S->caE[j] * w);
        }
        double gu = su * du;
        double ga = sa * (dh + S->k_half * gu);
        double gb = sb * (dh + S->k_half * ga);
        double gc = sc * (df + S->k_half_prop * gu + S->k_half * (2.0 * gb - gu));
        dg[c] = gu;
        dg[n + c] = ga + gb;
        dg[2 * n + c] = gc;
    }
    for (int j = 0; j < m; ++j)
        for (int c = 0; c < n; ++c)
            Z_new[j * n + c] = S->E[j] * Z[j * n + c] + S->W1[j] * dg[c] + S->W2[j] * dg[n + c] +
                               S->W3[j] * dg[2 * n + c];
}

void ak_etdrk4(const ak_kernel *k, const ak_rdata *R, const ak_step *S, int r, const cplx *z,
               const cplx *c0, const cplx *c1, const double *proj0, cplx *z_new, double *proj1,
               const cplx *Z, cplx *Z_new, double *dg)
{
    int m = R->m;
    double a[4] = {0.0, 0.0, 0.0, 0.0};
    if (R->linear || r == 0) {
        for (int j = 0; j < m; ++j)
            z_new[j] = S->E[j] * z[j] + S->P1[j] * c0[j] + (c1 ? S->P2[j] * c1[j] : 0.0);
    } else {
        double alpha_u = proj0 ? proj0[0] : ak_re_dot(R->ca, z, m);
        double alpha_free = 0.0, alpha_half_free = 0.0, f_half = 0.0, f_full = 0.0;
        for (int j = 0; j < m; ++j) {
            cplx F = S->P1[j] * c0[j] + (c1 ? S->P2[j] * c1[j] : 0.0);
            cplx Fh = S->Q1[j] * c0[j] + (c1 ? S->Q2[j] * c1[j] : 0.0);
            alpha_free += creal(S->caE[j] * z[j]);
            alpha_half_free += creal(S->caEh[j] * z[j]);
            f_half += creal(R->ca[j] * Fh);
            f_full += creal(R->ca[j] * F);
            z_new[j] = F;  /* the forcing's exact response; the rest is added below */
        }
        double k_half = S->k_half;
        double g_u = ak_cubic(k, alpha_u, r);
        a[0] = alpha_u;
        a[1] = alpha_half_free + k_half * g_u + f_half;            /* alpha of a_n, Eq. (26) */
        double g_a = ak_cubic(k, a[1], r);
        a[2] = alpha_half_free + k_half * g_a + f_half;            /* alpha of b_n, Eq. (27) */
        double g_b = ak_cubic(k, a[2], r);
        a[3] = alpha_free + S->k_half_prop * g_u + k_half * (2.0 * g_b - g_u) + f_full;  /* (28) */
        double g_c = ak_cubic(k, a[3], r);
        for (int j = 0; j < m; ++j)                                 /* Eq. (29) */
            z_new[j] += S->E[j] * z[j] + S->W1[j] * g_u + S->W2[j] * (g_a + g_b) + S->W3[j] * g_c;
    }
    if (proj1) {
        proj1[0] = ak_re_dot(R->ca, z_new, m);
        proj1[1] = ak_re_dot(R->cad, z_new, m);
    }
    if (Z && Z_new)
        variational(k, R, S, r, a, Z, Z_new, dg);
}
