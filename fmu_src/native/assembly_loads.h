/* The gust columns, the load rows and the memory layout of the coupled system (assembly_loads.c),
 * beneath assembly.c, which assembles the rest. */
#ifndef NATIVE_ASSEMBLY_LOADS_H
#define NATIVE_ASSEMBLY_LOADS_H

#include <stddef.h>

#include "coupling.h"
#include "system.h"

/* Lay out the system's block: assign the system's and the coupling's arrays from base (or only
 * count if base is NULL); return the number of doubles. */
size_t nat_layout_(nat_system *s, nat_coupling_ *w, double *base, int R, int nd, int M, int convected);

/* The gust columns (uniform and, if s->gust_convected, per point) and the load rows. */
void nat_gust_and_loads_(nat_system *s, nat_coupling_ *w);

/* The load rows of the input slopes for the kernel's ak_set_slope_load_rows: Ls (n_inputs x 3,
 * n_inputs = 4 + M with the convected gust, else 4; channels force_ext, moment_ext, gust, flap_cmd,
 * then the gust at each collocation point), [l, m, m_h] += u' Ls: the gust rate's load rows for
 * the kernel's held derivative, AeroelasticSystem.held_rate_load_rows as the library's
 * airfoil_rom.piecewise.input_slope_load_rows passes them: row 2 r_g = Lyd^T T_g + Lgd, row 4 + i
 * r_G[i] = T_G[:, i]^T Lyd + Lgd_G[i]; force, moment and flap command have none (zeros). */
void nat_slope_load_rows(const nat_system *s, int n_inputs, double *Ls);

#endif
