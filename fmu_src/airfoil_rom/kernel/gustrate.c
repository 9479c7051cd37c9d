/* The central rate of the convected gust's point signals in the samples (docs/gust.md, 4.5).
 *
 * A piecewise-linear signal's rate is piecewise constant: a sample at the fraction theta of a
 * segment is off by (theta - 1/2) h g''. When U h is a multiple of the element length every
 * point's sample falls at the same fraction and the error is coherent (1 % of lift at k = 1).
 * So at the end of an advance of length h point i's rate in the loads is the central difference
 * (g_i(t + h/2) - g_i(t - h/2)) / h of its own signal, where that is known: g_i(t + h/2) depends
 * on the leading-edge gust up to t + h/2 - d_i + w_i/2 (d_i = (x_i + 1)/U the convection delay,
 * w_i the front width), which is at or before t when d_i >= (h + w_i)/2. The midpoint values are
 * recorded during the advance; the values ahead come, when the loads are evaluated, from a scratch
 * copy of the delay line run on to t + h/2 with no new leading-edge change. The first points keep
 * the segment's slope. Only the output map changes (ak_loads); the dynamics use the signals.
 */
#include <math.h>
#include <string.h>

#include "kernel_internal.h"

void ak_window_mid(ak_kernel *k, double t_mid)
{
    for (int i = 0; i < k->cfg.n_points; ++i) {
        int c = AK_CHANNELS + i;
        k->win.mid[i] = k->u0[c] + k->u1[c] * (t_mid - k->t_ref);
    }
}

static void peek(ak_kernel *k, double t_ahead)
{
    /* the point values at t_ahead of the line run on from now without a new leading-edge knot;
     * each point's value is taken from its own last change (base value pb at time pt), so that the
     * points no event touches get the same arithmetic whatever else is in flight */
    const ak_line *L = &k->line;
    ak_line *P = &k->win.peek;
    ak_window *W = &k->win;
    int M = k->cfg.n_points;
    size_t np = sizeof(double) * (size_t)M;
    double *u0 = W->pu0, *u1 = W->pu1, t = k->t;
    P->on = 1;
    P->U = L->U;
    P->x = L->x;
    P->width = L->width;
    memcpy(P->q, L->q, np);
    memcpy(P->latest, L->latest, np);
    memcpy(P->ramping, L->ramping, np);
    memcpy(P->knots, L->knots, sizeof(double) * (size_t)L->n_knots * AK_KNOT_SIZE);
    P->n_knots = L->n_knots;
    for (int i = 0; i < M; ++i) {
        W->pb[i] = k->u0[AK_CHANNELS + i] + k->u1[AK_CHANNELS + i] * (t - k->t_ref);
        W->pt[i] = t;
        u1[i] = k->u1[AK_CHANNELS + i];
    }
    double eps = 1e-12 * fmax(1.0, fabs(t_ahead)); /* as ak_advance groups events */
    for (double a = ak_line_next_event_of(P); a <= t_ahead + eps; a = ak_line_next_event_of(P)) {
        t = fmax(a, t);
        for (int i = 0; i < M; ++i) {
            u0[i] = W->pb[i] + u1[i] * (t - W->pt[i]);
            W->pslope[i] = u1[i];
        }
        ak_line_apply_to(P, M, u0, u1, t, t + eps);
        for (int i = 0; i < M; ++i)
            if (u0[i] != W->pb[i] + W->pslope[i] * (t - W->pt[i]) || u1[i] != W->pslope[i]) {
                W->pb[i] = u0[i]; /* an event changed the point: its new base */
                W->pt[i] = t;
            }
    }
    for (int i = 0; i < M; ++i)
        W->ahead[i] = W->pb[i] + u1[i] * (t_ahead - W->pt[i]);
}

void ak_window_close(ak_kernel *k, double h)
{
    k->win.h = h;
    k->win.on = 1;
}

void ak_window_ahead(ak_kernel *k)
{
    /* the values at t + h/2 from the line as it is now, when the loads are evaluated (not at the
     * advance's end: a leading-edge change set since then must not change the rounding of a
     * state restored with it) */
    if (k->win.on)
        peek(k, k->t + 0.5 * k->win.h);
}

double ak_window_rate(const ak_kernel *k, int i, int *used)
{
    /* after ak_window_ahead */
    const ak_window *W = &k->win;
    double d = (k->line.x[i] + 1.0) / k->line.U, need = 0.5 * (W->h + k->line.width[i]);
    *used = W->on && d >= need - 1e-12 * fmax(1.0, need);
    return *used ? (W->ahead[i] - W->mid[i]) / W->h : k->u1[AK_CHANNELS + i];
}

int ak_rate_window_get(const ak_kernel *k, double *h, double *mid)
{
    if (!k || !k->line.on)
        return 0;
    if (h)
        *h = k->win.on ? k->win.h : 0.0;
    if (mid && k->win.on)
        memcpy(mid, k->win.mid, sizeof(double) * (size_t)k->cfg.n_points);
    return k->win.on;
}

int ak_rate_window_set(ak_kernel *k, int on, double h, const double *mid)
{
    if (!k || !k->line.on)
        return AK_BAD_ARGUMENT;
    if (!on) {
        k->win.on = 0;
        return AK_OK;
    }
    if (!mid || !(h > 0.0) || !isfinite(h))
        return AK_BAD_ARGUMENT;
    for (int i = 0; i < k->cfg.n_points; ++i)
        if (!isfinite(mid[i]))
            return AK_BAD_ARGUMENT;
    memcpy(k->win.mid, mid, sizeof(double) * (size_t)k->cfg.n_points);
    ak_window_close(k, h);
    return AK_OK;
}
