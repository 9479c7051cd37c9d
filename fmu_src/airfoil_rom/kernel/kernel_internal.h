/* Internal layout of the kernel (not part of the API). */
#ifndef AIRFOIL_KERNEL_INTERNAL_H
#define AIRFOIL_KERNEL_INTERNAL_H

#include <complex.h>

#include "airfoil_kernel.h"

typedef double complex cplx;

#define AK_STEP_SLOTS 4

/* ETDRK4 coefficients of one region for one step h (Cox & Matthews 2002, Eqs. 26-29) */
typedef struct {
    double h;                 /* 0: empty slot */
    cplx *E;                  /* exp(D h) */
    cplx *P1, *P2;            /* h phi1(D h), h^2 phi2(D h): exact response to c0 + c1 s */
    cplx *Q1, *Q2;            /* the same over h/2 */
    cplx *W1, *W2, *W3;       /* h f1 e_t, 2 h f2 e_t, h f3 e_t of Eq. (29) */
    cplx *caE, *caEh;         /* c_alpha * exp(D h), c_alpha * exp(D h/2) */
    double k_half;            /* alpha of Q1 e_t */
    double k_half_prop;       /* alpha of exp(D h/2) Q1 e_t */
} ak_step;

typedef struct {
    int ready;
    int m;                    /* half coordinates */
    int linear;               /* no cubic term: exact propagation */
    cplx *D, *V, *Vinv;       /* D (m), V (n x m), V^-1 (m x n) */
    cplx *e_t, *B_t, *const_t;  /* V^-1 e (m); V^-1 B (m x n_inputs); -V^-1 e */
    cplx *ca, *cad, *ch;      /* rows of V: alpha, alpha', h */
    cplx *W;                  /* (3 x m): Ly^T V + Lyd^T V D */
    double w_c[3];            /* Lyd^T Re(V e_t) */
    double L_const[3];        /* Lyd^T Re(V const_t) */
    double *L_in;             /* (n_inputs x 3): Lyd^T Re(V B_t) + Ly^T T + Lu */
    ak_step slots[AK_STEP_SLOTS];
    ak_step scratch[2];       /* the remaining part of a step; a sub-step of event location */
    int next_slot;
} ak_rdata;

typedef struct {
    int on;
    double U, le_t, le_value, le_slope, seq;
    double *x, *width;        /* per point */
    double *q, *latest, *ramping;  /* per point: the pattern's spatial slope, governing knot, ramp */
    double *knots;            /* AK_KNOT_SIZE doubles each */
    int n_knots, cap;
} ak_line;

/* The central rate of the per-point gust in the samples (gustrate.c): the point signals at the
 * last advance's midpoint t - h/2 and, from the delay line run on without new leading-edge
 * changes, at t + h/2 */
typedef struct {
    int on;                   /* mid and ahead hold the window of the last advance */
    double h;                 /* its length */
    double *mid, *ahead;      /* per point (ahead: scratch, filled when the loads are evaluated) */
    ak_line peek;             /* scratch copy of the line (own q, latest, ramping, knots) */
    double *pu0, *pu1;        /* the scratch's point values and slopes */
    double *pb, *pt, *pslope; /* per point: value at its last change, its time, slope before an event */
} ak_window;

struct ak_kernel {
    ak_config cfg;
    int n, n_in, m_max;
    int single;               /* alpha_s = 0: one smooth region */
    ak_rdata reg[2];
    double *T;                /* n x n_inputs */
    double *Ls;               /* n_inputs x 3 */
    double t, t_ref;          /* time; reference time of the inputs */
    int region;
    long n_events;
    cplx *z, *z0, *z1, *zs, *zsub, *zf;   /* state and work vectors (m_max) */
    double proj[2];           /* alpha, alpha' of z (valid if proj_valid) */
    int proj_valid;
    const ak_step *proj_step;
    double *u0, *u1;
    int has_slopes;
    /* forcing of the current inputs in region r (index r + 1): c(t) = cv + cs (t - t_ref) */
    cplx *cv[3], *cs[3];
    int fvalid[3];
    double *y;                /* work (n) */
    /* variational */
    int var_on;
    cplx *Z, *Z0, *Z1;        /* m_max x n */
    double *Y, *dg;           /* n x n real work; 4 n work */
    double *log_buf;
    int log_cap, log_n;
    ak_line line;
    ak_window win;
};

/* The units in layers, each calling only those above it in this list (create.c, snapshot.c and
 * outputs.c, the entries on top, call any):
 * etdrk4.c (pure) <- region.c <- gustline.c <- gustrate.c <- state.c <- advance.c <- create.c */

/* etdrk4.c */
double ak_re_dot(const cplx *a, const cplx *b, int m);
void ak_phi(cplx x, cplx *e, cplx *p1, cplx *p2, cplx *p3);
void ak_step_coefficients(const ak_kernel *k, const ak_rdata *R, double h, ak_step *S);
int ak_step_alloc(ak_step *S, int m);
void ak_step_release(ak_step *S);
double ak_cubic(const ak_kernel *k, double alpha, int r);
double ak_cubic_slope(const ak_kernel *k, double alpha, int r);
void ak_etdrk4(const ak_kernel *k, const ak_rdata *R, const ak_step *S, int r, const cplx *z,
               const cplx *c0, const cplx *c1, const double *proj0, cplx *z_new, double *proj1,
               const cplx *Z, cplx *Z_new, double *dg);

/* region.c */
ak_rdata *ak_reg(ak_kernel *k, int r);
const ak_rdata *ak_creg(const ak_kernel *k, int r);
const cplx *ak_forcing_at(ak_kernel *k, int r, double t, cplx *buf);
const cplx *ak_forcing_slope(ak_kernel *k, int r);
void ak_invalidate_forcing(ak_kernel *k);
void ak_rereference(ak_kernel *k);
/* mode: 1 cached, 0 the step's remainder, 2 a sub-step */
const ak_step *ak_coefficients(ak_kernel *k, ak_rdata *R, double h, int mode);

/* gustline.c */
int ak_line_apply(ak_kernel *k, double t_lim);
void ak_line_release(ak_line *L);
int ak_line_reserve(ak_kernel *k, int n);
/* the line's events on the point values u0p, u1p (n_points each) at time t, up to t_lim */
int ak_line_apply_to(ak_line *L, int M, double *u0p, double *u1p, double t, double t_lim);
double ak_line_next_event_of(const ak_line *L);
void ak_window_off(ak_kernel *k);

/* gustrate.c */
void ak_window_mid(ak_kernel *k, double t_mid);
void ak_window_close(ak_kernel *k, double h);
void ak_window_ahead(ak_kernel *k);
double ak_window_rate(const ak_kernel *k, int i, int *used);

/* state.c */
int ak_region_of(const ak_kernel *k, double alpha, double alphadot, double alphaddot);
double ak_alpha_ddot(ak_kernel *k, int r, const cplx *z, double t);
void ak_y_hat_of(const ak_kernel *k, int r, const cplx *z, double *y);

/* advance.c */
int ak_advance_plain(ak_kernel *k, double dt, ak_info *info);

#endif
