/* Internal interface of the eigensolver, in layers: balance.c (balancing) and eigvec.c (the Schur
 * form's eigenvectors) under eigen.c (reduction and QR iteration) under eigdecomp.c (the numpy
 * form and the region decomposition). */
#ifndef NATIVE_EIGEN_INTERNAL_H
#define NATIVE_EIGEN_INTERNAL_H

#include <stddef.h>

/* The real eigenproblem of a (n x n): eigenvalues wr + i wi and, if v != NULL, eigenvectors in
 * LAPACK dgeev's real layout (linalg.h, nat_eig). */
int nat_eigen_real_(int n, const double *a, double *wr, double *wi, double *v, char *msg, size_t msg_len);

/* hqr2's back-substitution and back-transformation: h is the real Schur form (destroyed), v the
 * Schur vectors on entry and the eigenvectors on exit; norm the 1-norm of the Hessenberg matrix. */
void nat_schur_to_eigenvectors_(int n, double *h, double *v, const double *wr, const double *wi, double norm);

/* balanc (balance.c): permute and scale a in place; low..high is the block left to reduce, scale
 * the permutation indices (outside low..high) and the scaling factors (inside). */
void nat_balance_(int n, double *a, double *scale, int *low, int *high);

/* balbak: v <- the eigenvectors of the matrix before nat_balance_ (rows scaled, then unpermuted). */
void nat_balance_back_(int n, double *v, const double *scale, int low, int high);

#endif
