/* The kernel's regions: construction from an eigen-decomposition, forcing, step cache.
 *
 * ak_set_region builds one region's data from the eigenvalues, eigenvectors and their inverse of
 * the region's matrix (A0 in the band, A_lin outside), as numpy's eig/inv or another eigensolver
 * give them: the half-coordinate folding with the real-mode fix, the actuator's exact decoupling,
 * e_t, the input columns, the constant forcing and the load rows in eigen-coordinates.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kernel_internal.h"

ak_rdata *ak_reg(ak_kernel *k, int r) { return &k->reg[(r == 0 && !k->single) ? 0 : 1]; }
const ak_rdata *ak_creg(const ak_kernel *k, int r) { return &k->reg[(r == 0 && !k->single) ? 0 : 1]; }

int ak_half_size(const ak_kernel *k, int key) { return (key == 0 || key == 1) ? k->reg[key].m : -1; }

static void decouple_actuator(const ak_kernel *k, ak_rdata *R)
{
    /* The actuator's rows (beta, beta') hold only the actuator, so the matrix is block
     * triangular: the other modes have beta = beta' = 0 in their eigenvectors and the actuator's
     * modes have left eigenvectors that vanish off beta, beta'. The eigensolver returns those
     * zeros to rounding; set them exactly, unless the split is not clean (see integrator docs). */
    int n = k->n, m = R->m, ib = k->cfg.i_beta, ibd = k->cfg.i_betadot, n_act = k->cfg.actuator_modes;
    double weight[n];
    int act[2] = {-1, -1};
    for (int j = 0; j < m; ++j) {
        double top = 0.0, all = 0.0;
        for (int i = 0; i < n; ++i) {
            double a = cabs(R->V[i * m + j]);
            all += a * a;
            if (i == ib || i == ibd)
                top += a * a;
        }
        weight[j] = all > 0.0 ? sqrt(top) / sqrt(all) : 0.0;
    }
    for (int a = 0; a < n_act; ++a) {
        int best = -1;
        for (int j = 0; j < m; ++j)
            if (j != act[0] && (best < 0 || weight[j] > weight[best]))
                best = j;
        act[a] = best;
    }
    double act_min = INFINITY, other_max = 0.0;
    for (int j = 0; j < m; ++j) {
        int is_act = j == act[0] || j == act[1];
        if (is_act && weight[j] < act_min)
            act_min = weight[j];
        if (!is_act && weight[j] > other_max)
            other_max = weight[j];
    }
    if (other_max > 1e-10 || act_min < 1e-6)
        return;
    for (int j = 0; j < m; ++j) {
        int is_act = j == act[0] || j == act[1];
        if (!is_act) {
            R->V[ib * m + j] = 0.0;
            R->V[ibd * m + j] = 0.0;
        } else {
            for (int i = 0; i < n; ++i)
                if (i != ib && i != ibd)
                    R->Vinv[j * n + i] = 0.0;
        }
    }
}

static int fold_half_basis(const ak_kernel *k, ak_rdata *R, const cplx *w, const cplx *V, const cplx *Vi)
{
    /* one coordinate per real mode or conjugate pair (the +Im member, V times 2): y = Re(V z);
     * the real modes' rows of V^-1 made exactly real so their Im(z) stays 0 (it would grow
     * unseen in an unstable real mode) */
    int n = k->n, pos = 0, neg = 0, m = 0;
    for (int j = 0; j < n; ++j) {
        pos += cimag(w[j]) > 0.0;
        neg += cimag(w[j]) < 0.0;
    }
    if (pos != neg)
        return AK_DEFECTIVE;
    m = n - neg;
    R->m = m;
    int jj = 0;
    for (int j = 0; j < n; ++j) {
        if (cimag(w[j]) < 0.0)
            continue;
        double weight = cimag(w[j]) > 0.0 ? 2.0 : 1.0;
        int real = cimag(w[j]) == 0.0;
        R->D[jj] = w[j];
        for (int i = 0; i < n; ++i) {
            R->V[i * m + jj] = V[i * n + j] * weight;
            R->Vinv[jj * n + i] = real ? creal(Vi[j * n + i]) : Vi[j * n + i];
        }
        ++jj;
    }
    return AK_OK;
}

int ak_set_region(ak_kernel *k, int key, const double *eigval, const double *eigvec, const double *eigvec_inv,
                  const double *e, const double *B, const double *T, const double *Ly, const double *Lyd,
                  const double *Lu)
{
    if (!k || (key != 0 && key != 1) || !eigval || !eigvec || !eigvec_inv || !e || !B || !T || !Ly || !Lyd ||
        !Lu)
        return AK_BAD_ARGUMENT;
    ak_rdata *R = &k->reg[key];
    int n = k->n, ni = k->n_in;
    int st = fold_half_basis(k, R, (const cplx *)eigval, (const cplx *)eigvec, (const cplx *)eigvec_inv);
    if (st != AK_OK)
        return st;
    int m = R->m;
    if (k->cfg.i_beta >= 0 && k->cfg.i_betadot >= 0 && k->cfg.actuator_modes > 0)
        decouple_actuator(k, R);
    R->linear = key == 0 || k->cfg.eta_k == 0.0;
    for (int j = 0; j < m; ++j) {
        cplx s = 0.0;
        for (int i = 0; i < n; ++i)
            s += R->Vinv[j * n + i] * e[i];
        R->e_t[j] = s;
        R->const_t[j] = -s;  /* region +-1: the constant -+alpha_s e */
        for (int c = 0; c < ni; ++c) {
            cplx b = 0.0;
            for (int i = 0; i < n; ++i)
                b += R->Vinv[j * n + i] * B[i * ni + c];
            R->B_t[j * ni + c] = b;
        }
        R->ca[j] = R->V[k->cfg.i_alpha * m + j];
        R->cad[j] = R->V[k->cfg.i_alphadot * m + j];
        R->ch[j] = R->V[k->cfg.i_h * m + j];
    }
    /* loads in eigen-coordinates: [l, m, m_h] = Re(W z) + w_c g_c + L_const r alpha_s + L_in u */
    for (int q = 0; q < 3; ++q) {
        double wc = 0.0, lc = 0.0;
        for (int j = 0; j < m; ++j) {
            cplx s = 0.0;
            for (int i = 0; i < n; ++i)
                s += (Ly[i * 3 + q] + Lyd[i * 3 + q] * R->D[j]) * R->V[i * m + j];
            R->W[q * m + j] = s;
        }
        for (int i = 0; i < n; ++i) {
            cplx ve = 0.0, vc = 0.0;
            for (int j = 0; j < m; ++j) {
                ve += R->V[i * m + j] * R->e_t[j];
                vc += R->V[i * m + j] * R->const_t[j];
            }
            wc += Lyd[i * 3 + q] * creal(ve);
            lc += Lyd[i * 3 + q] * creal(vc);
        }
        R->w_c[q] = wc;
        R->L_const[q] = lc;
        for (int c = 0; c < ni; ++c) {
            double s = Lu[c * 3 + q];
            for (int i = 0; i < n; ++i) {
                cplx vb = 0.0;
                for (int j = 0; j < m; ++j)
                    vb += R->V[i * m + j] * R->B_t[j * ni + c];
                s += Lyd[i * 3 + q] * creal(vb) + Ly[i * 3 + q] * T[i * ni + c];
            }
            R->L_in[c * 3 + q] = s;
        }
    }
    memcpy(k->T, T, sizeof(double) * (size_t)n * (size_t)ni);
    for (int s = 0; s < AK_STEP_SLOTS; ++s)
        R->slots[s].h = 0.0;
    R->scratch[0].h = R->scratch[1].h = 0.0;
    R->ready = 1;
    ak_invalidate_forcing(k);
    k->proj_valid = 0;
    return AK_OK;
}

int ak_set_slope_load_rows(ak_kernel *k, const double *Ls)
{
    if (!k || !Ls)
        return AK_BAD_ARGUMENT;
    memcpy(k->Ls, Ls, sizeof(double) * 3 * (size_t)k->n_in);
    return AK_OK;
}

void ak_invalidate_forcing(ak_kernel *k) { k->fvalid[0] = k->fvalid[1] = k->fvalid[2] = 0; }

void ak_rereference(ak_kernel *k)
{
    /* the inputs' values at the current time (with slopes, the reference moves to t) */
    if (k->has_slopes && k->t != k->t_ref) {
        for (int c = 0; c < k->n_in; ++c)
            k->u0[c] += k->u1[c] * (k->t - k->t_ref);
        ak_invalidate_forcing(k);
    }
    k->t_ref = k->t;
}

static void build_forcing(ak_kernel *k, int r)
{
    const ak_rdata *R = ak_creg(k, r);
    int ni = k->n_in;
    double off = (r != 0 && !k->single) ? r * k->cfg.alpha_s : 0.0;
    cplx *cv = k->cv[r + 1], *cs = k->cs[r + 1];
    for (int j = 0; j < R->m; ++j) {
        cplx v = 0.0, s = 0.0;
        for (int c = 0; c < ni; ++c) {
            v += R->B_t[j * ni + c] * k->u0[c];
            s += R->B_t[j * ni + c] * k->u1[c];
        }
        cv[j] = off != 0.0 ? v + off * R->const_t[j] : v;
        cs[j] = s;
    }
    k->fvalid[r + 1] = 1;
}

const cplx *ak_forcing_at(ak_kernel *k, int r, double t, cplx *buf)
{
    if (!k->fvalid[r + 1])
        build_forcing(k, r);
    if (!k->has_slopes)
        return k->cv[r + 1];
    double s = t - k->t_ref;
    for (int j = 0; j < ak_creg(k, r)->m; ++j)
        buf[j] = k->cv[r + 1][j] + k->cs[r + 1][j] * s;
    return buf;
}

const cplx *ak_forcing_slope(ak_kernel *k, int r)
{
    if (!k->fvalid[r + 1])
        build_forcing(k, r);
    return k->has_slopes ? k->cs[r + 1] : NULL;
}

const ak_step *ak_coefficients(ak_kernel *k, ak_rdata *R, double h, int mode)
{
    for (int s = 0; s < AK_STEP_SLOTS; ++s)
        if (R->slots[s].h == h)
            return &R->slots[s];
    ak_step *S = mode == 1 ? &R->slots[R->next_slot] : &R->scratch[mode == 2];
    if (mode == 1)
        R->next_slot = (R->next_slot + 1) % AK_STEP_SLOTS;
    if (S->h != h)
        ak_step_coefficients(k, R, h, S);
    return S;
}
