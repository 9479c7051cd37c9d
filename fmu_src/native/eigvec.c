/* Eigenvectors of the real non-symmetric eigenproblem (see linalg.h and eigen.c): hqr2's
 * back-substitution of the quasi-triangular Schur form and back-transformation (EISPACK, Smith
 * et al. 1976; Wilkinson & Reinsch 1971, II/15), written for this project from the algorithm.
 * eigen.c calls it; eigdecomp.c builds the complex form and the decomposition on eigen.c. */
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "eigen_internal.h"
#include "linalg.h"
#include "status.h"

#define H(i, j) h[(i) * n + (j)]
#define V(i, j) v[(i) * n + (j)]

/* (xr + i xi) / (yr + i yi), Smith's algorithm (hqr2's cdiv). */
static void cdiv(double xr, double xi, double yr, double yi, double *zr, double *zi)
{
    double r, d;
    if (fabs(yr) > fabs(yi)) {
        r = yi / yr;
        d = yr + r * yi;
        *zr = (xr + r * xi) / d;
        *zi = (xi - r * xr) / d;
    } else {
        r = yr / yi;
        d = yi + r * yr;
        *zr = (r * xr + xi) / d;
        *zi = (r * xi - xr) / d;
    }
}

/* Rescale column(s) en (and en-1 if two) from row i down if (eps t) t > 1 (overflow control). */
static void overflow_control(int n, double *h, int i, int en, int two)
{
    int j;
    double t = fabs(H(i, en));
    if (two && fabs(H(i, en - 1)) > t) {
        t = fabs(H(i, en - 1));
    }
    if ((DBL_EPSILON * t) * t > 1) {
        for (j = i; j <= en; j++) {
            H(j, en) /= t;
            if (two) {
                H(j, en - 1) /= t;
            }
        }
    }
}

/* Eigenvector of the real eigenvalue p = wr[en] of the quasi-triangular h, into column en. */
static void backsub_real(int n, double *h, const double *wr, const double *wi, int en, double norm)
{
    int i, j, l = en;
    double p = wr[en], z = 0.0, s = 0.0;
    H(en, en) = 1.0;
    for (i = en - 1; i >= 0; i--) {
        double w = H(i, i) - p, r = 0.0;
        for (j = l; j <= en; j++) {
            r += H(i, j) * H(j, en);
        }
        if (wi[i] < 0.0) { /* second row of a 2x2 block: solved with the first */
            z = w;
            s = r;
            continue;
        }
        l = i;
        if (wi[i] == 0.0) {
            H(i, en) = w != 0.0 ? -r / w : -r / (DBL_EPSILON * norm);
        } else {
            double x = H(i, i + 1), y = H(i + 1, i);
            double q = (wr[i] - p) * (wr[i] - p) + wi[i] * wi[i];
            double t = (x * s - z * r) / q;
            H(i, en) = t;
            H(i + 1, en) = fabs(x) > fabs(z) ? (-r - w * t) / x : (-s - y * t) / z;
        }
        overflow_control(n, h, i, en, 0);
    }
}

/* Eigenvector of the pair wr[en] + i wi[en] (wi[en] < 0; the +Im member is at en - 1): real and
 * imaginary parts into columns en - 1 and en (of the +Im member's vector, after hqr2). */
static void backsub_complex(int n, double *h, const double *wr, const double *wi, int en, double norm)
{
    int i, j, l = en - 1;
    double p = wr[en], q = wi[en], z = 0.0, r = 0.0, s = 0.0;
    if (fabs(H(en, en - 1)) > fabs(H(en - 1, en))) {
        H(en - 1, en - 1) = q / H(en, en - 1);
        H(en - 1, en) = -(H(en, en) - p) / H(en, en - 1);
    } else {
        cdiv(0.0, -H(en - 1, en), H(en - 1, en - 1) - p, q, &H(en - 1, en - 1), &H(en - 1, en));
    }
    H(en, en - 1) = 0.0;
    H(en, en) = 1.0;
    for (i = en - 2; i >= 0; i--) {
        double ra = 0.0, sa = 0.0, w = H(i, i) - p;
        for (j = l; j <= en; j++) {
            ra += H(i, j) * H(j, en - 1);
            sa += H(i, j) * H(j, en);
        }
        if (wi[i] < 0.0) {
            z = w;
            r = ra;
            s = sa;
            continue;
        }
        l = i;
        if (wi[i] == 0.0) {
            cdiv(-ra, -sa, w, q, &H(i, en - 1), &H(i, en));
        } else {
            double x = H(i, i + 1), y = H(i + 1, i);
            double vr = (wr[i] - p) * (wr[i] - p) + wi[i] * wi[i] - q * q;
            double vi = (wr[i] - p) * 2.0 * q;
            if (vr == 0.0 && vi == 0.0) {
                vr = DBL_EPSILON * norm * (fabs(w) + fabs(q) + fabs(x) + fabs(y) + fabs(z));
            }
            cdiv(x * r - z * ra + q * sa, x * s - z * sa - q * ra, vr, vi, &H(i, en - 1), &H(i, en));
            if (fabs(x) > fabs(z) + fabs(q)) {
                H(i + 1, en - 1) = (-ra - w * H(i, en - 1) + q * H(i, en)) / x;
                H(i + 1, en) = (-sa - w * H(i, en) - q * H(i, en - 1)) / x;
            } else {
                cdiv(-r - y * H(i, en - 1), -s - y * H(i, en), z, q, &H(i + 1, en - 1), &H(i + 1, en));
            }
        }
        overflow_control(n, h, i, en, 1);
    }
}

/* hqr2's back-substitution and back-transformation: v <- v X, X the eigenvectors of the
 * quasi-triangular h (overwritten by X in its upper triangle). */
void nat_schur_to_eigenvectors_(int n, double *h, double *v, const double *wr, const double *wi,
                                          double norm)
{
    int i, j, k, en;
    if (norm == 0.0) {
        return;
    }
    for (en = n - 1; en >= 0; en--) {
        if (wi[en] == 0.0) {
            backsub_real(n, h, wr, wi, en, norm);
        } else if (wi[en] < 0.0) {
            backsub_complex(n, h, wr, wi, en, norm);
        }
    }
    for (j = n - 1; j >= 0; j--) {
        for (i = 0; i < n; i++) {
            double z = 0.0;
            for (k = 0; k <= j; k++) {
                z += V(i, k) * H(k, j);
            }
            V(i, j) = z;
        }
    }
}
