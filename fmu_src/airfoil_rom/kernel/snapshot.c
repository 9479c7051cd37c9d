/* The kernel's state as bytes, and its validation: ak_state_size, ak_state_save, ak_state_check,
 * ak_state_load (docs/kernel.md, "State bytes").
 *
 * A state written by ak_state_save continues bit for bit after ak_state_load into a kernel with
 * the same regions. ak_state_check refuses, with a message naming the field, anything that no
 * run of this kernel could have reached: another size, magic or version; another dimension,
 * region count or number of gust points; a region that does not contain alpha (to 1e-12 + 1e-9
 * alpha_s, the accuracy of the event location); a state outside the divergence bounds; a real
 * mode's coordinate with an imaginary part; non-finite numbers; the flap command or its slope
 * without a flap; a delay line at another speed than the kernel's, knots emitted after the
 * state's time, out of emission order, with a next point the front has not reached or has
 * passed (to 1e-9 in x), points whose slope is not their pattern's or whose value is not that
 * of the knot in flight that governs them, a rate window (the central rate of the loads) that is not
 * off or a positive step with finite values. Nothing is read before the sizes are checked and
 * nothing of the kernel changes unless the whole state is accepted.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "kernel_internal.h"

#define STATE_MAGIC 0x54534b41u /* "AKST" */
#define STATE_VERSION 2u /* 2: the central rate's window */
#define HEADER_BYTES 32
/* positions on the chord agree to this (semichords): rounding of x_ref + U (t - t_ref) */
#define X_TOL 1e-9

typedef struct {
    uint32_t magic, version, n, n_points, m, n_knots;
    int32_t region;
    uint32_t reserved;
} state_header;

enum { K_T, K_X, K_VALUE, K_Q, K_JUMP, K_NEXT, K_PHASE, K_SEQ };

static size_t doubles_for(const ak_kernel *k, int m, size_t n_knots)
{
    size_t M = (size_t)k->cfg.n_points, n = 2 + 2 * (size_t)m + 2 * (size_t)k->n_in;
    return M ? n + 5 + 3 * M + AK_KNOT_SIZE * n_knots + 2 + M : n; /* + window: on, h, mid */
}

size_t ak_state_size(const ak_kernel *k)
{
    return HEADER_BYTES + 8 * doubles_for(k, ak_creg(k, k->region)->m, (size_t)k->line.n_knots);
}

size_t ak_state_size_max(const ak_kernel *k)
{
    int m = k->reg[1].m > k->reg[0].m ? k->reg[1].m : k->reg[0].m;
    return HEADER_BYTES + 8 * doubles_for(k, m, k->cfg.n_points ? AK_STATE_MAX_KNOTS : 0);
}

int ak_state_save(const ak_kernel *k, void *buf, size_t cap, size_t *written)
{
    size_t size = ak_state_size(k);
    if (!buf || cap < size)
        return AK_BAD_ARGUMENT;
    if (k->line.n_knots > AK_STATE_MAX_KNOTS)
        return AK_BAD_STATE;
    const ak_rdata *R = ak_creg(k, k->region);
    state_header h = {STATE_MAGIC, STATE_VERSION, (uint32_t)k->n, (uint32_t)k->cfg.n_points, (uint32_t)R->m,
                      (uint32_t)k->line.n_knots, k->region, 0};
    unsigned char *p = buf;
    memcpy(p, &h, sizeof h);
    double *d = (double *)(void *)(p + HEADER_BYTES);
    d[0] = k->t;
    d[1] = (double)k->n_events;
    memcpy(d + 2, k->z, sizeof(cplx) * (size_t)R->m);
    d += 2 + 2 * (size_t)R->m;
    ak_get_inputs(k, d, d + k->n_in);
    d += 2 * (size_t)k->n_in;
    if (k->cfg.n_points) {
        int M = k->cfg.n_points;
        ak_line_get(k, d, d + 5, d + 5 + 3 * M);
        double *w = d + 5 + 3 * (size_t)M + AK_KNOT_SIZE * (size_t)k->line.n_knots;
        memset(w, 0, sizeof(double) * (size_t)(2 + M));
        w[0] = ak_rate_window_get(k, w + 1, w + 2);
    }
    if (written)
        *written = size;
    return AK_OK;
}

#if defined(__MINGW32__)
#define STATE_FORMAT(f, a) __attribute__((format(gnu_printf, f, a)))
#elif defined(__GNUC__)
#define STATE_FORMAT(f, a) __attribute__((format(printf, f, a)))
#else
#define STATE_FORMAT(f, a)
#endif

static int bad(char *msg, size_t len, const char *fmt, ...) STATE_FORMAT(3, 4);
static int bad(char *msg, size_t len, const char *fmt, ...)
{
    if (msg && len) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, len, fmt, ap);
        va_end(ap);
    }
    return AK_BAD_STATE;
}

static int all_finite(const double *a, size_t n)
{
    for (size_t i = 0; i < n; ++i)
        if (!isfinite(a[i]))
            return 0;
    return 1;
}

static int is_count(double x, double lo, double hi) { return x == floor(x) && x >= lo && x <= hi; }

/* the parts of a state buffer whose sizes have been checked */
typedef struct {
    state_header h;
    double t, n_events;
    const cplx *z;
    const double *u0, *u1, *scalars, *points, *knots, *window;
} view;

static int read_view(const ak_kernel *k, const void *buf, size_t size, view *v, char *msg, size_t len)
{
    if (!buf || size < HEADER_BYTES)
        return bad(msg, len, "kernel state: %.0f bytes, less than its %d-byte header", (double)size, HEADER_BYTES);
    memcpy(&v->h, buf, sizeof v->h);
    const state_header *h = &v->h;
    if (h->magic != STATE_MAGIC || h->version != STATE_VERSION)
        return bad(msg, len, "kernel state: not a state of this kernel (magic %08x, version %u)", h->magic,
                   h->version);
    if (h->n != (uint32_t)k->n || h->n_points != (uint32_t)k->cfg.n_points)
        return bad(msg, len, "kernel state: %u states and %u gust points, the kernel has %d and %d", h->n,
                   h->n_points, k->n, k->cfg.n_points);
    int single = k->single, r = h->region;
    if (r < -1 || r > 1 || (single && r != 1))
        return bad(msg, len, "kernel state: region %d is not one of this kernel's (%s)", r,
                   single ? "1: alpha_s = 0" : "-1, 0, 1");
    if (h->m != (uint32_t)ak_creg(k, r)->m)
        return bad(msg, len, "kernel state: %u coordinates, region %d has %d", h->m, r, ak_creg(k, r)->m);
    if (h->n_knots > AK_STATE_MAX_KNOTS || (!k->cfg.n_points && h->n_knots))
        return bad(msg, len, "kernel state: %u knots of the delay line (at most %d, none without it)",
                   h->n_knots, k->cfg.n_points ? AK_STATE_MAX_KNOTS : 0);
    size_t want = HEADER_BYTES + 8 * doubles_for(k, (int)h->m, h->n_knots);
    if (size != want)
        return bad(msg, len, "kernel state: %.0f bytes where its header says %.0f", (double)size, (double)want);
    if (h->reserved != 0)
        return bad(msg, len, "kernel state: the header's reserved field is %u, not 0", h->reserved);
    const double *d = (const double *)(const void *)((const unsigned char *)buf + HEADER_BYTES);
    v->t = d[0];
    v->n_events = d[1];
    v->z = (const cplx *)(const void *)(d + 2);
    v->u0 = d + 2 + 2 * h->m;
    v->u1 = v->u0 + k->n_in;
    v->scalars = v->u1 + k->n_in;
    v->points = v->scalars + 5;
    v->knots = v->points + 3 * k->cfg.n_points;
    v->window = v->knots + AK_KNOT_SIZE * (size_t)h->n_knots;
    return AK_OK;
}

static int check_motion(const ak_kernel *k, const view *v, char *msg, size_t len)
{
    int r = v->h.region, m = (int)v->h.m;
    const ak_rdata *R = ak_creg(k, r);
    if (!isfinite(v->t))
        return bad(msg, len, "kernel state: the time t = %g is not finite", v->t);
    if (!is_count(v->n_events, 0.0, 9007199254740992.0))
        return bad(msg, len, "kernel state: the event count %g is not a non-negative integer", v->n_events);
    if (!all_finite((const double *)(const void *)v->z, 2 * (size_t)m))
        return bad(msg, len, "kernel state: the coordinates z are not finite");
    for (int j = 0; j < m; ++j)
        if (cimag(R->D[j]) == 0.0 && cimag(v->z[j]) != 0.0)
            return bad(msg, len, "kernel state: z[%d] of a real mode has the imaginary part %g", j,
                       cimag(v->z[j]));
    double alpha = ak_re_dot(R->ca, v->z, m), h = ak_re_dot(R->ch, v->z, m);
    if (!(fabs(alpha) <= k->cfg.alpha_limit && fabs(h) <= k->cfg.h_limit))
        return bad(msg, len, "kernel state: alpha = %g, h = %g outside the divergence bounds (%g, %g)", alpha,
                   h, k->cfg.alpha_limit, k->cfg.h_limit);
    double s = k->cfg.alpha_s, tol = 1e-12 + 1e-9 * s;
    int inside = k->single || (r == 1 && alpha >= s - tol) || (r == 0 && fabs(alpha) <= s + tol) ||
                 (r == -1 && alpha <= -s + tol);
    if (!inside)
        return bad(msg, len, "kernel state: region %d does not contain alpha = %.17g (alpha_s = %g)", r, alpha, s);
    if (!all_finite(v->u0, (size_t)k->n_in) || !all_finite(v->u1, (size_t)k->n_in))
        return bad(msg, len, "kernel state: the inputs or their slopes are not finite");
    if (k->cfg.i_beta < 0 && (v->u0[3] != 0.0 || v->u1[3] != 0.0))
        return bad(msg, len, "kernel state: the flap command %g (slope %g) without a flap (valid: 0)", v->u0[3],
                   v->u1[3]);
    return AK_OK;
}

static const double *knot_of(const view *v, double seq)
{
    for (uint32_t j = 0; j < v->h.n_knots; ++j)
        if (v->knots[(size_t)j * AK_KNOT_SIZE + K_SEQ] == seq)
            return v->knots + (size_t)j * AK_KNOT_SIZE;
    return NULL;
}

static int check_knots(const ak_kernel *k, const view *v, char *msg, size_t len)
{
    const double *sc = v->scalars, *x = k->line.x, *w = k->line.width;
    double U = sc[0], t = v->t, tol_t = 1e-12 * fmax(1.0, fabs(t));
    int M = k->cfg.n_points;
    for (uint32_t j = 0; j < v->h.n_knots; ++j) {
        const double *kn = v->knots + (size_t)j * AK_KNOT_SIZE;
        if (!all_finite(kn, AK_KNOT_SIZE))
            return bad(msg, len, "kernel state: knot %u of the delay line is not finite", j);
        if (!(kn[K_T] <= t + tol_t) || !is_count(kn[K_SEQ], 0.0, sc[4] - 1.0) ||
            (j && !(kn[K_SEQ] > kn[K_SEQ - AK_KNOT_SIZE])))
            return bad(msg, len, "kernel state: knot %u was not emitted before the state's time in order "
                       "(t_ref = %g, seq %g of %g)", j, kn[K_T], kn[K_SEQ], sc[4]);
        if (!is_count(kn[K_NEXT], 0.0, M - 1) || (kn[K_PHASE] != 0.0 && kn[K_PHASE] != 1.0))
            return bad(msg, len, "kernel state: knot %u has the next point %g of %d (phase %g)", j, kn[K_NEXT], M,
                       kn[K_PHASE]);
        /* next point i: its ramp's start (phase 0) or end is due, point i - 1's end is past; events
         * may be applied up to 1e-12 max(1, |t|) early (ak_advance) */
        int i = (int)kn[K_NEXT], ramp = 1; /* every knot ramps (gustline.c) */
        double pos = kn[K_X] + U * (t - kn[K_T]), tol = X_TOL + 2.0 * U * tol_t;
        double half = ramp ? 0.5 * U * w[i] : 0.0, before = i ? x[i - 1] + (ramp ? 0.5 * U * w[i - 1] : 0.0) : -1.0;
        double ahead = kn[K_PHASE] == 0.0 ? x[i] - half : x[i] + half;
        if (!(pos >= before - tol && pos <= ahead + tol))
            return bad(msg, len, "kernel state: knot %u is at x = %.17g, not between point %d (x = %g), which "
                       "it has passed, and its next point %d (x = %g)", j, pos, i - 1, before, i, x[i]);
    }
    return AK_OK;
}

static int check_line(const ak_kernel *k, const view *v, char *msg, size_t len)
{
    if (!k->cfg.n_points)
        return AK_OK;
    const double *sc = v->scalars, *q = v->points;
    int M = k->cfg.n_points;
    const double *latest = q + M, *ramping = q + 2 * M;
    if (!all_finite(sc, 5) || sc[0] != k->line.U || !(sc[1] <= v->t + 1e-12 * fmax(1.0, fabs(v->t))) || !is_count(sc[4], 0.0, 9007199254740992.0))
        return bad(msg, len, "kernel state: the delay line's speed U = %g (the kernel's %g), last knot at %g "
                   "or emission count %g do not fit", sc[0], k->line.U, sc[1], sc[4]);
    if (!all_finite(q, 3 * (size_t)M))
        return bad(msg, len, "kernel state: the delay line's points are not finite");
    int rc = check_knots(k, v, msg, len);
    if (rc != AK_OK)
        return rc;
    const double *w = v->window;
    if (w[0] != 0.0 && w[0] != 1.0)
        return bad(msg, len, "kernel state: the rate window's flag is %g (0 or 1)", w[0]);
    if (w[0] == 1.0 ? !(w[1] > 0.0 && isfinite(w[1]) && all_finite(w + 2, (size_t)M)) : (w[1] != 0.0))
        return bad(msg, len, "kernel state: the rate window's step %g or its values are not valid", w[1]);
    for (int i = 0; i < M; ++i) {
        int c = AK_CHANNELS + i;
        if (w[0] == 0.0 && w[2 + i] != 0.0)
            return bad(msg, len, "kernel state: the rate window is off but holds the value %g", w[2 + i]);
        if (!is_count(latest[i], -1.0, sc[4] - 1.0) || (ramping[i] != 0.0 && ramping[i] != 1.0))
            return bad(msg, len, "kernel state: point %d follows knot %g (ramping %g)", i, latest[i], ramping[i]);
        const double *kn = knot_of(v, latest[i]);
        if (ramping[i] != 0.0) {
            if (!kn)
                return bad(msg, len, "kernel state: point %d ramps towards knot %g, which is not in flight", i,
                           latest[i]);
            /* the ramp ends on the knot's pattern (gustline.c, ramp_slope) */
            double t_end = kn[K_T] + (k->line.x[i] - kn[K_X]) / sc[0] + 0.5 * k->line.width[i];
            double target = kn[K_VALUE] + kn[K_Q] * (kn[K_X] + sc[0] * (t_end - kn[K_T]) - k->line.x[i]);
            double end = v->u0[c] + v->u1[c] * (t_end - v->t);
            if (t_end > v->t && !(fabs(end - target) <= 1e-9 * fmax(1.0, fabs(target))))
                return bad(msg, len, "kernel state: point %d ramps to %.17g, not to %.17g of the knot it ramps "
                           "towards", i, end, target);
            continue;
        }
        if (v->u1[c] != q[i] * sc[0])
            return bad(msg, len, "kernel state: the gust's slope %g at point %d is not its pattern's %g", v->u1[c],
                       i, q[i] * sc[0]);
        if (kn && (int)kn[K_NEXT] > i) {
            double g = kn[K_VALUE] + kn[K_Q] * (kn[K_X] + sc[0] * (v->t - kn[K_T]) - k->line.x[i]);
            if (!(fabs(v->u0[c] - g) <= 1e-9 * fmax(1.0, fabs(g))))
                return bad(msg, len, "kernel state: the gust %.17g at point %d is not %.17g of the knot that "
                           "governs it", v->u0[c], i, g);
        }
    }
    return AK_OK;
}

int ak_state_check(const ak_kernel *k, const void *buf, size_t size, char *msg, size_t msg_len)
{
    if (!k || !k->reg[1].ready || (!k->single && !k->reg[0].ready))
        return AK_NOT_READY;
    view v;
    int rc = read_view(k, buf, size, &v, msg, msg_len);
    if (rc == AK_OK)
        rc = check_motion(k, &v, msg, msg_len);
    if (rc == AK_OK)
        rc = check_line(k, &v, msg, msg_len);
    return rc;
}

int ak_state_load(ak_kernel *k, const void *buf, size_t size, char *msg, size_t msg_len)
{
    int rc = ak_state_check(k, buf, size, msg, msg_len);
    if (rc != AK_OK)
        return rc;
    view v;
    read_view(k, buf, size, &v, NULL, 0);
    int M = k->cfg.n_points;
    if (M && (rc = ak_line_set(k, v.scalars, v.points, v.knots, (int)v.h.n_knots)) != AK_OK)
        return rc;
    /* as PiecewiseIntegrator.restore: the time, the inputs at it, the raw state, the events */
    k->t = k->t_ref = v.t;
    ak_set_inputs(k, v.u0, v.u1);
    ak_set_raw_state(k, v.t, v.h.region, (const double *)(const void *)v.z);
    k->n_events = (long)v.n_events;
    if (M)
        ak_rate_window_set(k, v.window[0] != 0.0, v.window[1], v.window + 2);
    return AK_OK;
}
