/* The matrices of the derivation at one U (airfoil_rom.coupling.Coupling) that the assembly
 * files (assembly.c, assembly_loads.c) and flutter.c share, and the row-major element macro. */
#ifndef NATIVE_COUPLING_H
#define NATIVE_COUPLING_H

#include <stddef.h>

#define AT(a, ld, i, j) (a)[(size_t)(i) * (size_t)(ld) + (size_t)(j)]

/* The matrices of the derivation at one U (airfoil_rom.coupling.Coupling), views into the
 * basis and scratch arrays in the system's block. u = [h, alpha(, beta)] has nd coordinates; the
 * state blocks are q = [0, R), u = [R, R + nd), v = u' = [R + nd, ns). */
typedef struct {
    int R, nd, ns, M, nw;
    double U, dx;
    const double *P;      /* M x M, K_a^-1 */
    const double *PKwPsi; /* M x R view (leading dimension nw) of P K_w Psi */
    const double *Bq;     /* R x M: the first R rows of Phi^T A_c^-1 C_c */
    double *E1, *E2;      /* M x nd: W = E1 u' + U E2 u (Eq. 34 and the flap's columns) */
    double *Q1, *Q2;      /* nd x M: Eq. (31) with 1/(pi mu r_alpha^2); zero row for beta */
    double *Q1P, *Q2P, *Q1K, *Q2K; /* nd x M: Q1 P, Q2 P, Q1 PKwKs, Q2 PKwKs */
    double *PKwKs;        /* M x M: P K_w K_s C_c (zero without the static correction) */
    double *PE1, *PE2, *KE1, *KE2; /* M x nd: P E1, P E2, PKwKs E1, PKwKs E2 */
    double *Y;            /* R x M: Lam_R^-1 Bq_R */
    double *Mbar, *Klin, *Cbar; /* nd x nd */
    double *F1, *F2, *G1, *G2, *H1, *H2, *xi; /* M: load vectors (Eq. 32, flap.py), vortex points */
    double *A_inv, *lu;   /* ns x ns */
    int *piv;             /* ns */
    double *Ga_y, *Ga_yd, *Gd_y, *Gd_yd; /* M x ns: circulation rows */
    double *d_g, *b_g;    /* ns */
    double *d_G, *b_G;    /* ns x M (convected gust only) */
} nat_coupling_;

#endif
