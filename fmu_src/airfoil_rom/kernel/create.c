/* The kernel's life: ak_create allocates every array of a kernel (the regions' data and step
 * caches, the delay line and its rate window, the variational work) and ak_free releases them.
 * Above every other unit: it calls etdrk4.c's and gustline.c's allocation and release. */
#include <math.h>
#include <stdlib.h>

#include "kernel_internal.h"

static void *zalloc(size_t n, size_t size, int *ok)
{
    void *p = calloc(n ? n : 1, size);
    if (!p)
        *ok = 0;
    return p;
}

ak_kernel *ak_create(const ak_config *cfg, int *status)
{
    int n = cfg->n, ok = 1;
    if (n < 4 || cfg->n_points < 0 || cfg->i_alpha < 0 || cfg->i_alpha >= n || cfg->i_alphadot < 0 ||
        cfg->i_alphadot >= n || cfg->i_h < 0 || cfg->i_h >= n || !(cfg->h_max > 0.0) ||
        !(cfg->alpha_s >= 0.0) || !isfinite(cfg->eta_k) || !(cfg->alpha_limit > 0.0) ||
        !(cfg->h_limit > 0.0) || (cfg->i_beta >= n) || (cfg->i_betadot >= n)) {
        *status = AK_BAD_ARGUMENT;
        return NULL;
    }
    ak_kernel *k = calloc(1, sizeof *k);
    if (!k) {
        *status = AK_NO_MEMORY;
        return NULL;
    }
    k->cfg = *cfg;
    k->n = n;
    k->n_in = AK_CHANNELS + cfg->n_points;
    k->m_max = n;
    k->single = cfg->alpha_s == 0.0;
    size_t nn = (size_t)n, ni = (size_t)k->n_in;
    for (int key = 0; key < 2; ++key) {
        ak_rdata *R = &k->reg[key];
        R->D = zalloc(nn, sizeof(cplx), &ok);
        R->V = zalloc(nn * nn, sizeof(cplx), &ok);
        R->Vinv = zalloc(nn * nn, sizeof(cplx), &ok);
        R->e_t = zalloc(nn, sizeof(cplx), &ok);
        R->B_t = zalloc(nn * ni, sizeof(cplx), &ok);
        R->const_t = zalloc(nn, sizeof(cplx), &ok);
        R->ca = zalloc(nn, sizeof(cplx), &ok);
        R->cad = zalloc(nn, sizeof(cplx), &ok);
        R->ch = zalloc(nn, sizeof(cplx), &ok);
        R->W = zalloc(3 * nn, sizeof(cplx), &ok);
        R->L_in = zalloc(3 * ni, sizeof(double), &ok);
        for (int s = 0; s < AK_STEP_SLOTS && ok; ++s)
            ok = ak_step_alloc(&R->slots[s], n) == AK_OK;
        for (int s = 0; s < 2 && ok; ++s)
            ok = ak_step_alloc(&R->scratch[s], n) == AK_OK;
    }
    for (int r = 0; r < 3; ++r) {
        k->cv[r] = zalloc(nn, sizeof(cplx), &ok);
        k->cs[r] = zalloc(nn, sizeof(cplx), &ok);
    }
    k->T = zalloc(nn * ni, sizeof(double), &ok);
    k->Ls = zalloc(ni * 3, sizeof(double), &ok);
    k->z = zalloc(nn, sizeof(cplx), &ok);
    k->z0 = zalloc(nn, sizeof(cplx), &ok);
    k->z1 = zalloc(nn, sizeof(cplx), &ok);
    k->zs = zalloc(nn, sizeof(cplx), &ok);
    k->zsub = zalloc(nn, sizeof(cplx), &ok);
    k->zf = zalloc(nn, sizeof(cplx), &ok);
    k->u0 = zalloc(ni, sizeof(double), &ok);
    k->u1 = zalloc(ni, sizeof(double), &ok);
    k->y = zalloc(nn, sizeof(double), &ok);
    k->Z = zalloc(nn * nn, sizeof(cplx), &ok);
    k->Z0 = zalloc(nn * nn, sizeof(cplx), &ok);
    k->Z1 = zalloc(nn * nn, sizeof(cplx), &ok);
    k->Y = zalloc(nn * nn, sizeof(double), &ok);
    k->dg = zalloc(4 * nn, sizeof(double), &ok);
    if (cfg->n_points > 0) {
        size_t np = (size_t)cfg->n_points;
        k->line.x = zalloc(np, sizeof(double), &ok);
        k->line.width = zalloc(np, sizeof(double), &ok);
        k->line.q = zalloc(np, sizeof(double), &ok);
        k->line.latest = zalloc(np, sizeof(double), &ok);
        k->line.ramping = zalloc(np, sizeof(double), &ok);
        k->line.cap = 64;
        k->line.knots = zalloc((size_t)k->line.cap * AK_KNOT_SIZE, sizeof(double), &ok);
        for (int i = 0; ok && i < cfg->n_points; ++i)
            k->line.latest[i] = -1.0;
        ak_window *W = &k->win; /* the central rate's window and its scratch copy of the line */
        W->mid = zalloc(np, sizeof(double), &ok);
        W->ahead = zalloc(np, sizeof(double), &ok);
        W->pu0 = zalloc(np, sizeof(double), &ok);
        W->pu1 = zalloc(np, sizeof(double), &ok);
        W->pb = zalloc(np, sizeof(double), &ok);
        W->pt = zalloc(np, sizeof(double), &ok);
        W->pslope = zalloc(np, sizeof(double), &ok);
        W->peek.q = zalloc(np, sizeof(double), &ok);
        W->peek.latest = zalloc(np, sizeof(double), &ok);
        W->peek.ramping = zalloc(np, sizeof(double), &ok);
        W->peek.cap = k->line.cap;
        W->peek.knots = zalloc((size_t)W->peek.cap * AK_KNOT_SIZE, sizeof(double), &ok);
    }
    if (!ok) {
        ak_free(k);
        *status = AK_NO_MEMORY;
        return NULL;
    }
    *status = AK_OK;
    return k;
}

void ak_free(ak_kernel *k)
{
    if (!k)
        return;
    for (int key = 0; key < 2; ++key) {
        ak_rdata *R = &k->reg[key];
        cplx *arrays[] = {R->D, R->V, R->Vinv, R->e_t, R->B_t, R->const_t, R->ca, R->cad, R->ch, R->W};
        for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; ++i)
            free(arrays[i]);
        free(R->L_in);
        for (int s = 0; s < AK_STEP_SLOTS; ++s)
            ak_step_release(&R->slots[s]);
        ak_step_release(&R->scratch[0]);
        ak_step_release(&R->scratch[1]);
    }
    for (int r = 0; r < 3; ++r) {
        free(k->cv[r]);
        free(k->cs[r]);
    }
    void *arrays[] = {k->T, k->Ls, k->z, k->z0, k->z1, k->zs, k->zsub, k->zf, k->u0, k->u1, k->y, k->Z, k->Z0, k->Z1,
                      k->Y, k->dg};
    for (size_t i = 0; i < sizeof arrays / sizeof arrays[0]; ++i)
        free(arrays[i]);
    ak_line_release(&k->line);
    ak_window *W = &k->win; /* its peek shares x and width with the line */
    void *win[] = {W->mid,    W->ahead,       W->pu0,           W->pu1,           W->pb,
                   W->pt,     W->pslope,      W->peek.q,        W->peek.latest,   W->peek.ramping,
                   W->peek.knots};
    for (size_t i = 0; i < sizeof win / sizeof win[0]; ++i)
        free(win[i]);
    free(k);
}
