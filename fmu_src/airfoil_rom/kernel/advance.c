/* Advancing the kernel: h_max splitting, the ETDRK4 step in the current region, and the
 * crossings of alpha = +-alpha_s located on the step's cubic Hermite interpolant of
 * (alpha, alpha') and refined on the integrator itself to rounding (exit, graze, switch back,
 * resting on a boundary; at most AK_MAX_EVENTS a step). The divergence bounds are checked on
 * every committed sub-step; on failure the state stays at the last good one. ak_simulate runs
 * many output rows of advances (the library's simulate with held inputs in one call).
 *
 * Henon, M., 1982. On the numerical computation of Poincare maps. Physica D 5, 412-414.
 */
#include <math.h>
#include <string.h>

#include "kernel_internal.h"

enum { EXIT, GRAZE, SWITCH_BACK };

typedef struct {
    double theta, lo, hi, b, sigma;
    int kind;
} crossing;

typedef struct {
    int events, zero_switches, events_at_start, resting, just_switched;
    double switched_at; /* the boundary of the last crossing (valid once just_switched is set) */
} counters;

/* what one pass of a step (the remaining part of it, in one region) works with */
typedef struct {
    int r;
    double remaining, t;
    const cplx *c0, *c1;
    double proj0[2], proj1[2];
} pass;

/* -- the cubic Hermite of one interval (as airfoil_rom.hermite) --------------------------- */
static double h_value(const double *p, double th)
{
    double t2 = th * th, t3 = t2 * th;
    return (2 * t3 - 3 * t2 + 1) * p[0] + (t3 - 2 * t2 + th) * p[2] + (-2 * t3 + 3 * t2) * p[1] + (t3 - t2) * p[3];
}

static int h_extremum(const double *p, int want_max, double *out)
{
    double A = 2 * p[0] + p[2] - 2 * p[1] + p[3], B = -3 * p[0] - 2 * p[2] + 3 * p[1] - p[3], C = p[2];
    double roots[2];
    int nr = 0;
    if (fabs(A) > 1e-300) {
        double disc = B * B - 3 * A * C;
        if (disc >= 0) {
            double sq = sqrt(disc);
            roots[0] = (-B - sq) / (3 * A);
            roots[1] = (-B + sq) / (3 * A);
            nr = 2;
        }
    } else if (fabs(B) > 1e-300) {
        roots[0] = -C / (2 * B);
        nr = 1;
    }
    for (int i = 0; i < nr; ++i) {
        double t = roots[i];
        if (0.0 < t && t < 1.0) {
            double curv = 6 * A * t + 2 * B;
            if ((want_max && curv < 0) || (!want_max && curv > 0)) {
                *out = t;
                return 1;
            }
        }
    }
    return 0;
}

static double h_root(const double *p, double lo, double hi, int max_iter)
{
    double flo = h_value(p, lo), fhi = h_value(p, hi);
    if (flo == fhi)
        return 0.5 * (lo + hi);
    for (int i = 0; i < max_iter; ++i) {
        double mid = fhi != flo ? lo - flo * (hi - lo) / (fhi - flo) : 0.5 * (lo + hi);
        if (!(lo < mid && mid < hi))
            mid = 0.5 * (lo + hi);
        double fm = h_value(p, mid);
        if ((fm > 0) == (flo > 0)) {
            lo = mid;
            flo = fm;
        } else {
            hi = mid;
            fhi = fm;
        }
        if (hi - lo < 1e-12)
            break;
    }
    return 0.5 * (lo + hi);
}

/* -- sub-steps and crossings ------------------------------------------------------------ */
static void substep(ak_kernel *k, const pass *P, double hs, double *a, double *ad)
{
    /* an ETDRK4 step of hs from the pass's start (into k->zsub) */
    ak_rdata *R = ak_reg(k, P->r);
    const ak_step *S = ak_coefficients(k, R, hs, 2);
    double p[2];
    ak_etdrk4(k, R, S, P->r, k->z0, P->c0, P->c1, NULL, k->zsub, p, NULL, NULL, NULL);
    *a = p[0];
    *ad = p[1];
}

static int exit_crossing(ak_kernel *k, const pass *P, double b, double sigma, const double *ends,
                         const counters *cn, crossing *out)
{
    /* the step ends outside b; starting on or outside it (or on it, having just crossed it),
     * the motion must first come inside (the interpolant's interior maximum), else it never
     * entered: a switch back. Having just crossed the band's OTHER boundary the state is well
     * inside b (2 alpha_s away): a normal exit, the band crossed within one step */
    double lo = 0.0;
    if ((cn->just_switched && b == cn->switched_at) || ends[0] <= 0) {
        double t_max, a, ad;
        int inside = 0;
        if (h_extremum(ends, 1, &t_max)) {
            substep(k, P, t_max * P->remaining, &a, &ad);
            inside = sigma * (a - b) > 0;
        }
        if (!inside) {
            if (cn->zero_switches >= 2)
                return 0;
            *out = (crossing){0.0, 0.0, 0.0, b, sigma, SWITCH_BACK};
            return 1;
        }
        lo = t_max;
    }
    *out = (crossing){h_root(ends, lo, 1.0, 40), lo, 1.0, b, sigma, EXIT};
    return 1;
}

static int graze_crossing(ak_kernel *k, const pass *P, double b, double sigma, const double *ends,
                          crossing *out)
{
    /* the step ends inside b: out and back in within it, from the interpolant's minimum */
    double t_min, a, ad;
    if (!h_extremum(ends, 0, &t_min) || h_value(ends, t_min) >= 0)
        return 0;
    substep(k, P, t_min * P->remaining, &a, &ad);
    if (sigma * (a - b) >= 0)
        return 0;
    *out = (crossing){h_root(ends, 0.0, t_min, 40), 0.0, t_min, b, sigma, GRAZE};
    return 1;
}

static int first_crossing(ak_kernel *k, const pass *P, const counters *cn, crossing *first)
{
    /* the earliest crossing of region r's boundaries on the Hermite of sigma (alpha - b) */
    if (k->single)
        return 0;
    double s = k->cfg.alpha_s, bs[2], sg[2];
    int nb = 1, found = 0;
    if (P->r == 0) {
        bs[0] = s, sg[0] = -1.0, bs[1] = -s, sg[1] = 1.0, nb = 2;
    } else {
        bs[0] = P->r * s, sg[0] = P->r;
    }
    for (int i = 0; i < nb; ++i) {
        double b = bs[i], sigma = sg[i];
        double ends[4] = {sigma * (P->proj0[0] - b), sigma * (P->proj1[0] - b), sigma * P->proj0[1] * P->remaining,
                          sigma * P->proj1[1] * P->remaining};
        crossing c = {0.0, 0.0, 0.0, 0.0, 0.0, EXIT};
        int has;
        if (ends[1] < 0) {
            has = exit_crossing(k, P, b, sigma, ends, cn, &c);
            if (has && c.kind == SWITCH_BACK) {
                *first = c;
                return 1;
            }
        } else {
            has = graze_crossing(k, P, b, sigma, ends, &c);
        }
        if (has && (!found || c.theta < first->theta)) {
            *first = c;
            found = 1;
        }
    }
    return found;
}

static double locate(ak_kernel *k, const pass *P, const crossing *c, double *theta_sub, double *dt_corr)
{
    /* root of sigma (alpha(theta h) - b) in [lo, hi]: from a Hermite guess within ~1e-9, one
     * sub-step and a first-order correction along the state's own derivative (error
     * |y''| dt^2/2 < 1e-14 |y''|); otherwise safeguarded Newton on sub-steps to 1e-15. The
     * state at the root is left in k->zsub. */
    double h = P->remaining, b = c->b, sigma = c->sigma, lo = c->lo, hi = c->hi;
    double theta = fmin(fmax(c->theta, lo), hi), a, ad, S = 0.0;
    substep(k, P, theta * h, &a, &ad);
    *dt_corr = 0.0;
    *theta_sub = theta;
    if (ad != 0.0) {
        double dt = -(a - b) / ad;
        if (fabs(dt) < 1e-7 && lo <= theta + dt / h && theta + dt / h <= hi) {
            const ak_rdata *R = ak_creg(k, P->r);
            double g = ak_cubic(k, a, P->r), s = theta * h;
            for (int j = 0; j < R->m; ++j) {
                cplx cj = P->c0[j] + (P->c1 ? P->c1[j] * s : 0.0);
                k->zsub[j] += dt * (R->D[j] * k->zsub[j] + R->e_t[j] * g + cj);
            }
            *dt_corr = dt;
            return theta + dt / h;
        }
    }
    double tol = 1e-15 * fmax(1.0, fabs(b));
    for (int it = 0; it < 60; ++it) {
        if (it) {
            substep(k, P, theta * h, &a, &ad);
            *theta_sub = theta;
        }
        S = sigma * (a - b);
        if (fabs(S) <= tol)
            return theta;
        if (S > 0)
            lo = theta;
        else
            hi = theta;
        if ((hi - lo) * h < 1e-15)
            break;
        double dS = sigma * ad * h;
        double nw = dS != 0 ? theta - S / dS : 0.5 * (lo + hi);
        if (!(lo < nw && nw < hi))
            nw = 0.5 * (lo + hi);
        theta = nw;
    }
    if (S > 0) { /* not converged from inside: the bracket's outside end */
        theta = hi;
        substep(k, P, theta * h, &a, &ad);
        *theta_sub = theta;
    }
    return theta;
}

static void variation_at_crossing(ak_kernel *k, const pass *P, double theta_sub, double dt_corr)
{
    /* Z at the crossing (k->Y = Re(V Z), real): the saltation matrix is I since f is continuous */
    int n = k->n;
    ak_rdata *R = ak_reg(k, P->r);
    int m = R->m;
    const cplx *Zc = k->Z;
    if (theta_sub > 0.0) {
        const ak_step *S = ak_coefficients(k, R, theta_sub * P->remaining, 2);
        double p[2];
        ak_etdrk4(k, R, S, P->r, k->z0, P->c0, P->c1, NULL, k->z1, p, k->Z, k->Z1, k->dg);
        if (dt_corr != 0.0) {
            double gs = ak_cubic_slope(k, ak_re_dot(R->ca, k->zsub, m), P->r);
            for (int c = 0; c < n; ++c) {
                double da = 0.0;
                for (int j = 0; j < m; ++j)
                    da += creal(R->ca[j] * k->Z1[j * n + c]);
                for (int j = 0; j < m; ++j)
                    k->Z1[j * n + c] += dt_corr * (R->D[j] * k->Z1[j * n + c] + R->e_t[j] * gs * da);
            }
        }
        Zc = k->Z1;
    }
    for (int i = 0; i < n; ++i)
        for (int c = 0; c < n; ++c) {
            double s = 0.0;
            for (int j = 0; j < m; ++j)
                s += creal(R->V[i * m + j] * Zc[j * n + c]);
            k->Y[i * n + c] = s;
        }
}

static int out_of_bounds(const ak_kernel *k, double alpha, double h, ak_info *info)
{
    if (fabs(alpha) <= k->cfg.alpha_limit && fabs(h) <= k->cfg.h_limit)
        return 0;
    if (info) {
        info->alpha = alpha;
        info->h = h;
        info->t = k->t;
    }
    return 1;
}

static int switch_region(ak_kernel *k, const pass *P, const crossing *c, counters *cn, double *theta_out,
                         ak_info *info)
{
    /* move the state to the crossing and into the next region */
    int r = P->r, n = k->n;
    double theta, theta_sub = 0.0, dt_corr = 0.0;
    cn->events++;
    k->n_events++;
    if (cn->events > AK_MAX_EVENTS) {
        if (info)
            info->t = k->t;
        return AK_TOO_MANY_EVENTS;
    }
    if (c->kind == SWITCH_BACK) { /* immediate switch back (tangential graze) */
        theta = 0.0;
        memcpy(k->zsub, k->z0, sizeof(cplx) * (size_t)ak_creg(k, r)->m);
        cn->zero_switches++;
    } else {
        cn->zero_switches = 0;
        theta = locate(k, P, c, &theta_sub, &dt_corr);
    }
    ak_y_hat_of(k, r, k->zsub, k->y);
    if (out_of_bounds(k, k->y[k->cfg.i_alpha], k->y[k->cfg.i_h], info))
        return AK_DIVERGED;
    if (k->var_on)
        variation_at_crossing(k, P, theta_sub, dt_corr);
    int new_r = r == 0 ? (c->b > 0 ? 1 : -1) : 0;
    double t_cross = P->t + theta * P->remaining;
    cn->events_at_start = theta * P->remaining < 1e-9 ? cn->events_at_start + 1 : 0;
    if (cn->events_at_start >= 3) {
        /* alpha sits on the boundary and rounding puts it on alternate sides: the pitch
         * acceleration (the same on both sides) chooses the region for the rest of the step */
        double add = ak_alpha_ddot(k, r, k->zsub, t_cross);
        new_r = add != 0.0 ? ak_region_of(k, k->y[k->cfg.i_alpha], 0.0, add) : r;
        cn->resting = 1;
    }
    k->region = new_r;
    const ak_rdata *N = ak_creg(k, new_r);
    for (int j = 0; j < N->m; ++j) {
        cplx s = 0.0;
        for (int i = 0; i < n; ++i)
            s += N->Vinv[j * n + i] * k->y[i];
        k->z[j] = s;
        if (k->var_on)
            for (int col = 0; col < n; ++col) {
                cplx w = 0.0;
                for (int i = 0; i < n; ++i)
                    w += N->Vinv[j * n + i] * k->Y[i * n + col];
                k->Z[j * n + col] = w;
            }
    }
    k->proj_valid = 0;
    cn->just_switched = 1;
    cn->switched_at = c->b;
    if (k->log_buf && k->log_n < k->log_cap)
        k->log_buf[k->log_n++] = t_cross;
    *theta_out = theta;
    return AK_OK;
}

static int advance_step(ak_kernel *k, double h, ak_info *info)
{
    /* advance by h, splitting the step at every crossing of +-alpha_s */
    double remaining = h;
    counters cn = {0, 0, 0, 0, 0, 0.0};
    for (;;) {
        pass P;
        P.r = k->region;
        P.remaining = remaining;
        P.t = k->t + (h - remaining);
        ak_rdata *R = ak_reg(k, P.r);
        int m = R->m;
        const ak_step *S = ak_coefficients(k, R, remaining, remaining == h ? 1 : 0);
        P.c0 = ak_forcing_at(k, P.r, P.t, k->zs);
        P.c1 = ak_forcing_slope(k, P.r);
        memcpy(k->z0, k->z, sizeof(cplx) * (size_t)m);
        if (k->proj_valid) {
            P.proj0[0] = k->proj[0];
            P.proj0[1] = k->proj[1];
        } else {
            P.proj0[0] = ak_re_dot(R->ca, k->z0, m);
            P.proj0[1] = ak_re_dot(R->cad, k->z0, m);
        }
        ak_etdrk4(k, R, S, P.r, k->z0, P.c0, P.c1, P.proj0, k->z1, P.proj1, k->var_on ? k->Z : NULL,
                  k->var_on ? k->Z1 : NULL, k->dg);
        crossing c = {0.0, 0.0, 0.0, 0.0, 0.0, EXIT};
        if (cn.resting || !first_crossing(k, &P, &cn, &c)) {
            if (out_of_bounds(k, P.proj1[0], ak_re_dot(R->ch, k->z1, m), info))
                return AK_DIVERGED;
            memcpy(k->z, k->z1, sizeof(cplx) * (size_t)m);
            if (k->var_on)
                memcpy(k->Z, k->Z1, sizeof(cplx) * (size_t)m * (size_t)k->n);
            k->proj[0] = P.proj1[0];
            k->proj[1] = P.proj1[1];
            k->proj_valid = 1;
            return AK_OK;
        }
        double theta;
        int st = switch_region(k, &P, &c, &cn, &theta, info);
        if (st != AK_OK)
            return st;
        remaining = remaining * (1.0 - theta);
        if (remaining <= 1e-14 * h)
            return AK_OK;
    }
}

int ak_advance_plain(ak_kernel *k, double dt, ak_info *info)
{
    /* exactly dt in equal steps no longer than h_max */
    double nd = fmax(1.0, ceil(dt / k->cfg.h_max - 1e-9)), h = dt / nd, t0 = k->t;
    for (double i = 0; i < nd; ++i) {
        int st = advance_step(k, h, info);
        if (st != AK_OK)
            return st;
        k->t = t0 + (i + 1) * h;
    }
    return AK_OK;
}

int ak_advance(ak_kernel *k, double dt, ak_info *info)
{
    /* with the delay line, stop at each of its events on the way (events within 1e-12
     * max(1, |t|) of each other or of the end are one) and end at exactly t + dt */
    if (!k || !(dt > 0.0) || !isfinite(dt))
        return AK_BAD_ARGUMENT;
    if (!k->reg[1].ready || (!k->single && !k->reg[0].ready))
        return AK_NOT_READY;
    int st = AK_OK, mid_done = 0;
    double t_end = k->t + dt, eps = 1e-12 * fmax(1.0, fabs(t_end)), t_mid = k->t + 0.5 * dt;
    double a = k->line.on ? ak_line_next_event(k) : INFINITY;
    if (!(a <= t_end + eps)) {
        if (k->line.on)
            ak_window_mid(k, t_mid);
        st = ak_advance_plain(k, dt, info);
    } else {
        while (a <= t_end + eps) {
            if (a - k->t > eps && (st = ak_advance_plain(k, a - k->t, info)) != AK_OK)
                break;
            if (!mid_done && a >= t_mid) { /* the point values at the midpoint: the segment's */
                ak_window_mid(k, t_mid);
                mid_done = 1;
            }
            ak_rereference(k);
            ak_line_apply(k, fmax(a, k->t) + eps);
            a = ak_line_next_event(k);
        }
        if (!mid_done)
            ak_window_mid(k, t_mid);
        if (st == AK_OK && t_end - k->t > eps)
            st = ak_advance_plain(k, t_end - k->t, info);
        if (st == AK_OK)
            k->t = t_end;
    }
    ak_rereference(k);
    if (k->line.on) {
        if (st == AK_OK)
            ak_window_close(k, dt);
        else
            ak_window_off(k);
    }
    return st;
}

int ak_simulate(ak_kernel *k, int n_rows, double dt, const double *U, double *Y, double *Ydot, double *L,
                int *rows_done, ak_info *info)
{
    /* n_rows outputs every dt: before row i the channels 0..3 take U[i] (if given, held), then
     * the state, its derivative and the loads after the advance go to row i (each may be NULL) */
    if (!k || n_rows < 0 || !rows_done)
        return AK_BAD_ARGUMENT;
    int n = k->n;
    *rows_done = 0;
    for (int i = 0; i < n_rows; ++i) {
        if (U) {
            int changed = 0;
            for (int c = 0; c < AK_CHANNELS; ++c)
                changed |= U[i * AK_CHANNELS + c] != k->u0[c] || k->u1[c] != 0.0;
            if (changed) {
                ak_rereference(k);
                for (int c = 0; c < AK_CHANNELS; ++c) {
                    k->u0[c] = U[i * AK_CHANNELS + c];
                    k->u1[c] = 0.0;
                }
                k->has_slopes = 0;
                for (int c = 0; c < k->n_in; ++c)
                    k->has_slopes |= k->u1[c] != 0.0;
                ak_invalidate_forcing(k);
            }
        }
        int st = ak_advance(k, dt, info);
        if (st != AK_OK)
            return st;
        if (Y)
            ak_get_state(k, Y + (size_t)i * (size_t)n, NULL);
        if (Ydot)
            ak_derivative(k, Ydot + (size_t)i * (size_t)n);
        if (L)
            ak_loads(k, L + (size_t)i * 3);
        *rows_done = i + 1;
    }
    return AK_OK;
}
