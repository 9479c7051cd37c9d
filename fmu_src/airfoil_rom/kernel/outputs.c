/* The FMUs' outputs from the kernel's state (the output map of both FMUs, one implementation).
 *
 * h/b, alpha, their tau-rates (the physical state y = y_hat + T u), the lift and moment
 * coefficients c_l = l/U^2, c_m = m/(2 U^2) and the generalised forces of Eq. (6) Qh = -l/(pi mu
 * r_alpha^2), Qa = m/(pi mu r_alpha^2) from the loads l, m of Eq. (30), the flap angle beta (0
 * without a flap) and the hinge moment coefficient c_h = m_h/(2 U^2) (ak_loads: the loads in
 * eigen-coordinates). The order of the operations is that of the library's former Python map
 * (AeroelasticSystem.load_coefficients), so that the values did not change when it moved here.
 */
#include "airfoil_kernel.h"

int ak_outputs(const ak_kernel *k, const ak_output_map *map, double *y, double *out)
{
    if (!k || !map || !y || !out)
        return AK_BAD_ARGUMENT;
    double lmh[3], U = map->U, U2 = U * U, s = map->inv_inertia;
    ak_get_state(k, y, NULL);
    ak_loads(k, lmh);
    out[AK_OUT_H] = y[map->i_h];
    out[AK_OUT_ALPHA] = y[map->i_alpha];
    out[AK_OUT_HDOT] = y[map->i_hdot];
    out[AK_OUT_ALPHADOT] = y[map->i_alphadot];
    out[AK_OUT_LIFT] = lmh[0] / U2;
    out[AK_OUT_MOMENT] = lmh[1] / (2.0 * U2);
    out[AK_OUT_QH] = -s * lmh[0];
    out[AK_OUT_QA] = s * lmh[1];
    out[AK_OUT_BETA] = map->i_beta >= 0 ? y[map->i_beta] : 0.0;
    out[AK_OUT_HINGE_MOMENT] = lmh[2] / (2.0 * U * U);
    return AK_OK;
}
