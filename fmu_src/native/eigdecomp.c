/* The eigenproblem in the forms the model uses, on eigen.c's real eigenproblem: the complex,
 * unit-norm form numpy.linalg.eig returns; and the decomposition a kernel region needs
 * (eigenvalues, eigenvectors, inverse, condition number). */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "eigen_internal.h"
#include "linalg.h"
#include "status.h"

#define V(i, j) v[(i) * n + (j)]

/* Scale the complex column (re[k*stride], im[k*stride]) to unit 2-norm with its largest
 * component (the first of the largest moduli) real and positive: numpy.linalg.eig's form. */
static void normalise_column(int n, double *vc, int j)
{
    int k, kmax = 0;
    double big = 0.0, ss = 0.0, norm, cr, ci, mod;
    for (k = 0; k < n; k++) {
        double m = hypot(vc[2 * ((size_t)k * n + j)], vc[2 * ((size_t)k * n + j) + 1]);
        if (m > big) {
            big = m;
            kmax = k;
        }
    }
    if (big == 0.0) {
        return;
    }
    for (k = 0; k < n; k++) {
        double xr = vc[2 * ((size_t)k * n + j)] / big, xi = vc[2 * ((size_t)k * n + j) + 1] / big;
        ss += xr * xr + xi * xi;
    }
    norm = big * sqrt(ss);
    mod = hypot(vc[2 * ((size_t)kmax * n + j)], vc[2 * ((size_t)kmax * n + j) + 1]);
    cr = vc[2 * ((size_t)kmax * n + j)] / mod; /* multiply by conj(c) / norm */
    ci = vc[2 * ((size_t)kmax * n + j) + 1] / mod;
    for (k = 0; k < n; k++) {
        double *x = vc + 2 * ((size_t)k * n + j);
        double xr = x[0], xi = x[1];
        x[0] = (xr * cr + xi * ci) / norm;
        x[1] = (xi * cr - xr * ci) / norm;
    }
    vc[2 * ((size_t)kmax * n + j) + 1] = 0.0; /* exactly real (it is, to rounding) */
}

int nat_eig_complex(int n, const double *a, double *d, double *vc, char *msg, size_t msg_len)
{
    int i, j, rc;
    double *wr, *wi, *v;
    if (n < 1) {
        return nat_fail(msg, msg_len, NAT_EINVAL, "eigenproblem of order n = %d (need n >= 1)", n);
    }
    wr = malloc(sizeof(double) * ((size_t)n * n + 2 * (size_t)n));
    if (wr == NULL) {
        return nat_fail(msg, msg_len, NAT_ENOMEM, "out of memory for an eigenproblem of order %d", n);
    }
    wi = wr + n;
    v = wi + n;
    rc = nat_eigen_real_(n, a, wr, wi, v, msg, msg_len);
    if (rc == NAT_OK) {
        for (j = 0; j < n; j++) {
            d[2 * j] = wr[j];
            d[2 * j + 1] = wi[j];
            if (wi[j] == 0.0) {
                for (i = 0; i < n; i++) {
                    vc[2 * ((size_t)i * n + j)] = V(i, j);
                    vc[2 * ((size_t)i * n + j) + 1] = 0.0;
                }
                normalise_column(n, vc, j);
            } else if (wi[j] > 0.0 && j + 1 < n) { /* the pair j (+Im), j + 1 (its conjugate) */
                for (i = 0; i < n; i++) {
                    vc[2 * ((size_t)i * n + j)] = V(i, j);
                    vc[2 * ((size_t)i * n + j) + 1] = V(i, j + 1);
                }
                normalise_column(n, vc, j);
                for (i = 0; i < n; i++) {
                    vc[2 * ((size_t)i * n + j + 1)] = vc[2 * ((size_t)i * n + j)];
                    vc[2 * ((size_t)i * n + j + 1) + 1] = -vc[2 * ((size_t)i * n + j) + 1];
                }
            }
        }
    }
    free(wr);
    return rc;
}

int nat_eig_decompose(int n, const double *a, double max_cond, double *d, double *v, double *vinv,
                      double *cond, char *msg, size_t msg_len)
{
    int rc = nat_eig_complex(n, a, d, v, msg, msg_len);
    if (rc != NAT_OK) {
        return rc;
    }
    rc = nat_cinverse(n, v, vinv, msg, msg_len);
    if (rc == NAT_ESINGULAR) {
        *cond = HUGE_VAL; /* exactly singular eigenvector matrix: a defective matrix */
    } else if (rc != NAT_OK) {
        return rc;
    } else {
        rc = nat_cond2(n, v, vinv, cond, msg, msg_len);
        if (rc != NAT_OK) {
            return rc;
        }
    }
    if (!(*cond <= max_cond)) {
        return nat_fail(msg, msg_len, NAT_EDEFECTIVE,
                        "the state matrix is too close to defective for the exponential integrator "
                        "(cond(V) = %.2e)", *cond);
    }
    return NAT_OK;
}
