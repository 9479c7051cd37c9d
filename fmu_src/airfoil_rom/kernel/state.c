/* The kernel's state: physical and raw state, inputs, outputs (state, derivative, loads),
 * the variational matrix and the event log. */
#include <math.h>
#include <string.h>

#include "kernel_internal.h"

int ak_region_of(const ak_kernel *k, double alpha, double alphadot, double alphaddot)
{
    /* on a boundary the direction of motion decides: the rate or, at rest, the pitch
     * acceleration (the same on both sides, f being continuous) */
    if (k->single)
        return 1;
    double s = k->cfg.alpha_s;
    if (alpha > s || (alpha == s && (alphadot > 0 || (alphadot == 0 && alphaddot > 0))))
        return 1;
    if (alpha < -s || (alpha == -s && (alphadot < 0 || (alphadot == 0 && alphaddot < 0))))
        return -1;
    return 0;
}

void ak_y_hat_of(const ak_kernel *k, int r, const cplx *z, double *y)
{
    const ak_rdata *R = ak_creg(k, r);
    int m = R->m;
    for (int i = 0; i < k->n; ++i)
        y[i] = ak_re_dot(R->V + (size_t)i * (size_t)m, z, m);
}

double ak_alpha_ddot(ak_kernel *k, int r, const cplx *z, double t)
{
    /* alpha'' = Re(c_alpha' . (D z + e_t g_c(alpha) + c(t))) */
    const ak_rdata *R = ak_creg(k, r);
    const cplx *c = ak_forcing_at(k, r, t, k->zs);
    double g = ak_cubic(k, ak_re_dot(R->ca, z, R->m), r), s = 0.0;
    for (int j = 0; j < R->m; ++j)
        s += creal(R->cad[j] * (R->D[j] * z[j] + R->e_t[j] * g + c[j]));
    return s;
}

static int ready(const ak_kernel *k) { return k->reg[1].ready && (k->single || k->reg[0].ready); }

static void to_eigen(const ak_kernel *k, int r, const double *y_hat, cplx *z)
{
    const ak_rdata *R = ak_creg(k, r);
    int n = k->n;
    for (int j = 0; j < R->m; ++j) {
        cplx s = 0.0;
        for (int i = 0; i < n; ++i)
            s += R->Vinv[j * n + i] * y_hat[i];
        z[j] = s;
    }
}

int ak_set_physical_state(ak_kernel *k, double t, const double *y)
{
    /* y_hat = y - T u (the inputs' offsets), its region, and z = V^-1 y_hat */
    if (!k || !y || !isfinite(t))
        return AK_BAD_ARGUMENT;
    if (!ready(k))
        return AK_NOT_READY;
    int n = k->n, ni = k->n_in;
    ak_rereference(k);
    if (t != k->t)
        ak_window_off(k);
    k->t = k->t_ref = t;
    for (int i = 0; i < n; ++i) {
        double s = y[i];
        for (int c = 0; c < ni; ++c)
            if (k->u0[c] != 0.0)
                s -= k->T[i * ni + c] * k->u0[c];
        k->y[i] = s;
    }
    double a = k->y[k->cfg.i_alpha], ad = k->y[k->cfg.i_alphadot], add = 0.0;
    if (!k->single && fabs(a) == k->cfg.alpha_s && ad == 0.0) {
        to_eigen(k, 0, k->y, k->zs + 0);
        memcpy(k->z0, k->zs, sizeof(cplx) * (size_t)k->reg[0].m);
        add = ak_alpha_ddot(k, 0, k->z0, t);
    }
    k->region = ak_region_of(k, a, ad, add);
    to_eigen(k, k->region, k->y, k->z);
    k->proj_valid = 0;
    return AK_OK;
}

int ak_set_raw_state(ak_kernel *k, double t, int region, const double *z)
{
    if (!k || !z || !isfinite(t) || region < -1 || region > 1 || (k->single && region != 1))
        return AK_BAD_ARGUMENT;
    if (!ready(k))
        return AK_NOT_READY;
    if (t != k->t)
        ak_window_off(k);
    k->t = t;
    k->t_ref = t;
    k->region = region;
    memcpy(k->z, z, sizeof(cplx) * (size_t)ak_creg(k, region)->m);
    k->proj_valid = 0;
    return AK_OK;
}

double ak_time(const ak_kernel *k) { return k->t; }
void ak_set_time(ak_kernel *k, double t)
{
    ak_rereference(k);
    if (t != k->t)
        ak_window_off(k);
    k->t = k->t_ref = t;
}
int ak_region(const ak_kernel *k) { return k->region; }
long ak_events(const ak_kernel *k) { return k->n_events; }
void ak_set_events(ak_kernel *k, long n) { k->n_events = n; }

void ak_get_z(const ak_kernel *k, double *z) { memcpy(z, k->z, sizeof(cplx) * (size_t)ak_creg(k, k->region)->m); }

static double input_at(const ak_kernel *k, int c) { return k->u0[c] + k->u1[c] * (k->t - k->t_ref); }

void ak_get_state(const ak_kernel *k, double *y, double *y_hat)
{
    int n = k->n, ni = k->n_in;
    double *yh = y_hat ? y_hat : y;
    ak_y_hat_of(k, k->region, k->z, yh);
    if (!y)
        return;
    if (y != yh)
        memcpy(y, yh, sizeof(double) * (size_t)n);
    for (int c = 0; c < ni; ++c) {
        double u = input_at(k, c);
        if (u != 0.0)
            for (int i = 0; i < n; ++i)
                y[i] += k->T[i * ni + c] * u;
    }
}

void ak_derivative(const ak_kernel *k, double *ydot)
{
    /* y' = Re(V (D z + e_t g_c + c(t))) + T u' */
    ak_kernel *mk = (ak_kernel *)k;  /* the forcing cache only */
    int r = k->region, n = k->n, ni = k->n_in;
    const ak_rdata *R = ak_creg(k, r);
    const cplx *c = ak_forcing_at(mk, r, k->t, mk->zs);
    double g = ak_cubic(k, ak_re_dot(R->ca, k->z, R->m), r);
    for (int j = 0; j < R->m; ++j)
        mk->z1[j] = R->D[j] * k->z[j] + R->e_t[j] * g + c[j];
    ak_y_hat_of(k, r, mk->z1, ydot);
    for (int c2 = 0; c2 < ni; ++c2)
        if (k->u1[c2] != 0.0)
            for (int i = 0; i < n; ++i)
                ydot[i] += k->T[i * ni + c2] * k->u1[c2];
}

void ak_loads(const ak_kernel *k, double *lmh)
{
    /* [l, m, m_h] = y Ly + y' Lyd + u Lu + u' Ls in eigen-coordinates: Re(W z) + w_c g_c(alpha)
     * + the constant of the region and the inputs; the per-point gust's u' is its central rate over
     * the last advance where that is known (gustrate.c), else the segment's slope (left limits) */
    int r = k->region, m = ak_creg(k, r)->m, ni = k->n_in;
    const ak_rdata *R = ak_creg(k, r);
    double alpha = ak_re_dot(R->ca, k->z, m), g = ak_cubic(k, alpha, r);
    ak_window_ahead((ak_kernel *)k); /* the window's scratch only */
    double off = (r != 0 && !k->single) ? r * k->cfg.alpha_s : 0.0;
    for (int q = 0; q < 3; ++q) {
        double s = ak_re_dot(R->W + (size_t)q * (size_t)m, k->z, m) + R->L_const[q] * off;
        for (int c = 0; c < ni; ++c) {
            double u = input_at(k, c), du = k->u1[c];
            if (u != 0.0)
                s += R->L_in[c * 3 + q] * u;
            if (c >= AK_CHANNELS && k->win.on) { /* the central rate where it is known */
                int used;
                du = ak_window_rate(k, c - AK_CHANNELS, &used);
            }
            if (du != 0.0)
                s += k->Ls[c * 3 + q] * du;
        }
        if (r != 0)
            s += R->w_c[q] * g;
        lmh[q] = s;
    }
}

int ak_set_inputs(ak_kernel *k, const double *u0, const double *u1)
{
    if (!k || !u0)
        return AK_BAD_ARGUMENT;
    for (int c = 0; c < k->n_in; ++c)
        if (!isfinite(u0[c]) || (u1 && !isfinite(u1[c])))
            return AK_BAD_ARGUMENT;
    for (int c = AK_CHANNELS; c < k->n_in && k->win.on; ++c) /* a point signal set anew */
        if (u0[c] != input_at(k, c) || (u1 ? u1[c] : 0.0) != k->u1[c])
            ak_window_off(k);
    k->t_ref = k->t;
    k->has_slopes = 0;
    for (int c = 0; c < k->n_in; ++c) {
        k->u0[c] = u0[c];
        k->u1[c] = u1 ? u1[c] : 0.0;
        k->has_slopes |= k->u1[c] != 0.0;
    }
    ak_invalidate_forcing(k);
    return AK_OK;
}

void ak_get_inputs(const ak_kernel *k, double *u0, double *u1)
{
    for (int c = 0; c < k->n_in; ++c) {
        if (u0)
            u0[c] = input_at(k, c);
        if (u1)
            u1[c] = k->u1[c];
    }
}

int ak_variational(ak_kernel *k, int on)
{
    if (!k)
        return AK_BAD_ARGUMENT;
    k->var_on = on != 0;
    if (k->var_on) {
        const ak_rdata *R = ak_creg(k, k->region);
        memcpy(k->Z, R->Vinv, sizeof(cplx) * (size_t)R->m * (size_t)k->n);
    }
    return AK_OK;
}

int ak_monodromy(const ak_kernel *k, double *Phi)
{
    /* Phi = d y_hat / d y0 = Re(V Z) */
    if (!k || !Phi || !k->var_on)
        return AK_BAD_ARGUMENT;
    const ak_rdata *R = ak_creg(k, k->region);
    int n = k->n, m = R->m;
    for (int i = 0; i < n; ++i)
        for (int c = 0; c < n; ++c) {
            double s = 0.0;
            for (int j = 0; j < m; ++j)
                s += creal(R->V[i * m + j] * k->Z[j * n + c]);
            Phi[i * n + c] = s;
        }
    return AK_OK;
}

void ak_set_event_log(ak_kernel *k, double *buf, int cap)
{
    k->log_buf = buf;
    k->log_cap = buf ? cap : 0;
    k->log_n = 0;
}

int ak_event_log_count(const ak_kernel *k) { return k->log_n; }

