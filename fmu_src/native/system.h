/* The records of the native model's coupled system: the configuration it is assembled for and the
 * assembled arrays (assembly.h assembles them, assembly_loads.h adds the gust columns and the load
 * rows). The state is y = [q (R aerodynamic states), u, u'] with u = [h, alpha] or, with a flap,
 * [h, alpha, beta]; n = R + 2 n_dof. All matrices are row-major (linalg.h). */
#ifndef NATIVE_SYSTEM_H
#define NATIVE_SYSTEM_H

#include <stddef.h>

/* airfoil_rom.SectionParams (dimensionless; damping ratios zeta_h, zeta_alpha in [0, 1]). */
typedef struct {
    double mu, a, x_alpha, r_alpha, omega_ratio, zeta_h, zeta_alpha;
} nat_section;

/* airfoil_rom.RomParams: R retained modes, the static correction of Eq. (29) on (1) or off (0). */
typedef struct {
    int n_modes, static_correction;
} nat_rom;

/* airfoil_rom.FlapParams, or enabled = 0 for the paper's 2-DOF model (flap = None). */
typedef struct {
    int enabled;
    double hinge, omega, zeta;
} nat_flap;

/* Everything the system depends on besides the lattice basis. */
typedef struct {
    nat_section section;
    nat_rom rom;
    nat_flap flap;
    int gust_convected; /* 1: also the per-point (convected) gust matrices */
    double U;           /* reduced velocity U_inf / (b omega_alpha), (0, 1000] */
} nat_config;

/* The assembled system: y' = A0 y + e f(alpha) + B_in F_ext + B_g g (physical state) and
 * y_hat' = A0 y_hat + e f(alpha) + B_in F_ext + B_ghat g with y = y_hat + T_g g (+ T_G g_vec). */
typedef struct {
    int n_aero, n_dof, n, n_chord, n_in;  /* R; 2 or 3; R + 2 n_dof; M; columns of B_in (2 or 3) */
    int i_h, i_alpha, i_beta, i_hdot, i_alphadot, i_betadot; /* state indices; -1 without a flap */
    int gust_convected;
    double U, dx, hinge;   /* hinge: the panel edge the hinge moment is taken about */
    double inv_inertia;    /* 1 / (pi mu r_alpha^2): l, m -> generalised forces of Eq. (6) */
    double *A_bar, *B_bar; /* n x n: Eq. (35) with the linear pitch spring in B_bar */
    double *A0;            /* n x n: A_bar^-1 B_bar without the pitch spring */
    double *A_lin;         /* n x n: A0 with e added to the alpha column (the linear system) */
    double *e;             /* n: -A_bar^-1 (pitch-acceleration row): the column of f(alpha) */
    double *B_in;          /* n x n_in: force_ext, moment_ext (, omega^2 flap_cmd) */
    double *B_g, *T_g, *B_ghat; /* n: the uniform gust g = w_g / U_inf */
    double *Ga_g;          /* M: bound circulation per unit gust */
    double *Ly, *Lyd;      /* n x 3: [l, m, m_h] = y Ly + y' Lyd + g Lg */
    double Lg[3];
    double Lgd[3];         /* the gust rate's row: [l, m, m_h] += g' Lgd (y' physical; docs/gust.md 2) */
    /* convected gust (gust_convected = 1), else NULL: one column per collocation point */
    double *B_G, *T_G, *B_Ghat; /* n x M */
    double *Ga_G;          /* M x M */
    double *Lg_G;          /* M x 3: [l, m, m_h] += g_vec Lg_G */
    double *Lgd_G;         /* M x 3: [l, m, m_h] += g_vec' Lgd_G, the per-point rate rows */
    double *x_colloc;      /* M: collocation points (semichords from mid-chord) */
    double *delays;        /* M: (x_i + 1) / U, the convection delays from the leading edge */
    void *block_;          /* the one allocation holding the arrays (owned) */
    size_t capacity_;      /* its size in doubles */
} nat_system;

#endif
