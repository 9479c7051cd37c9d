/* The FMUs' outputs from the kernel's state (the output map of both FMUs, one implementation).
 *
 * h/b, alpha, their tau-rates (rows of the physical state y = Re(V z) + T u), the lift and moment
 * coefficients c_l = l/U^2, c_m = m/(2 U^2) and the generalised forces of Eq. (6) Qh = -l/(pi mu
 * r_alpha^2), Qa = m/(pi mu r_alpha^2) from the loads l, m of Eq. (30), the flap angle beta (0
 * without a flap) and the hinge moment coefficient c_h = m_h/(2 U^2) (ak_loads: the loads in
 * eigen-coordinates). Only the rows of y that are outputs are formed, each by the operations of
 * ak_get_state in its order (so they equal its rows bit for bit); the order of the operations of
 * the coefficients is that of the library's former Python map (AeroelasticSystem.load_coefficients),
 * so that the values did not change when it moved here.
 *
 * A unit on top of the kernel's layers (kernel_internal.h), as snapshot.c: it calls etdrk4.c
 * (ak_re_dot), region.c (ak_creg) and state.c (ak_get_inputs, ak_loads), and nothing calls it.
 */
#include "kernel_internal.h"

/* row i of ak_get_state's y, from the inputs now (u, n_in values) */
static double state_row(const ak_kernel *k, const ak_rdata *R, int i, const double *u)
{
    int ni = k->n_in;
    double y = ak_re_dot(R->V + (size_t)i * (size_t)R->m, k->z, R->m);
    for (int c = 0; c < ni; ++c)
        if (u[c] != 0.0)
            y += k->T[i * ni + c] * u[c];
    return y;
}

int ak_outputs(const ak_kernel *k, const ak_output_map *map, double *work, double *out)
{
    if (!k || !map || !work || !out)
        return AK_BAD_ARGUMENT;
    const ak_rdata *R = ak_creg(k, k->region);
    double lmh[3], U = map->U, U2 = U * U, s = map->inv_inertia;
    ak_get_inputs(k, work, NULL);
    ak_loads(k, lmh);
    out[AK_OUT_H] = state_row(k, R, map->i_h, work);
    out[AK_OUT_ALPHA] = state_row(k, R, map->i_alpha, work);
    out[AK_OUT_HDOT] = state_row(k, R, map->i_hdot, work);
    out[AK_OUT_ALPHADOT] = state_row(k, R, map->i_alphadot, work);
    out[AK_OUT_LIFT] = lmh[0] / U2;
    out[AK_OUT_MOMENT] = lmh[1] / (2.0 * U2);
    out[AK_OUT_QH] = -s * lmh[0];
    out[AK_OUT_QA] = s * lmh[1];
    out[AK_OUT_BETA] = map->i_beta >= 0 ? state_row(k, R, map->i_beta, work) : 0.0;
    out[AK_OUT_HINGE_MOMENT] = lmh[2] / (2.0 * U * U);
    return AK_OK;
}
