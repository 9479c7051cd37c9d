/* The convected gust's delay line: the leading-edge gust, piecewise linear, frozen in the flow.
 *
 * The gust g = w_g/U_inf is given at the leading edge (x = -1) as knots: from time t_k on it is
 * value_k + slope_k (t - t_k). Frozen in the flow, the pattern behind knot k is value_k + q_k xi
 * (xi the distance upstream of the knot, q_k = slope_k/U), and knot k sits at x_k(t) = x_ref +
 * U (t - t_ref). Collocation point i (at x_i) follows the pattern of the last knot that passed it:
 *     g_i(t) = value_k + q_k (x_k(t) - x_i),   g_i'(t) = q_k U,
 * so with a constant U, g_i(t) = g_LE(t - (x_i + 1)/U). Each knot (a jump of the leading-edge
 * value or a change of its slope) may be spread over a front width w_i (a time, per point; 0 = a
 * step) as a linear ramp from the arrival - w_i/2 to the arrival + w_i/2, from the point's value at
 * the ramp's start to the knot's pattern at its end. A change of U moves the knots on from where
 * they are.
 * Each change of a point's value or slope is an event the integrator stops at.
 *
 * Knot layout (AK_KNOT_SIZE doubles): t_ref, x_ref, value, q, jump, next point, phase (0: the
 * ramp's start at the next point is due, 1: its end / the arrival), seq (emission number).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kernel_internal.h"

enum { K_T, K_X, K_VALUE, K_Q, K_JUMP, K_NEXT, K_PHASE, K_SEQ };

void ak_line_release(ak_line *L)
{
    free(L->x);
    free(L->width);
    free(L->q);
    free(L->latest);
    free(L->ramping);
    free(L->knots);
}

void ak_window_off(ak_kernel *k) { k->win.on = 0; }

static double knot_x(const ak_line *L, const double *kn, double t) { return kn[K_X] + L->U * (t - kn[K_T]); }

static double ramp_width(const ak_line *L, const double *kn, int i)
{
    /* every knot, a jump or a change of slope alone: the element's mean of a kinked pattern ramps
     * too, and a jump of rounding size (a host's secant) must not switch the treatment */
    (void)kn;
    return L->width[i];
}

static double arrival(const ak_line *L, const double *kn)
{
    return kn[K_T] + (L->x[(int)kn[K_NEXT]] - kn[K_X]) / L->U;
}

static double event_time(const ak_line *L, const double *kn)
{
    double w = ramp_width(L, kn, (int)kn[K_NEXT]);
    return arrival(L, kn) + (kn[K_PHASE] == 0.0 ? -0.5 * w : 0.5 * w);
}

static double first_phase(const ak_line *L, const double *kn, int i) { return ramp_width(L, kn, i) > 0.0 ? 0.0 : 1.0; }

static void update_slopes_flag(ak_kernel *k)
{
    k->has_slopes = 0;
    for (int c = 0; c < k->n_in; ++c)
        k->has_slopes |= k->u1[c] != 0.0;
    ak_invalidate_forcing(k);
}

int ak_line_setup(ak_kernel *k, const double *x, const double *width, double U)
{
    int M = k ? k->cfg.n_points : 0;
    if (!k || M <= 0 || !x || !(U > 0.0) || !isfinite(U) || !(x[0] > -1.0))
        return AK_BAD_ARGUMENT;
    for (int i = 0; i < M; ++i)
        if (!isfinite(x[i]) || (i && !(x[i] > x[i - 1])) || (width && !(width[i] >= 0.0 && isfinite(width[i]))))
            return AK_BAD_ARGUMENT;
    ak_line *L = &k->line;
    memcpy(L->x, x, sizeof(double) * (size_t)M);
    for (int i = 0; i < M; ++i) {
        L->width[i] = width ? width[i] : 0.0;
        L->q[i] = 0.0;
        L->latest[i] = -1.0;
        L->ramping[i] = 0.0;
    }
    L->U = U;
    L->le_t = k->t;
    L->le_value = L->le_slope = 0.0;
    L->seq = 0.0;
    L->n_knots = 0;
    L->on = 1;
    ak_window_off(k);
    return AK_OK;
}

static int grow(ak_line *L, int cap)
{
    double *p = realloc(L->knots, sizeof(double) * (size_t)cap * AK_KNOT_SIZE);
    if (!p)
        return AK_NO_MEMORY;
    L->knots = p;
    L->cap = cap;
    return AK_OK;
}

int ak_line_reserve(ak_kernel *k, int n)
{
    /* room for n knots in the line and in its scratch copy (the central rate's peek) */
    ak_line *L = &k->line;
    if (n <= L->cap)
        return AK_OK;
    int cap = L->cap;
    while (cap < n)
        cap *= 2;
    if (grow(&k->win.peek, cap) != AK_OK)
        return AK_NO_MEMORY;
    return grow(L, cap);
}

static int emit(ak_kernel *k, double value, double slope, double jump)
{
    ak_line *L = &k->line;
    if (ak_line_reserve(k, L->n_knots + 1) != AK_OK)
        return AK_NO_MEMORY;
    double *kn = L->knots + (size_t)L->n_knots * AK_KNOT_SIZE;
    kn[K_T] = k->t;
    kn[K_X] = -1.0;
    kn[K_VALUE] = value;
    kn[K_Q] = slope / L->U;
    kn[K_JUMP] = jump;
    kn[K_NEXT] = 0.0;
    kn[K_SEQ] = L->seq;
    kn[K_PHASE] = first_phase(L, kn, 0);
    L->seq += 1.0;
    L->n_knots++;
    L->le_t = k->t;
    L->le_value = value;
    L->le_slope = slope;
    return AK_OK;
}

int ak_line_leading_edge(ak_kernel *k, double value, double slope)
{
    /* from now on the leading-edge gust is value + slope (t - now) */
    if (!k || !k->line.on || !isfinite(value) || !isfinite(slope))
        return AK_BAD_ARGUMENT;
    ak_line *L = &k->line;
    double now = L->le_value + L->le_slope * (k->t - L->le_t);
    if (value == now && slope == L->le_slope)
        return AK_OK;
    double *last = L->n_knots ? L->knots + (size_t)(L->n_knots - 1) * AK_KNOT_SIZE : NULL;
    if (last && last[K_T] == k->t && last[K_SEQ] == L->seq - 1.0 && last[K_X] == -1.0) {
        /* a second change at the same time (a value, then its rate): one knot, its jump from the
         * segment before the first (no event of it has happened: its ramp starts later) */
        last[K_JUMP] = value - (last[K_VALUE] - last[K_JUMP]);
        last[K_VALUE] = value;
        last[K_Q] = slope / L->U;
        last[K_PHASE] = first_phase(L, last, 0);
        L->le_value = value;
        L->le_slope = slope;
        return AK_OK;
    }
    return emit(k, value, slope, value - now);
}

static const double *find_knot(const ak_line *L, double seq)
{
    for (int j = 0; j < L->n_knots; ++j)
        if (L->knots[(size_t)j * AK_KNOT_SIZE + K_SEQ] == seq)
            return L->knots + (size_t)j * AK_KNOT_SIZE;
    return NULL;
}

static double ramp_slope(const ak_line *L, const double *kn, int i, double t, const double *u0p)
{
    /* towards the pattern's value at the ramp's end, from the point's value now (time t) */
    double t_end = arrival(L, kn) + 0.5 * ramp_width(L, kn, i);
    double target = kn[K_VALUE] + kn[K_Q] * (knot_x(L, kn, t_end) - L->x[i]);
    return t_end > t ? (target - u0p[i]) / (t_end - t) : 0.0;
}

int ak_line_speed(ak_kernel *k, double U)
{
    /* continue at convection speed U: each knot keeps its position now */
    if (!k || !k->line.on || !(U > 0.0) || !isfinite(U))
        return AK_BAD_ARGUMENT;
    ak_line *L = &k->line;
    if (U == L->U)
        return AK_OK;
    ak_rereference(k);
    ak_window_off(k); /* the point signals' times change: the last window's rate no longer applies */
    for (int j = 0; j < L->n_knots; ++j) {
        double *kn = L->knots + (size_t)j * AK_KNOT_SIZE;
        kn[K_X] = knot_x(L, kn, k->t);
        kn[K_T] = k->t;
    }
    L->U = U;
    if (L->le_slope != 0.0) { /* the air now at the leading edge carries the slope at the new U */
        double now = L->le_value + L->le_slope * (k->t - L->le_t);
        if (emit(k, now, L->le_slope, 0.0) != AK_OK)
            return AK_NO_MEMORY;
    }
    for (int i = 0; i < k->cfg.n_points; ++i) {
        const double *kn = L->ramping[i] != 0.0 ? find_knot(L, L->latest[i]) : NULL;
        k->u1[AK_CHANNELS + i] = kn ? ramp_slope(L, kn, i, k->t, k->u0 + AK_CHANNELS) : L->q[i] * U;
    }
    update_slopes_flag(k);
    return AK_OK;
}

double ak_line_next_event(const ak_kernel *k) { return ak_line_next_event_of(&k->line); }

double ak_line_next_event_of(const ak_line *L)
{
    double best = INFINITY;
    for (int j = 0; j < L->n_knots; ++j) {
        double t = event_time(L, L->knots + (size_t)j * AK_KNOT_SIZE);
        if (t < best)
            best = t;
    }
    return best;
}

int ak_line_apply(ak_kernel *k, double t_lim)
{
    /* apply, in order of time (then emission), every event at or before t_lim; the inputs must
     * be referenced to the current time (ak_rereference) */
    int changed = ak_line_apply_to(&k->line, k->cfg.n_points, k->u0 + AK_CHANNELS, k->u1 + AK_CHANNELS, k->t, t_lim);
    if (changed)
        update_slopes_flag(k);
    return changed;
}

int ak_line_apply_to(ak_line *L, int M, double *u0p, double *u1p, double t, double t_lim)
{
    /* the events of line L at or before t_lim on the point values u0p (at time t) and slopes u1p */
    int changed = 0;
    for (;;) {
        int best = -1;
        double tb = INFINITY;
        for (int j = 0; j < L->n_knots; ++j) {
            double te = event_time(L, L->knots + (size_t)j * AK_KNOT_SIZE);
            if (te < tb) {
                tb = te;
                best = j;
            }
        }
        if (best < 0 || !(tb <= t_lim))
            break;
        double *kn = L->knots + (size_t)best * AK_KNOT_SIZE;
        int i = (int)kn[K_NEXT];
        changed = 1;
        if (kn[K_PHASE] == 0.0) { /* the ramp starts */
            if (kn[K_SEQ] > L->latest[i]) {
                L->latest[i] = kn[K_SEQ];
                L->ramping[i] = 1.0;
                u1p[i] = ramp_slope(L, kn, i, t, u0p);
            }
            kn[K_PHASE] = 1.0;
            continue;
        }
        if (kn[K_SEQ] >= L->latest[i]) { /* the knot's pattern reaches the point */
            L->latest[i] = kn[K_SEQ];
            L->ramping[i] = 0.0;
            L->q[i] = kn[K_Q];
            u0p[i] = kn[K_VALUE] + kn[K_Q] * (knot_x(L, kn, t) - L->x[i]);
            u1p[i] = kn[K_Q] * L->U;
        }
        if (i + 1 < M) {
            kn[K_NEXT] = i + 1;
            kn[K_PHASE] = first_phase(L, kn, i + 1);
        } else { /* past the trailing-edge point: dropped */
            memmove(kn, kn + AK_KNOT_SIZE, sizeof(double) * (size_t)(L->n_knots - best - 1) * AK_KNOT_SIZE);
            L->n_knots--;
        }
    }
    return changed;
}

int ak_line_knot_count(const ak_kernel *k) { return k->line.n_knots; }

void ak_line_get(const ak_kernel *k, double *scalars, double *points, double *knots)
{
    const ak_line *L = &k->line;
    int M = k->cfg.n_points;
    if (scalars) {
        scalars[0] = L->U;
        scalars[1] = L->le_t;
        scalars[2] = L->le_value;
        scalars[3] = L->le_slope;
        scalars[4] = L->seq;
    }
    if (points)
        for (int i = 0; i < M; ++i) {
            points[i] = L->q[i];
            points[M + i] = L->latest[i];
            points[2 * M + i] = L->ramping[i];
        }
    if (knots && L->n_knots)
        memcpy(knots, L->knots, sizeof(double) * (size_t)L->n_knots * AK_KNOT_SIZE);
}

int ak_line_set(ak_kernel *k, const double *scalars, const double *points, const double *knots, int n_knots)
{
    if (!k || !k->line.on || !scalars || !points || n_knots < 0 || (n_knots && !knots))
        return AK_BAD_ARGUMENT;
    ak_line *L = &k->line;
    int M = k->cfg.n_points;
    if (!(scalars[0] > 0.0) || !isfinite(scalars[0]))
        return AK_BAD_ARGUMENT;
    for (int s = 1; s < 5; ++s)
        if (!isfinite(scalars[s]))
            return AK_BAD_ARGUMENT;
    for (int j = 0; j < n_knots; ++j) {
        const double *kn = knots + (size_t)j * AK_KNOT_SIZE;
        for (int s = 0; s < AK_KNOT_SIZE; ++s)
            if (!isfinite(kn[s]))
                return AK_BAD_ARGUMENT;
        if (kn[K_NEXT] < 0 || kn[K_NEXT] >= M || kn[K_NEXT] != floor(kn[K_NEXT]) ||
            (kn[K_PHASE] != 0.0 && kn[K_PHASE] != 1.0))
            return AK_BAD_ARGUMENT;
    }
    for (int i = 0; i < 3 * M; ++i)
        if (!isfinite(points[i]))
            return AK_BAD_ARGUMENT;
    if (ak_line_reserve(k, n_knots) != AK_OK)
        return AK_NO_MEMORY;
    L->U = scalars[0];
    L->le_t = scalars[1];
    L->le_value = scalars[2];
    L->le_slope = scalars[3];
    L->seq = scalars[4];
    for (int i = 0; i < M; ++i) {
        L->q[i] = points[i];
        L->latest[i] = points[M + i];
        L->ramping[i] = points[2 * M + i];
    }
    if (n_knots)
        memcpy(L->knots, knots, sizeof(double) * (size_t)n_knots * AK_KNOT_SIZE);
    L->n_knots = n_knots;
    ak_window_off(k);
    return AK_OK;
}
