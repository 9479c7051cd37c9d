/* The gust columns and the load rows of the coupled system, and the layout of its memory block
 * (see assembly.h): airfoil_rom.gust_columns' uniform_gust_columns, convected_gust_columns,
 * airfoil_rom.coupling.circulation_rows (Eqs. 13a, 25, 29, 33) and AeroelasticSystem.load_rows /
 * gust_load_rows (Eq. 30). */
#include <stdlib.h>
#include <string.h>

#include "assembly_loads.h"
#include "linalg.h"

size_t nat_layout_(nat_system *s, nat_coupling_ *w, double *base, int R, int nd, int M, int convected)
{
    size_t off = 0, ns = (size_t)R + 2 * (size_t)nd, m = (size_t)M, d = (size_t)nd;
    double *pv = NULL;
#define TAKE(ptr, count)                                                                                     \
    do {                                                                                                     \
        if (base != NULL) {                                                                                  \
            (ptr) = base + off;                                                                              \
        }                                                                                                    \
        off += (count);                                                                                      \
    } while (0)
    TAKE(s->A_bar, ns * ns);
    TAKE(s->B_bar, ns * ns);
    TAKE(s->A0, ns * ns);
    TAKE(s->A_lin, ns * ns);
    TAKE(s->e, ns);
    TAKE(s->B_in, ns * d);
    TAKE(s->B_g, ns);
    TAKE(s->T_g, ns);
    TAKE(s->B_ghat, ns);
    TAKE(s->Ga_g, m);
    TAKE(s->Ly, ns * 3);
    TAKE(s->Lyd, ns * 3);
    TAKE(s->x_colloc, m);
    if (convected) {
        TAKE(s->B_G, ns * m);
        TAKE(s->T_G, ns * m);
        TAKE(s->B_Ghat, ns * m);
        TAKE(s->Ga_G, m * m);
        TAKE(s->Lg_G, m * 3);
        TAKE(s->Lgd_G, m * 3);
        TAKE(s->delays, m);
        TAKE(w->d_G, ns * m);
        TAKE(w->b_G, ns * m);
    } else if (base != NULL) {
        s->B_G = s->T_G = s->B_Ghat = s->Ga_G = s->Lg_G = s->Lgd_G = s->delays = NULL;
        w->d_G = w->b_G = NULL;
    }
    TAKE(w->E1, m * d);
    TAKE(w->E2, m * d);
    TAKE(w->Q1, d * m);
    TAKE(w->Q2, d * m);
    TAKE(w->Q1P, d * m);
    TAKE(w->Q2P, d * m);
    TAKE(w->Q1K, d * m);
    TAKE(w->Q2K, d * m);
    TAKE(w->PKwKs, m * m);
    TAKE(w->PE1, m * d);
    TAKE(w->PE2, m * d);
    TAKE(w->KE1, m * d);
    TAKE(w->KE2, m * d);
    TAKE(w->Y, (size_t)R * m);
    TAKE(w->Mbar, d * d);
    TAKE(w->Klin, d * d);
    TAKE(w->Cbar, d * d);
    TAKE(w->F1, m);
    TAKE(w->F2, m);
    TAKE(w->G1, m);
    TAKE(w->G2, m);
    TAKE(w->H1, m);
    TAKE(w->H2, m);
    TAKE(w->xi, m);
    TAKE(w->A_inv, ns * ns);
    TAKE(w->lu, ns * ns);
    TAKE(pv, ns); /* the pivots, ints in the space of ns doubles */
    TAKE(w->Ga_y, m * ns);
    TAKE(w->Ga_yd, m * ns);
    TAKE(w->Gd_y, m * ns);
    TAKE(w->Gd_yd, m * ns);
    TAKE(w->d_g, ns);
    TAKE(w->b_g, ns);
#undef TAKE
    if (base != NULL) {
        w->piv = (int *)(void *)pv;
    }
    return off;
}

/* y = a x for an n x n a. */
static void matvec(int n, const double *a, const double *x, double *y)
{
    nat_matmul(n, n, 1, a, x, y);
}

/* uniform_gust_columns: W += U g 1_M; b_g multiplies g, d_g multiplies g' and is removed by
 * y = y_hat + T_g g, T_g = A_bar^-1 d_g. */
static void uniform_gust(nat_system *s, nat_coupling_ *w)
{
    int i, j, R = w->R, nd = w->nd, ns = w->ns, M = w->M, v0 = R + nd;
    double U = w->U, dx = w->dx;
    memset(w->d_g, 0, sizeof(double) * (size_t)ns);
    memset(w->b_g, 0, sizeof(double) * (size_t)ns);
    for (i = 0; i < R; i++) {
        double t = 0.0;
        for (j = 0; j < M; j++) {
            t += U * AT(w->Bq, M, i, j);
        }
        w->d_g[i] = t;
    }
    for (i = 0; i < nd; i++) {
        double q1p = 0.0, q2p = 0.0, q1k = 0.0;
        for (j = 0; j < M; j++) {
            q1p += AT(w->Q1P, M, i, j);
            q2p += AT(w->Q2P, M, i, j);
            q1k += AT(w->Q1K, M, i, j);
        }
        w->b_g[v0 + i] = U * U * q1p;
        w->d_g[v0 + i] = U * q2p - U * dx * q1k;
    }
    matvec(ns, w->A_inv, w->d_g, s->T_g);
    matvec(ns, w->A_inv, w->b_g, s->B_g);
    matvec(ns, s->A0, s->T_g, s->B_ghat);
    for (i = 0; i < ns; i++) {
        s->B_ghat[i] += s->B_g[i];
    }
    for (i = 0; i < M; i++) {
        double t = 0.0;
        for (j = 0; j < M; j++) {
            t += U * AT(w->P, M, i, j);
        }
        s->Ga_g[i] = t;
    }
}

/* convected_gust_columns: the uniform gust's columns per collocation point (1_M -> e_i). */
static void convected_gust(nat_system *s, nat_coupling_ *w)
{
    int i, j, R = w->R, nd = w->nd, ns = w->ns, M = w->M, v0 = R + nd;
    double U = w->U, dx = w->dx;
    memset(w->d_G, 0, sizeof(double) * (size_t)ns * M);
    memset(w->b_G, 0, sizeof(double) * (size_t)ns * M);
    for (i = 0; i < R; i++) {
        for (j = 0; j < M; j++) {
            AT(w->d_G, M, i, j) = U * AT(w->Bq, M, i, j);
        }
    }
    for (i = 0; i < nd; i++) {
        for (j = 0; j < M; j++) {
            AT(w->b_G, M, v0 + i, j) = U * U * AT(w->Q1P, M, i, j);
            AT(w->d_G, M, v0 + i, j) = U * AT(w->Q2P, M, i, j) - U * dx * AT(w->Q1K, M, i, j);
        }
    }
    nat_matmul(ns, ns, M, w->A_inv, w->d_G, s->T_G);
    nat_matmul(ns, ns, M, w->A_inv, w->b_G, s->B_G);
    nat_matmul(ns, ns, M, s->A0, s->T_G, s->B_Ghat);
    for (i = 0; i < ns * M; i++) {
        s->B_Ghat[i] += s->B_G[i];
    }
    for (i = 0; i < M * M; i++) {
        s->Ga_G[i] = U * w->P[i];
    }
    for (i = 0; i < M; i++) {
        s->delays[i] = (s->x_colloc[i] + 1.0) / U;
    }
}

/* circulation_rows: Gamma_a = Ga_y y + Ga_yd y', Gamma_a' = Gd_y y + Gd_yd y' (M x ns each). */
static void circulation_rows(nat_coupling_ *w)
{
    int i, k, R = w->R, nd = w->nd, ns = w->ns, M = w->M, u0 = R, v0 = R + nd;
    double U = w->U, dx = w->dx;
    nat_matmul(M, M, nd, w->P, w->E1, w->PE1);
    nat_matmul(M, M, nd, w->P, w->E2, w->PE2);
    nat_matmul(M, M, nd, w->PKwKs, w->E1, w->KE1);
    nat_matmul(M, M, nd, w->PKwKs, w->E2, w->KE2);
    memset(w->Ga_y, 0, sizeof(double) * 4 * (size_t)M * ns); /* Ga_y .. Gd_yd are consecutive */
    for (i = 0; i < M; i++) {
        for (k = 0; k < R; k++) {
            AT(w->Ga_y, ns, i, k) = -AT(w->PKwPsi, w->nw, i, k);
            AT(w->Gd_yd, ns, i, k) = -AT(w->PKwPsi, w->nw, i, k);
        }
        for (k = 0; k < nd; k++) {
            double pe1 = AT(w->PE1, nd, i, k), pe2 = AT(w->PE2, nd, i, k);
            double ke1 = AT(w->KE1, nd, i, k), ke2 = AT(w->KE2, nd, i, k);
            AT(w->Ga_y, ns, i, u0 + k) = U * pe2;
            AT(w->Ga_y, ns, i, v0 + k) = pe1 - dx * ke2;
            AT(w->Ga_yd, ns, i, v0 + k) = -(dx / U) * ke1;
            AT(w->Gd_y, ns, i, v0 + k) = U * pe2;
            AT(w->Gd_yd, ns, i, v0 + k) = pe1 - dx * ke2;
        }
    }
}

/* gust_rate_row and gust_rate_rows (docs/gust.md, section 2): Lgd = U Ga_gd FG1 + Ga_g FG2 and per
 * point Lgd_G = U Ga_Gd^T FG1 + Ga_G^T FG2, with Ga_Gd = -dx PKwKs (zero without the static
 * correction) and Ga_gd = Ga_Gd 1_M. */
static void rate_rows(nat_system *s, const nat_coupling_ *w)
{
    const double *fg1[3] = {w->F1, w->G1, w->H1}, *fg2[3] = {w->F2, w->G2, w->H2};
    int i, j, t, M = w->M;
    double U = w->U, dx = w->dx;
    for (t = 0; t < 3; t++) {
        double a = 0.0;
        for (i = 0; i < M; i++) {
            double gd = 0.0;
            for (j = 0; j < M; j++) {
                gd += -dx * AT(w->PKwKs, M, i, j);
            }
            a += U * gd * fg1[t][i] + s->Ga_g[i] * fg2[t][i];
        }
        s->Lgd[t] = a;
        for (j = 0; s->gust_convected && j < M; j++) {
            double h = 0.0;
            for (i = 0; i < M; i++) {
                h += U * (-dx * AT(w->PKwKs, M, i, j)) * fg1[t][i] + AT(s->Ga_G, M, i, j) * fg2[t][i];
            }
            AT(s->Lgd_G, 3, j, t) = h;
        }
    }
}

/* load_rows (Eq. 30 and the hinge moment): Ly = U Ga_y^T FG1 + Gd_y^T FG2, Lyd likewise,
 * Lg = U Ga_g FG1, and gust_load_rows Lg_G = U Ga_G^T FG1, with FG1 = [F1, G1, H1],
 * FG2 = [F2, G2, H2]. */
static void load_rows(nat_system *s, nat_coupling_ *w)
{
    const double *fg1[3] = {w->F1, w->G1, w->H1}, *fg2[3] = {w->F2, w->G2, w->H2};
    int i, k, t, ns = w->ns, M = w->M;
    double U = w->U;
    for (k = 0; k < ns; k++) {
        for (t = 0; t < 3; t++) {
            double a1 = 0.0, a2 = 0.0, b1 = 0.0, b2 = 0.0;
            for (i = 0; i < M; i++) {
                a1 += U * AT(w->Ga_y, ns, i, k) * fg1[t][i];
                a2 += AT(w->Gd_y, ns, i, k) * fg2[t][i];
                b1 += U * AT(w->Ga_yd, ns, i, k) * fg1[t][i];
                b2 += AT(w->Gd_yd, ns, i, k) * fg2[t][i];
            }
            AT(s->Ly, 3, k, t) = a1 + a2;
            AT(s->Lyd, 3, k, t) = b1 + b2;
        }
    }
    for (t = 0; t < 3; t++) {
        double g = 0.0;
        for (i = 0; i < M; i++) {
            g += U * s->Ga_g[i] * fg1[t][i];
        }
        s->Lg[t] = g;
        for (k = 0; s->gust_convected && k < M; k++) {
            double h = 0.0;
            for (i = 0; i < M; i++) {
                h += U * AT(s->Ga_G, M, i, k) * fg1[t][i];
            }
            AT(s->Lg_G, 3, k, t) = h;
        }
    }
    rate_rows(s, w);
}

void nat_gust_and_loads_(nat_system *s, nat_coupling_ *w)
{
    uniform_gust(s, w);
    if (s->gust_convected) {
        convected_gust(s, w);
    }
    circulation_rows(w);
    load_rows(s, w);
}

void nat_slope_load_rows(const nat_system *s, int n_inputs, double *Ls)
{
    /* held_rate_load_rows: r_g = Lyd^T T_g + Lgd, r_G[i] = T_G[:, i]^T Lyd + Lgd_G[i] */
    int n = s->n, M = s->n_chord;
    memset(Ls, 0, sizeof(double) * 3 * (size_t)n_inputs);
    for (int t = 0; t < 3; t++) {
        double r = s->Lgd[t];
        for (int k = 0; k < n; k++) {
            r += AT(s->Lyd, 3, k, t) * s->T_g[k];
        }
        AT(Ls, 3, 2, t) = r;
        for (int i = 0; s->gust_convected && i < M && 4 + i < n_inputs; i++) {
            double q = AT(s->Lgd_G, 3, i, t);
            for (int k = 0; k < n; k++) {
                q += AT(s->T_G, M, k, i) * AT(s->Lyd, 3, k, t);
            }
            AT(Ls, 3, 4 + i, t) = q;
        }
    }
}
