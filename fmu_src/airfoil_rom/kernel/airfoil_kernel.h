/* The stepping kernel of the piecewise (freeplay + cubic) aeroelastic system.
 *
 * C99 + libm, no globals, re-entrant (one ak_kernel per run), no allocation in the step path.
 * The design, the layouts and the entry points are described in docs/kernel.md.
 *
 * Complex arrays are passed as interleaved doubles (re, im), the layout of C99 double complex
 * and of numpy's complex128. Matrices are row-major.
 */
#ifndef AIRFOIL_KERNEL_H
#define AIRFOIL_KERNEL_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* exported from the library (the Python extension); a program or another library that links the
 * kernel's sources in defines AK_API empty to keep them private (the native FMU) */
#ifndef AK_API
#if defined(_WIN32)
#define AK_API __declspec(dllexport)
#else
#define AK_API __attribute__((visibility("default")))
#endif
#endif

/* status codes */
enum {
    AK_OK = 0,
    AK_DIVERGED = 1,          /* a committed sub-step would leave |alpha| <= alpha_limit, |h| <= h_limit */
    AK_TOO_MANY_EVENTS = 2,   /* more than AK_MAX_EVENTS crossings in one internal step */
    AK_BAD_ARGUMENT = 3,      /* a size, index, step or value out of its range */
    AK_NO_MEMORY = 4,
    AK_DEFECTIVE = 5,         /* eigenvalues not in conjugate pairs */
    AK_NOT_READY = 6,         /* a region is missing */
    AK_BAD_STATE = 7          /* state bytes that no run of this kernel could have reached */
};

#define AK_MAX_EVENTS 64
/* input channels: 0 force_ext, 1 moment_ext, 2 gust (uniform), 3 flap_cmd, 4.. the gust at each
 * collocation point (convected gust); n_inputs = AK_CHANNELS + n_points */
#define AK_CHANNELS 4
/* one knot of the delay line as doubles: t_ref, x_ref, value, q, jump, next, phase, seq */
#define AK_KNOT_SIZE 8

typedef struct {
    int n;                   /* state dimension */
    int n_points;            /* collocation points of the convected gust (0 without) */
    int i_h, i_alpha, i_alphadot;
    int i_beta, i_betadot;   /* the flap's states, -1 without a flap */
    int actuator_modes;      /* coordinates of the actuator: 1 (zeta < 1) or 2; 0 without a flap */
    double alpha_s, eta_k;   /* Eq. (1): f = 0 in |alpha| <= alpha_s, d + eta_k d^3 outside */
    double h_max;            /* largest internal step */
    double alpha_limit, h_limit;  /* divergence bounds (inf: none) */
} ak_config;

typedef struct {
    double alpha, h;         /* AK_DIVERGED: where the rejected sub-step would have ended */
    double t;                /* time of the failure */
} ak_info;

typedef struct ak_kernel ak_kernel;

AK_API ak_kernel *ak_create(const ak_config *cfg, int *status);
AK_API void ak_free(ak_kernel *k);
AK_API int ak_half_size(const ak_kernel *k, int key);

/* Region data from the eigen-decomposition of the region's matrix (key 0: the band, A0; key 1:
 * outside, A_lin). eigval (n complex), eigvec (n x n complex, columns the eigenvectors),
 * eigvec_inv (its inverse); e (n); B, T (n x n_inputs: the inputs' forcing columns of y_hat and
 * offsets y = y_hat + T u); Ly, Lyd (n x 3) and Lu (n_inputs x 3): [l, m, m_h] = y Ly + y' Lyd +
 * u Lu. Copied: the caller keeps ownership. */
AK_API int ak_set_region(ak_kernel *k, int key, const double *eigval, const double *eigvec,
                         const double *eigvec_inv, const double *e, const double *B, const double *T,
                         const double *Ly, const double *Lyd, const double *Lu);
/* load rows of the input slopes (n_inputs x 3, default zeros): [l, m, m_h] += u' Ls */
AK_API int ak_set_slope_load_rows(ak_kernel *k, const double *Ls);

/* state */
AK_API int ak_set_physical_state(ak_kernel *k, double t, const double *y);
AK_API int ak_set_raw_state(ak_kernel *k, double t, int region, const double *z);
AK_API double ak_time(const ak_kernel *k);
AK_API void ak_set_time(ak_kernel *k, double t);
AK_API int ak_region(const ak_kernel *k);
AK_API long ak_events(const ak_kernel *k);
AK_API void ak_set_events(ak_kernel *k, long n);
AK_API void ak_get_z(const ak_kernel *k, double *z);
AK_API void ak_get_state(const ak_kernel *k, double *y, double *y_hat);
AK_API void ak_derivative(const ak_kernel *k, double *ydot);
AK_API void ak_loads(const ak_kernel *k, double *lmh);

/* inputs at the current time: values u0 and slopes u1 (NULL: 0), n_inputs each */
AK_API int ak_set_inputs(ak_kernel *k, const double *u0, const double *u1);
AK_API void ak_get_inputs(const ak_kernel *k, double *u0, double *u1);

/* advance by dt (> 0) in steps <= h_max, stopping at the delay line's events */
AK_API int ak_advance(ak_kernel *k, double dt, ak_info *info);

/* n_rows outputs every dt (Y, Ydot: n_rows x n; L: n_rows x 3; U: n_rows x AK_CHANNELS values of
 * channels 0..3 held over each interval, or NULL to keep the inputs); *rows_done rows written */
AK_API int ak_simulate(ak_kernel *k, int n_rows, double dt, const double *U, double *Y, double *Ydot,
                       double *L, int *rows_done, ak_info *info);

/* variational mode: Z = dz/dy0 (m x n complex) from Z = V^-1 of the current region (on), or off */
AK_API int ak_variational(ak_kernel *k, int on);
AK_API int ak_monodromy(const ak_kernel *k, double *Phi);
/* event log: the times of the next crossings are written to buf (cap doubles), count returned */
AK_API void ak_set_event_log(ak_kernel *k, double *buf, int cap);
AK_API int ak_event_log_count(const ak_kernel *k);

/* the convected gust's delay line (n_points > 0) */
AK_API int ak_line_setup(ak_kernel *k, const double *x, const double *width, double U);
AK_API int ak_line_leading_edge(ak_kernel *k, double value, double slope);
AK_API int ak_line_speed(ak_kernel *k, double U);
AK_API double ak_line_next_event(const ak_kernel *k);
AK_API int ak_line_knot_count(const ak_kernel *k);
/* scalars: U, le_t, le_value, le_slope, seq; per point (n_points each): q, latest, ramping */
AK_API void ak_line_get(const ak_kernel *k, double *scalars, double *points, double *knots);
AK_API int ak_line_set(ak_kernel *k, const double *scalars, const double *points, const double *knots,
                       int n_knots);
/* the central rate of the point signals in the loads (docs/gust.md 4.5): after an advance of length h
 * the rate of point i is (g_i(t + h/2) - g_i(t - h/2))/h where d_i >= (h + w_i)/2. The window's state:
 * get returns 1 if it is on (then *h and mid, n_points values at t - h/2, are written); set (on = 0:
 * off) recomputes the values at t + h/2 from the delay line, so call it after ak_line_set */
AK_API int ak_rate_window_get(const ak_kernel *k, double *h, double *mid);
AK_API int ak_rate_window_set(ak_kernel *k, int on, double h, const double *mid);

/* the state as bytes (snapshot.c): everything a run needs to continue bit for bit in a kernel
 * with the same regions (time, region, z, event count, the inputs and their slopes, the delay
 * line). Buffers are 8-byte aligned (malloc's). ak_state_size: the bytes now; ak_state_size_max:
 * the most this kernel's states can take (any region, AK_STATE_MAX_KNOTS knots in flight).
 * ak_state_check: AK_OK, or AK_BAD_STATE with a message naming what does not fit this kernel
 * (nothing is read before the sizes are checked); ak_state_load: check, then continue from it
 * (the kernel is unchanged unless the state is accepted). */
#define AK_STATE_MAX_KNOTS (1 << 20)
AK_API size_t ak_state_size(const ak_kernel *k);
AK_API size_t ak_state_size_max(const ak_kernel *k);
AK_API int ak_state_save(const ak_kernel *k, void *buf, size_t cap, size_t *written);
AK_API int ak_state_check(const ak_kernel *k, const void *buf, size_t size, char *msg, size_t msg_len);
AK_API int ak_state_load(ak_kernel *k, const void *buf, size_t size, char *msg, size_t msg_len);

/* the FMUs' outputs (outputs.c), in the order of the variable table's OUTPUT_NAMES */
enum {
    AK_OUT_H, AK_OUT_ALPHA, AK_OUT_HDOT, AK_OUT_ALPHADOT, AK_OUT_LIFT, AK_OUT_MOMENT, AK_OUT_QH,
    AK_OUT_QA, AK_OUT_BETA, AK_OUT_HINGE_MOMENT, AK_N_OUTPUTS
};
typedef struct {
    int i_h, i_alpha, i_hdot, i_alphadot;
    int i_beta;               /* -1 without a flap (beta reads 0) */
    double U;                 /* the reduced speed of the regions */
    double inv_inertia;       /* 1/(pi mu r_alpha^2), AeroelasticSystem's inv_inertia */
} ak_output_map;
/* the outputs now (out: AK_N_OUTPUTS values; work: n_inputs doubles of work space); h, alpha, their
 * rates and beta equal those rows of ak_get_state's y bit for bit; AK_BAD_ARGUMENT for a NULL pointer */
AK_API int ak_outputs(const ak_kernel *k, const ak_output_map *map, double *work, double *out);

#ifdef __cplusplus
}
#endif
#endif
