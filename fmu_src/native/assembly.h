/* The coupled aeroelastic system of the Zhao & Hu (2004) ROM, assembled in C from the lattice
 * basis (basis.h) for one section, ROM, flap, gust setting and speed U: the arrays of
 * airfoil_rom.aeroelastic.aeroelastic_system (Eqs. 30-38, the R-mode ROM with the static
 * correction of Eq. A.4, the flap and its actuator, structural damping, the uniform and the
 * convected gust) and the load rows of AeroelasticSystem.load_rows (Eq. 30).
 *
 * The state is y = [q (R aerodynamic states), u, u'] with u = [h, alpha] or, with a flap,
 * [h, alpha, beta]; n = R + 2 n_dof. All matrices are row-major (linalg.h). */
#ifndef NATIVE_ASSEMBLY_H
#define NATIVE_ASSEMBLY_H

#include <stddef.h>

#include "basis.h"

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

/* SectionParams.__post_init__ and FlapParams.__post_init__ (hinge, omega, zeta; the critical
 * damping gap), in the library's order and with its messages: NAT_OK or NAT_EINVAL. */
int nat_section_check(const nat_section *s, char *msg, size_t msg_len);
int nat_flap_check(const nat_flap *f, char *msg, size_t msg_len);

/* The library's validation of the configuration against the basis, in the library's order and
 * with its messages: SectionParams, FlapParams, RomParams.n_modes, U, check_mode_count,
 * flap_geometry. NAT_OK or NAT_EINVAL. */
int nat_config_check(const nat_basis *b, const nat_config *c, char *msg, size_t msg_len);

/* Assemble the system (airfoil_rom.aeroelastic_system with full = False). *s must be zeroed
 * before its first use (nat_system s = {0}); a later call reuses its memory when the sizes
 * allow (a change of U allocates nothing). On failure *s keeps no half-built arrays that look
 * valid: s->n is 0. Free with nat_system_free. */
int nat_system_assemble(nat_system *s, const nat_basis *b, const nat_config *c, char *msg, size_t msg_len);

void nat_system_free(nat_system *s);

/* The load rows of the input slopes for the kernel's ak_set_slope_load_rows: Ls (n_inputs x 3,
 * n_inputs = 4 + M with the convected gust, else 4; channels force_ext, moment_ext, gust, flap_cmd,
 * then the gust at each collocation point), [l, m, m_h] += u' Ls: the gust rate's load rows for
 * the kernel's held derivative, AeroelasticSystem.held_rate_load_rows as the library's
 * airfoil_rom.piecewise.input_slope_load_rows passes them: row 2 r_g = Lyd^T T_g + Lgd, row 4 + i
 * r_G[i] = T_G[:, i]^T Lyd + Lgd_G[i]; force, moment and flap command have none (zeros). */
void nat_slope_load_rows(const nat_system *s, int n_inputs, double *Ls);

/* The hinge (a panel edge) that airfoil_rom.flap.flap_geometry moves a requested hinge to, and
 * the first chord element of the flap; NAT_EINVAL with the library's message if none. */
int nat_flap_geometry(int n_chord, double hinge, double *hinge_used, int *first_panel, char *msg,
                      size_t msg_len);

#endif
